# tests of seamnav_storage
seamnav_test(storage_test SOURCES server/storage/storage_test.cc LIBS seamnav_storage)
