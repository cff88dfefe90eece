# The layering the README describes, checked on the sources (run as the
# ctest `layering`: cmake -DROOT=<source dir> -P CheckLayering.cmake).
#
#  core/                  the standard library and Eigen only
#  proto/wire/, session/  no gRPC (protobuf messages only), no server/client
#  mapformats/            core, nlohmann/json and zlib only
#  server/sessions/       no gRPC
#  server/ and client/    never include each other
#
# Link dependencies are checked at configure time (seamnav_check_links in
# SeamnavTargets.cmake).
if(NOT ROOT)
  message(FATAL_ERROR "CheckLayering: pass -DROOT=<source dir>")
endif()

set(violations "")

# check(DIR RULE): every #include of every source under DIR must satisfy RULE.
function(check_dir dir rule)
  file(GLOB_RECURSE files "${ROOT}/${dir}/*.h" "${ROOT}/${dir}/*.cc")
  foreach(file ${files})
    file(RELATIVE_PATH rel "${ROOT}" "${file}")
    file(STRINGS "${file}" lines REGEX "^[ \t]*#[ \t]*include")
    foreach(line ${lines})
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*" "" inc "${line}")
      string(REGEX REPLACE "[ \t]*//.*$" "" inc "${inc}")
      set(bad FALSE)
      if(rule STREQUAL "core")
        # Quoted: core/ only. Angled: a standard header (no path, no
        # extension) or Eigen.
        if(inc MATCHES "^\"" AND NOT inc MATCHES "^\"core/")
          set(bad TRUE)
        elseif(inc MATCHES "^<" AND NOT inc MATCHES "^<[a-z_]+>$" AND NOT inc MATCHES "^<Eigen/"
               AND NOT inc MATCHES "^<unsupported/Eigen/")
          set(bad TRUE)
        endif()
      elseif(rule STREQUAL "codec")
        if(inc MATCHES "grpc" OR inc MATCHES "^\"(server|client)/")
          set(bad TRUE)
        endif()
      elseif(rule STREQUAL "mapformats")
        if(inc MATCHES "^\"" AND NOT inc MATCHES "^\"(core|mapformats)/")
          set(bad TRUE)
        elseif(inc MATCHES "^<" AND NOT inc MATCHES "^<[a-z_]+>$" AND NOT inc MATCHES "^<nlohmann/"
               AND NOT inc MATCHES "^<Eigen/" AND NOT inc STREQUAL "<zlib.h>")
          set(bad TRUE)
        endif()
      elseif(rule STREQUAL "no-grpc")
        if(inc MATCHES "grpc")
          set(bad TRUE)
        endif()
      elseif(rule STREQUAL "no-client")
        if(inc MATCHES "^\"client/")
          set(bad TRUE)
        endif()
      elseif(rule STREQUAL "no-server")
        if(inc MATCHES "^\"server/")
          set(bad TRUE)
        endif()
      endif()
      if(bad)
        set(violations "${violations}\n  ${rel}: #include ${inc} (${dir}/: ${rule})")
      endif()
    endforeach()
  endforeach()
  set(violations "${violations}" PARENT_SCOPE)
endfunction()

check_dir(core core)
check_dir(proto/wire codec)
check_dir(session codec)
check_dir(mapformats mapformats)
check_dir(server/sessions no-grpc)
check_dir(server no-client)
check_dir(client no-server)

if(violations)
  message(FATAL_ERROR "layering violations:${violations}")
endif()
message(STATUS "layering: ok")
