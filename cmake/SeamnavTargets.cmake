# Per-target compile settings shared by every seamnav target.
option(SEAMNAV_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

function(seamnav_target_settings target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -Wpedantic)
  if(SEAMNAV_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# seamnav_core_module(NAME SOURCES... [DEPS ...]) defines seamnav_core_NAME.
function(seamnav_core_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(seamnav_core_${name} STATIC ${ARG_SOURCES})
  target_include_directories(seamnav_core_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(seamnav_core_${name} PUBLIC Eigen3::Eigen ${ARG_DEPS})
  seamnav_target_settings(seamnav_core_${name})
  # The navigation core's own code at -O3 and with math functions that need
  # not set errno (a square root is then one instruction). Neither changes a
  # result: -O3 vectorises without reassociating (no -ffast-math), and
  # -ffp-contract=off keeps a * b + c two roundings even where the target
  # has a fused multiply-add (-march=x86-64-v3, arm64; the x86-64 baseline
  # has none, so there it changes nothing); every replay is byte-identical
  # (BENCHMARKS.md, "Compiler flags of the core").
  target_compile_options(
    seamnav_core_${name}
    PRIVATE $<$<CONFIG:Release,RelWithDebInfo>:-O3 -fno-math-errno -ffp-contract=off>)
endfunction()

# The link side of the layering (the include side is the `layering` test,
# cmake/CheckLayering.cmake); called once every target is defined.
#  - the core modules link nothing but each other and Eigen;
#  - the codec, the session engine, the session layer and the offline tools
#    reach no gRPC through any of their dependencies.
function(_seamnav_closure target out)
  set(seen ${${out}})
  if(NOT TARGET ${target} OR target IN_LIST seen)
    return()
  endif()
  list(APPEND seen ${target})
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    get_target_property(libs ${target} INTERFACE_LINK_LIBRARIES)
  else()
    get_target_property(libs ${target} LINK_LIBRARIES)
  endif()
  get_target_property(imported ${target} IMPORTED)
  if(imported OR NOT libs)
    set(${out} ${seen} PARENT_SCOPE)
    return()
  endif()
  foreach(lib ${libs})
    if(lib MATCHES "^seamnav_")
      _seamnav_closure(${lib} seen)
    elseif(NOT lib IN_LIST seen)
      list(APPEND seen ${lib})
    endif()
  endforeach()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

function(seamnav_check_links)
  set(core_targets seamnav_core_base seamnav_core_geo seamnav_core_signal seamnav_core_nmea
                   seamnav_core_detect seamnav_core_pdr seamnav_core_calib seamnav_core_filter
                   seamnav_core_map seamnav_core_floor seamnav_core_navigator seamnav_core)
  foreach(t ${core_targets})
    set(closure "")
    _seamnav_closure(${t} closure)
    foreach(lib ${closure})
      if(NOT lib MATCHES "^seamnav_core" AND NOT lib STREQUAL "Eigen3::Eigen")
        message(FATAL_ERROR "layering: ${t} links ${lib}; core/ links only Eigen")
      endif()
    endforeach()
  endforeach()
  foreach(t seamnav_wire seamnav_session seamnav_sessions seamnav_replay seamnav_mapformats
            seamnav_logs seamnav_sim)
    if(NOT TARGET ${t})
      continue()
    endif()
    set(closure "")
    _seamnav_closure(${t} closure)
    foreach(lib ${closure})
      if(lib MATCHES "grpc" OR lib MATCHES "^gRPC::")
        message(FATAL_ERROR "layering: ${t} reaches ${lib}; it must not depend on gRPC")
      endif()
    endforeach()
  endforeach()
endfunction()
