# Snapshots of the navigation state: the archive (core/state_archive.h), the
# navigator's SaveState/LoadState, and a session restored from a snapshot
# against the uninterrupted run (simulated walks and, when present, the IPIN
# and ILC recordings).
seamnav_test(state_archive_test SOURCES core/state_archive_test.cc LIBS seamnav_core_base)
seamnav_test(navigator_snapshot_test SOURCES core/navigator_snapshot_test.cc
             LIBS seamnav_core seamnav_sim)
seamnav_test(session_snapshot_test SOURCES session/session_snapshot_test.cc
                                           ${PROJECT_SOURCE_DIR}/client/sim/demo_map.cc
             LIBS seamnav_session seamnav_client)
seamnav_test(snapshot_data_test SOURCES data/snapshot_data_test.cc
             LIBS seamnav_replay seamnav_mapformats)
