# tests of seamnav_ocr: real Tesseract on images rendered in the test (Leptonica's built-in
# bitmap font), plus the core's door-text matcher to check the candidates are usable.
seamnav_test(ocr_test SOURCES server/ocr/ocr_test.cc
             LIBS seamnav_ocr seamnav_core_map PkgConfig::LEPTONICA)
