# Snapshots of the navigation state: the archive (core/state_archive.h), the
# navigator's SaveState/LoadState, and a session restored from a snapshot
# against the uninterrupted run (simulated walks and, when present, the IPIN
# and ILC recordings).
seamnav_test(state_archive_test SOURCES core/state_archive_test.cc LIBS seamnav_core_base)
seamnav_test(navigator_snapshot_test SOURCES core/navigator_snapshot_test.cc
             LIBS seamnav_core seamnav_sim)
