// The EXIF orientation tag (0x0112) of a JPEG, which phones use instead of
// rotating the pixels. Internal to seamnav_ocr; pure and thread-safe.
#pragma once

#include <string_view>

namespace seamnav::ocr {

// The orientation in [1, 8] as defined by EXIF 2.3 (1 = upright, 3 = rotated
// 180 deg, 6 = display rotated 90 deg clockwise, 8 = 90 deg counter-
// clockwise, 2/4/5/7 mirrored variants). 1 when the bytes are not a JPEG, have
// no EXIF block, no orientation tag, or a malformed one: never reads out of
// bounds.
int JpegExifOrientation(std::string_view jpeg);

}  // namespace seamnav::ocr
