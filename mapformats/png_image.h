// PNG images (ISO/IEC 15948, W3C PNG 2nd edition) decoded to luminance and
// alpha, 8 bits each: what a floor-plan image needs (floor_plan_image.h).
//
// Read: every colour type (grey, RGB, palette, grey + alpha, RGBA) at every
// bit depth the standard allows, tRNS transparency, the five row filters.
// Refused with a named reason: interlaced (Adam7) images, a bad signature,
// chunk CRC or zlib stream, chunks out of order, images larger than the
// caller's pixel limit (checked at the header, before anything is inflated),
// and data that inflates beyond what the header's size needs.
//
// Luminance is Rec. 601 (0.299 R + 0.587 G + 0.114 B); 16-bit samples keep
// their high byte.
//
// Thread safety: pure functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace seamnav::formats {

struct GreyAlphaImage {
  uint32_t width = 0, height = 0;
  // Row-major from the top row, width * height each.
  std::vector<uint8_t> luminance;
  std::vector<uint8_t> alpha;  // 255 opaque
};

// INVALID_ARGUMENT "PNG: <what is wrong>" (e.g. "PNG: IHDR: 30000 x 30000
// pixels is more than the 16777216 allowed"), naming the chunk where there is one.
core::StatusOr<GreyAlphaImage> DecodePng(std::string_view bytes, size_t max_pixels,
                                         uint32_t max_side);

// True when the bytes start with the PNG signature.
bool LooksLikePng(std::string_view bytes);

}  // namespace seamnav::formats
