# Magnetometer calibration (paper section IV.A) and the tilt-compensated
# magnetic heading.
seamnav_core_module(calib SOURCES ellipsoid_fit.cc mag_calibrator.cc mag_heading.cc
  DEPS seamnav_core_base seamnav_core_geo)
