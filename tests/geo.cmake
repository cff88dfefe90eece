seamnav_test(geo_test SOURCES core/geo_test.cc LIBS seamnav_core_geo)
