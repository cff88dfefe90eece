#include "server/ocr/exif.h"

#include <cstddef>
#include <cstdint>

namespace seamnav::ocr {
namespace {

uint8_t Byte(std::string_view s, size_t i) { return static_cast<uint8_t>(s[i]); }

// Integers in the TIFF block in its byte order; callers check bounds.
uint32_t Read16(std::string_view s, size_t i, bool little) {
  return little ? (Byte(s, i) | (Byte(s, i + 1) << 8)) : ((Byte(s, i) << 8) | Byte(s, i + 1));
}
uint32_t Read32(std::string_view s, size_t i, bool little) {
  const uint32_t lo = Read16(s, i, little);
  const uint32_t hi = Read16(s, i + 2, little);
  return little ? (lo | (hi << 16)) : ((lo << 16) | hi);
}

// Orientation from a TIFF block ("II*\0" or "MM\0*", then IFD0).
int TiffOrientation(std::string_view tiff) {
  if (tiff.size() < 8) return 1;
  bool little;
  if (tiff.substr(0, 2) == "II") {
    little = true;
  } else if (tiff.substr(0, 2) == "MM") {
    little = false;
  } else {
    return 1;
  }
  if (Read16(tiff, 2, little) != 42) return 1;
  const uint32_t ifd = Read32(tiff, 4, little);
  if (ifd > tiff.size() || tiff.size() - ifd < 2) return 1;
  const uint32_t count = Read16(tiff, ifd, little);
  for (uint32_t e = 0; e < count; ++e) {
    const size_t entry = ifd + 2 + size_t{12} * e;
    if (entry + 12 > tiff.size()) return 1;
    if (Read16(tiff, entry, little) != 0x0112) continue;
    // Type SHORT (3), one value, stored in the first half of the value field.
    if (Read16(tiff, entry + 2, little) != 3 || Read32(tiff, entry + 4, little) != 1) return 1;
    const uint32_t value = Read16(tiff, entry + 8, little);
    return value >= 1 && value <= 8 ? static_cast<int>(value) : 1;
  }
  return 1;
}

}  // namespace

int JpegExifOrientation(std::string_view jpeg) {
  if (jpeg.size() < 4 || Byte(jpeg, 0) != 0xFF || Byte(jpeg, 1) != 0xD8) return 1;
  size_t pos = 2;
  // Marker segments up to the start of scan: FF xx, then a big-endian length
  // that counts itself but not the marker.
  while (pos + 4 <= jpeg.size()) {
    if (Byte(jpeg, pos) != 0xFF) return 1;
    const uint8_t marker = Byte(jpeg, pos + 1);
    if (marker == 0xFF) {  // fill byte
      ++pos;
      continue;
    }
    if (marker == 0xDA || marker == 0xD9) return 1;  // SOS / EOI: no EXIF before the image
    const size_t length = (size_t{Byte(jpeg, pos + 2)} << 8) | Byte(jpeg, pos + 3);
    if (length < 2 || pos + 2 + length > jpeg.size()) return 1;
    const std::string_view payload = jpeg.substr(pos + 4, length - 2);
    if (marker == 0xE1 && payload.size() >= 6 &&
        payload.substr(0, 6) == std::string_view("Exif\0\0", 6)) {
      return TiffOrientation(payload.substr(6));
    }
    pos += 2 + length;
  }
  return 1;
}

}  // namespace seamnav::ocr
