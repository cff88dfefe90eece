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
include(calib.cmake)
include(filter.cmake)
include(map.cmake)
include(floor.cmake)
include(sim.cmake)
include(navigator.cmake)
include(snapshot.cmake)
include(gnsslogger.cmake)
include(plot.cmake)
if(SEAMNAV_BUILD_SERVER)
  include(server.cmake)
  include(storage.cmake)
  include(formats.cmake)
  include(ocr.cmake)
  include(service.cmake)
  include(simulate.cmake)
endif()

# The include side of the layering (cmake/CheckLayering.cmake); the link side
# is checked when CMake configures (seamnav_check_links).
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P
                               ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake)
