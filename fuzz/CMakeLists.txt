# libFuzzer targets for every parser of untrusted input (scripts/fuzz runs
# them; each target's opening comment says what it feeds and checks, and the
# README's fuzz section lists them with their figures).
#
# A project of its own, never part of the regular build or ctest: it needs
# clang (libFuzzer) and compiles the whole library stack with coverage and
# sanitizer instrumentation, which the g++ build must not pay for.
#   cmake -S fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14
#   cmake --build build-fuzz -j 2
# The seamnav libraries come from the top-level CMakeLists (EXCLUDE_FROM_ALL:
# only what a fuzz target links is built), each compiled with the flags below.
cmake_minimum_required(VERSION 3.25)
project(seamnav_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "fuzz: libFuzzer needs clang (-DCMAKE_CXX_COMPILER=clang++-14), "
                      "not ${CMAKE_CXX_COMPILER_ID}")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Everything, the generated protobuf code included, gets coverage feedback
# (fuzzer-no-link) and ASan/UBSan; UB aborts so that the fuzzer sees it.
# protobuf, gRPC and the other Debian libraries stay uninstrumented (libstdc++
# ABI, so clang-built code links against them as they are).
set(SEAMNAV_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                       -fno-omit-frame-pointer)
add_compile_options(${SEAMNAV_FUZZ_FLAGS})
add_link_options(-fsanitize=address,undefined)

set(SEAMNAV_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(SEAMNAV_BUILD_BENCH OFF CACHE BOOL "" FORCE)
set(SEAMNAV_BUILD_SERVER OFF CACHE BOOL "" FORCE)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. seamnav EXCLUDE_FROM_ALL)

# fuzz_NAME from NAME.cc, linked with libFuzzer's main.
function(seamnav_fuzzer name)
  add_executable(fuzz_${name} ${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_compile_options(fuzz_${name} PRIVATE -Wall -Wextra -Werror)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

seamnav_fuzzer(ipin_log seamnav_logs)
seamnav_fuzzer(gnsslogger_log seamnav_logs)
seamnav_fuzzer(ilc_log seamnav_ilc_log)
seamnav_fuzzer(native_recording seamnav_replay seamnav_wire)
seamnav_fuzzer(nmea seamnav_core_nmea)
seamnav_fuzzer(map_geojson seamnav_mapformats)
seamnav_fuzzer(floor_plan_geojson seamnav_mapformats)
seamnav_fuzzer(imdf seamnav_mapformats)
seamnav_fuzzer(floor_plan_image seamnav_mapformats)
seamnav_fuzzer(door_text seamnav_core_map)
seamnav_fuzzer(batch_decoder seamnav_wire)
seamnav_fuzzer(stored_batch seamnav_wire)
