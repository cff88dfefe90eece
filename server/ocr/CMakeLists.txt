# seamnav_ocr: door-number OCR with Tesseract 5 and Leptonica (Debian 12:
# libtesseract-dev, libleptonica-dev; the language data is tesseract-ocr-eng).
# Both ship pkg-config files (tesseract.pc, lept.pc). GLOBAL so the tests,
# which render their images with Leptonica, can link PkgConfig::LEPTONICA.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TESSERACT REQUIRED IMPORTED_TARGET GLOBAL tesseract>=5)
pkg_check_modules(LEPTONICA REQUIRED IMPORTED_TARGET GLOBAL lept>=1.80)

add_library(seamnav_ocr STATIC door_ocr.cc exif.cc)
target_include_directories(seamnav_ocr PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_ocr PUBLIC seamnav_core_base
                                  PRIVATE PkgConfig::TESSERACT PkgConfig::LEPTONICA Threads::Threads)
seamnav_target_settings(seamnav_ocr)
