# tests for the heading KF and the outdoor EKF
seamnav_test(filter_heading_kf_test SOURCES core/filter_heading_kf_test.cc LIBS seamnav_core_filter)
seamnav_test(filter_outdoor_ekf_test SOURCES core/filter_outdoor_ekf_test.cc LIBS seamnav_core_filter)
