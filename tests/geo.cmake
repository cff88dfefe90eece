seamnav_test(geo_test SOURCES core/geo_test.cc LIBS seamnav_core_geo)
seamnav_test(wmm_test SOURCES core/wmm_test.cc LIBS seamnav_core_geo)
