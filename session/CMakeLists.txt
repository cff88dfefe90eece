# One navigation session as batches (decoder, navigator, door resolution):
# the engine the server, the offline replay and reprocessing all run, so the
# same batches give the same track wherever they run. No gRPC.
add_library(seamnav_session STATIC session_engine.cc)
target_include_directories(seamnav_session PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_session PUBLIC seamnav_core seamnav_wire)
seamnav_target_settings(seamnav_session)
