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
endfunction()
