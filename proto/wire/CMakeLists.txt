# proto <-> core: the batch codec and the session engine shared by the
# server, the offline replay and reprocessing.
add_library(seamnav_wire STATIC batch_codec.cc convert.cc session_engine.cc)
target_include_directories(seamnav_wire PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_wire PUBLIC seamnav_core seamnav_proto)
seamnav_target_settings(seamnav_wire)
