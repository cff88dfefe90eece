seamnav_test(server_test SOURCES server/server_test.cc LIBS seamnav_server seamnav_proto)
target_compile_definitions(server_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(server_test seamnav-server)
