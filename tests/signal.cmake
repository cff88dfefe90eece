seamnav_test(fir_test SOURCES core/fir_test.cc LIBS seamnav_core_signal)
