# Simulator tests (client/sim). The cross-checks against the project's own
# NMEA decoder and step detector link those modules too.
seamnav_test(sim_rng_test SOURCES sim/rng_test.cc LIBS seamnav_sim)
seamnav_test(sim_campus_test SOURCES sim/campus_test.cc LIBS seamnav_sim)
seamnav_test(sim_trajectory_test SOURCES sim/trajectory_test.cc LIBS seamnav_sim)
seamnav_test(sim_gnss_test SOURCES sim/gnss_test.cc LIBS seamnav_sim seamnav_core_nmea)
seamnav_test(sim_simulator_test SOURCES sim/simulator_test.cc LIBS seamnav_sim seamnav_core_pdr)
