# The service end to end: a real server process over loopback gRPC.
seamnav_test(service_test SOURCES server/service_test.cc LIBS seamnav_client seamnav_wire seamnav_mapformats PkgConfig::LEPTONICA)
target_compile_definitions(service_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(service_test seamnav-server)
# proto/wire's batch codec: BatchBuilder -> SensorBatch -> BatchDecoder per series.
seamnav_test(batch_codec_roundtrip_test SOURCES proto/batch_codec_roundtrip_test.cc LIBS seamnav_wire)
# proto/wire's stored form of a batch: PackBatch / UnpackBatch.
seamnav_test(batch_pack_test SOURCES proto/batch_pack_test.cc LIBS seamnav_wire)
seamnav_test(track_smoothing_test SOURCES proto/track_smoothing_test.cc LIBS seamnav_wire)
seamnav_test(session_engine_test SOURCES session/session_engine_test.cc LIBS seamnav_session)
# Two server processes on one PostgreSQL (a private server, or skipped): a
# replica killed or stopped mid-walk, every walk completing on the other.
seamnav_test(replica_test SOURCES server/replica_test.cc util/postgres_server.cc
             LIBS seamnav_client seamnav_storage)
target_compile_definitions(replica_test PRIVATE SEAMNAV_SERVER_BIN="$<TARGET_FILE:seamnav-server>")
add_dependencies(replica_test seamnav-server)
