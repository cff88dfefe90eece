seamnav_test(ipin_log_test SOURCES client/ipin_log_test.cc LIBS seamnav_logs)
seamnav_test(navigator_test SOURCES core/navigator_test.cc LIBS seamnav_core)
seamnav_test(replay_test SOURCES client/replay_test.cc LIBS seamnav_replay)
seamnav_test(ipin_detection_data_test SOURCES data/ipin_detection_test.cc LIBS seamnav_replay)
