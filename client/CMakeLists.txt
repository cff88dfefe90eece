add_subdirectory(logs)
# Recorded-log readers (pure C++: no gRPC), usable by tools and tests.
add_library(seamnav_logs STATIC logs/line_reader.cc logs/ipin_log.cc logs/gnsslogger_log.cc)
target_include_directories(seamnav_logs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_logs PUBLIC seamnav_core_base Eigen3::Eigen)
seamnav_target_settings(seamnav_logs)

add_subdirectory(sim)

# Offline replay: a log through the navigator into the track CSV; scoring
# tracks against ground truth (eval, `seamnav eval`).
add_library(seamnav_replay STATIC replay.cc track_csv.cc eval.cc eval_cli.cc)
target_include_directories(seamnav_replay PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_replay PUBLIC seamnav_logs seamnav_ilc_log seamnav_core seamnav_session)
seamnav_target_settings(seamnav_replay)

# The paper's experiments on simulated walks.
# (sim/demo_map.cc: the campus as a map, for the map-matching experiment.)
add_library(seamnav_experiment STATIC experiment.cc sim/demo_map.cc)
target_include_directories(seamnav_experiment PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_experiment PUBLIC seamnav_replay seamnav_sim seamnav_core)
seamnav_target_settings(seamnav_experiment)

# The client library: a resuming Navigate stream, Tracks/Maps/health helpers
# and the commands that talk to a server (including the load generator).
add_library(seamnav_client STATIC client.cc remote.cc sim_batches.cc simulate.cc loadgen.cc
  failover.cc)
target_include_directories(seamnav_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_client PUBLIC seamnav_replay seamnav_sim seamnav_wire seamnav_grpc seamnav_mapformats
                                      gRPC::grpc++)
seamnav_target_settings(seamnav_client)

find_package(CLI11 CONFIG REQUIRED)
add_executable(seamnav seamnav_main.cc)
target_link_libraries(seamnav PRIVATE seamnav_client seamnav_replay seamnav_experiment CLI11::CLI11)
# Indoor maps from GeoJSON files (`replay --map`, `plot --map`).
target_link_libraries(seamnav PRIVATE seamnav_mapformats)
seamnav_target_settings(seamnav)

# Pictures of tracks (`seamnav plot`): the track, its truth and the indoor
# map drawn with cairo as SVG or PNG.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
add_library(seamnav_plot STATIC plot.cc plot_cli.cc)
target_include_directories(seamnav_plot PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_plot PUBLIC seamnav_client seamnav_replay seamnav_core CLI11::CLI11
                                   PRIVATE PkgConfig::CAIRO)
seamnav_target_settings(seamnav_plot)
target_link_libraries(seamnav PRIVATE seamnav_plot)
