# proto <-> core: the batch codec and the type conversions, a pure codec
# (protobuf messages only, no gRPC, no application logic).
add_library(seamnav_wire STATIC batch_codec.cc batch_pack.cc convert.cc)
target_include_directories(seamnav_wire PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_wire PUBLIC seamnav_core seamnav_proto)
seamnav_target_settings(seamnav_wire)
