# tests for detect
seamnav_test(detect_test SOURCES core/detect_test.cc LIBS seamnav_core_detect)
