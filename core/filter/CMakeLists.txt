# Heading Kalman filter (eqs. 15-17) and outdoor EKF (eqs. 18-22).
seamnav_core_module(filter
  SOURCES update.cc heading_kf.cc outdoor_ekf.cc
  DEPS seamnav_core_base seamnav_core_geo)
