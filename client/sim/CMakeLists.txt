# The phone-sensor simulator: demo campus, routes, walker trajectory and
# sensor models (pure C++20 + Eigen).
add_library(seamnav_sim STATIC
  campus.cc
  gnss.cc
  magnetic_field.cc
  rng.cc
  route.cc
  simulator.cc
  trajectory.cc
)
target_include_directories(seamnav_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_sim PUBLIC seamnav_core_base seamnav_core_geo Eigen3::Eigen)
seamnav_target_settings(seamnav_sim)
