add_library(seamnav_server STATIC server.cc)
target_include_directories(seamnav_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_server PUBLIC seamnav_core seamnav_proto gRPC::grpc++
                                            gRPC::grpc++_reflection Threads::Threads)
seamnav_target_settings(seamnav_server)

add_executable(seamnav-server main.cc)
target_link_libraries(seamnav-server PRIVATE seamnav_server)
seamnav_target_settings(seamnav-server)
