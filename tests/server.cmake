seamnav_test(server_test SOURCES server/server_test.cc LIBS seamnav_server seamnav_proto)
target_compile_definitions(server_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(server_test seamnav-server)
# The session layer alone (no gRPC): a real SQLite file, plain stream objects.
seamnav_test(session_manager_test SOURCES server/session_manager_test.cc LIBS seamnav_sessions)
# Maps.ImportMap's formats, merging and refusals (no gRPC; a real SQLite file).
seamnav_test(map_catalog_test SOURCES server/map_catalog_test.cc LIBS seamnav_sessions)
# Requests that used to crash, hang or bloat the server (a real server process).
seamnav_test(hostile_test SOURCES server/hostile_test.cc LIBS seamnav_client)
target_compile_definitions(hostile_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(hostile_test seamnav-server)
seamnav_test(metrics_test SOURCES server/metrics_test.cc LIBS seamnav_client)
target_compile_definitions(metrics_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(metrics_test seamnav-server)
# The security model: each RPC, each role, another tenant (a real server process).
seamnav_test(auth_test SOURCES server/auth_test.cc LIBS seamnav_client seamnav_sessions)
target_compile_definitions(auth_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(auth_test seamnav-server)
seamnav_test(auth_unit_test SOURCES server/auth_unit_test.cc LIBS seamnav_sessions)
seamnav_test(quotas_test SOURCES server/quotas_test.cc LIBS seamnav_sessions)
# TLS and mutual TLS (a real server process, certificates from openssl).
seamnav_test(tls_test SOURCES server/tls_test.cc LIBS seamnav_client seamnav_server)
target_compile_definitions(tls_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(tls_test seamnav-server)
