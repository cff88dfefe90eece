# tests for nmea
seamnav_test(nmea_test SOURCES core/nmea_test.cc LIBS seamnav_core_nmea)

find_package(nlohmann_json 3 REQUIRED)
seamnav_test(gpsd_nmea_data_test SOURCES data/gpsd_nmea_test.cc
  LIBS seamnav_core_nmea nlohmann_json::nlohmann_json)
