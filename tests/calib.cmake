# tests for calib
seamnav_test(calib_ellipsoid_fit_test SOURCES core/calib_ellipsoid_fit_test.cc LIBS seamnav_core_calib)
seamnav_test(calib_mag_calibrator_test SOURCES core/calib_mag_calibrator_test.cc LIBS seamnav_core_calib)
seamnav_test(calib_mag_heading_test SOURCES core/calib_mag_heading_test.cc LIBS seamnav_core_calib)
# The ILC reader and the calibration on the ILC 2.0 walks (skips without the data).
seamnav_test(ilc_calibration_data_test SOURCES data/ilc_calibration_test.cc
  LIBS seamnav_core_calib seamnav_core_pdr seamnav_ilc_log)
