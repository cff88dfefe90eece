include(GoogleTest)

# seamnav_test(NAME SOURCES... LIBS ...) builds one GoogleTest executable and
# registers its tests with ctest.
function(seamnav_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SEAMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  seamnav_target_settings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

# One fragment per module so each can evolve independently.
include(geo.cmake)
include(signal.cmake)
include(nmea.cmake)
include(detect.cmake)
include(pdr.cmake)
include(pdr_heading.cmake)
include(navigator.cmake)
if(SEAMNAV_BUILD_SERVER)
  include(server.cmake)
endif()
