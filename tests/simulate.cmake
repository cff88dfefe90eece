# `seamnav simulate`, the native recording (replay --format native) and
# `seamnav eval`: every demo route through a real seamnav-server process,
# live track == offline replay of its recording; the eval scorer on a small
# synthetic track. The offline replay resolves the corridor walk's door start
# with maps/demo_campus.geojson, read by the server's formats module.
seamnav_test(simulate_test SOURCES client/simulate_test.cc
             LIBS seamnav_client seamnav_replay seamnav_wire seamnav_formats)
target_compile_definitions(simulate_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(simulate_test seamnav-server)
