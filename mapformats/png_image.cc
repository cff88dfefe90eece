#include "mapformats/png_image.h"

#include <zlib.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <string>

namespace seamnav::formats {

namespace {

constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

core::Status Bad(const std::string& what) { return core::InvalidArgument("PNG: " + what); }

uint32_t Be32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}

int Paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

uint8_t Luma(int r, int g, int b) {
  return static_cast<uint8_t>((299 * r + 587 * g + 114 * b + 500) / 1000);
}

}  // namespace

bool LooksLikePng(std::string_view bytes) {
  return bytes.size() >= sizeof kSignature &&
         std::memcmp(bytes.data(), kSignature, sizeof kSignature) == 0;
}

core::StatusOr<GreyAlphaImage> DecodePng(std::string_view bytes, size_t max_pixels,
                                         uint32_t max_side) {
  if (!LooksLikePng(bytes)) return Bad("not a PNG file (bad signature)");
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t at = sizeof kSignature;
  uint32_t width = 0, height = 0;
  int depth = 0, colour = -1;
  bool have_header = false, have_end = false, idat_done = false, in_idat = false;
  std::vector<std::array<uint8_t, 4>> palette;  // RGBA
  int trns_grey = -1, trns_r = -1, trns_g = -1, trns_b = -1;
  std::string compressed;
  for (int chunk = 0; at < bytes.size() && !have_end; ++chunk) {
    if (bytes.size() - at < 12) return Bad("truncated chunk at byte " + std::to_string(at));
    const uint32_t length = Be32(data + at);
    const std::string type(bytes.substr(at + 4, 4));
    if (length > bytes.size() - at - 12) {
      return Bad(type + ": length " + std::to_string(length) + " runs past the end of the file");
    }
    const unsigned char* body = data + at + 8;
    const uint32_t crc = Be32(body + length);
    if (crc32(crc32(0L, Z_NULL, 0), data + at + 4, length + 4) != crc) {
      return Bad(type + ": CRC mismatch (chunk " + std::to_string(chunk) + ")");
    }
    at += 12 + length;
    if (chunk == 0 && type != "IHDR") return Bad("the first chunk is " + type + ", not IHDR");
    if (in_idat && type != "IDAT") {
      in_idat = false;
      idat_done = true;
    }
    if (type == "IHDR") {
      if (have_header) return Bad("IHDR: a second header");
      if (length != 13) return Bad("IHDR: length " + std::to_string(length) + " (need 13)");
      width = Be32(body);
      height = Be32(body + 4);
      depth = body[8];
      colour = body[9];
      if (body[10] != 0 || body[11] != 0) return Bad("IHDR: unknown compression or filter method");
      if (body[12] != 0) {
        return Bad("IHDR: interlaced (Adam7) images are not read; save it without interlacing");
      }
      if (width == 0 || height == 0) return Bad("IHDR: the image has no pixels");
      if (width > max_side || height > max_side ||
          static_cast<uint64_t>(width) * height > max_pixels) {
        return Bad("IHDR: " + std::to_string(width) + " x " + std::to_string(height) +
                   " pixels is more than allowed (each side at most " + std::to_string(max_side) +
                   ", at most " + std::to_string(max_pixels) + " pixels)");
      }
      const bool ok =
          (colour == 0 && (depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16)) ||
          (colour == 3 && (depth == 1 || depth == 2 || depth == 4 || depth == 8)) ||
          ((colour == 2 || colour == 4 || colour == 6) && (depth == 8 || depth == 16));
      if (!ok) {
        return Bad("IHDR: colour type " + std::to_string(colour) + " with bit depth " +
                   std::to_string(depth) + " is not valid PNG");
      }
      have_header = true;
    } else if (type == "PLTE") {
      if (length % 3 != 0 || length == 0 || length > 3 * 256) {
        return Bad("PLTE: length " + std::to_string(length) + " (need 3..768, a multiple of 3)");
      }
      palette.clear();
      for (uint32_t i = 0; i < length; i += 3) {
        palette.push_back({body[i], body[i + 1], body[i + 2], 255});
      }
    } else if (type == "tRNS") {
      if (colour == 3) {
        if (length > palette.size()) return Bad("tRNS: more entries than the palette");
        for (uint32_t i = 0; i < length; ++i) palette[i][3] = body[i];
      } else if (colour == 0 && length == 2) {
        trns_grey = (body[0] << 8) | body[1];
      } else if (colour == 2 && length == 6) {
        trns_r = (body[0] << 8) | body[1];
        trns_g = (body[2] << 8) | body[3];
        trns_b = (body[4] << 8) | body[5];
      } else {
        return Bad("tRNS: not valid for colour type " + std::to_string(colour));
      }
    } else if (type == "IDAT") {
      if (idat_done) return Bad("IDAT: the image data chunks are not consecutive");
      in_idat = true;
      compressed.append(reinterpret_cast<const char*>(body), length);
    } else if (type == "IEND") {
      have_end = true;
    } else if ((type[0] & 0x20) == 0) {
      return Bad(type + ": unknown critical chunk");
    }
  }
  if (!have_header) return Bad("no IHDR");
  if (colour == 3 && palette.empty()) return Bad("PLTE: missing for a palette image");
  if (compressed.empty()) return Bad("IDAT: no image data");

  const int channels = colour == 0 ? 1 : colour == 2 ? 3 : colour == 3 ? 1 : colour == 4 ? 2 : 4;
  const size_t bits_per_pixel = static_cast<size_t>(channels) * depth;
  const size_t row_bytes = (width * bits_per_pixel + 7) / 8;
  const size_t bpp = std::max<size_t>(1, bits_per_pixel / 8);  // filter byte distance
  const size_t raw_size = (row_bytes + 1) * height;
  std::vector<uint8_t> raw(raw_size);
  {
    z_stream z{};
    if (inflateInit(&z) != Z_OK) return Bad("zlib: cannot start inflating");
    z.next_in = reinterpret_cast<Bytef*>(compressed.data());
    z.avail_in = static_cast<uInt>(compressed.size());
    z.next_out = raw.data();
    z.avail_out = static_cast<uInt>(raw.size());
    const int rc = inflate(&z, Z_FINISH);
    const size_t produced = raw.size() - z.avail_out;
    inflateEnd(&z);
    if (rc == Z_BUF_ERROR && produced == raw.size()) {
      return Bad("IDAT: the data inflates to more than the " + std::to_string(raw.size()) +
                 " bytes a " + std::to_string(width) + " x " + std::to_string(height) +
                 " image has");
    }
    if (rc != Z_STREAM_END) {
      return Bad("IDAT: bad zlib stream (" + std::string(z.msg != nullptr ? z.msg : "truncated") +
                 ")");
    }
    if (produced != raw.size()) {
      return Bad("IDAT: " + std::to_string(produced) + " bytes of image data, need " +
                 std::to_string(raw.size()));
    }
  }
  // Unfilter in place, row by row.
  for (uint32_t y = 0; y < height; ++y) {
    uint8_t* row = raw.data() + y * (row_bytes + 1);
    const uint8_t filter = row[0];
    uint8_t* cur = row + 1;
    const uint8_t* prev = y > 0 ? cur - (row_bytes + 1) : nullptr;
    switch (filter) {
      case 0:
        break;
      case 1:
        for (size_t i = bpp; i < row_bytes; ++i)
          cur[i] = static_cast<uint8_t>(cur[i] + cur[i - bpp]);
        break;
      case 2:
        if (prev != nullptr) {
          for (size_t i = 0; i < row_bytes; ++i) cur[i] = static_cast<uint8_t>(cur[i] + prev[i]);
        }
        break;
      case 3:
        for (size_t i = 0; i < row_bytes; ++i) {
          const int a = i >= bpp ? cur[i - bpp] : 0;
          const int b = prev != nullptr ? prev[i] : 0;
          cur[i] = static_cast<uint8_t>(cur[i] + ((a + b) >> 1));
        }
        break;
      case 4:
        for (size_t i = 0; i < row_bytes; ++i) {
          const int a = i >= bpp ? cur[i - bpp] : 0;
          const int b = prev != nullptr ? prev[i] : 0;
          const int c = (i >= bpp && prev != nullptr) ? prev[i - bpp] : 0;
          cur[i] = static_cast<uint8_t>(cur[i] + Paeth(a, b, c));
        }
        break;
      default:
        return Bad("IDAT: row " + std::to_string(y) + " has unknown filter type " +
                   std::to_string(filter));
    }
  }
  GreyAlphaImage image;
  image.width = width;
  image.height = height;
  const size_t pixels = static_cast<size_t>(width) * height;
  image.luminance.resize(pixels);
  image.alpha.assign(pixels, 255);
  for (uint32_t y = 0; y < height; ++y) {
    const uint8_t* row = raw.data() + y * (row_bytes + 1) + 1;
    uint8_t* lum = image.luminance.data() + static_cast<size_t>(y) * width;
    uint8_t* alpha = image.alpha.data() + static_cast<size_t>(y) * width;
    for (uint32_t x = 0; x < width; ++x) {
      if (depth < 8) {  // grey or palette, packed from the high bits
        const size_t bit = static_cast<size_t>(x) * depth;
        const int v = (row[bit / 8] >> (8 - depth - bit % 8)) & ((1 << depth) - 1);
        if (colour == 3) {
          if (static_cast<size_t>(v) >= palette.size()) {
            return Bad("IDAT: palette index " + std::to_string(v) + " beyond the " +
                       std::to_string(palette.size()) + " entries");
          }
          const auto& e = palette[v];
          lum[x] = Luma(e[0], e[1], e[2]);
          alpha[x] = e[3];
        } else {
          lum[x] = static_cast<uint8_t>(v * 255 / ((1 << depth) - 1));
          if (v == trns_grey) alpha[x] = 0;
        }
        continue;
      }
      const size_t step = depth / 8;
      const uint8_t* px = row + static_cast<size_t>(x) * channels * step;
      auto sample = [&](int c) {  // full value, and the high byte
        return step == 2 ? (px[2 * c] << 8) | px[2 * c + 1] : int{px[c]};
      };
      auto high = [&](int c) { return px[c * step]; };
      switch (colour) {
        case 0:
          lum[x] = high(0);
          if (sample(0) == trns_grey) alpha[x] = 0;
          break;
        case 2:
          lum[x] = Luma(high(0), high(1), high(2));
          if (sample(0) == trns_r && sample(1) == trns_g && sample(2) == trns_b) alpha[x] = 0;
          break;
        case 3: {
          if (px[0] >= palette.size()) {
            return Bad("IDAT: palette index " + std::to_string(px[0]) + " beyond the " +
                       std::to_string(palette.size()) + " entries");
          }
          const auto& e = palette[px[0]];
          lum[x] = Luma(e[0], e[1], e[2]);
          alpha[x] = e[3];
          break;
        }
        case 4:
          lum[x] = high(0);
          alpha[x] = high(1);
          break;
        default:
          lum[x] = Luma(high(0), high(1), high(2));
          alpha[x] = high(3);
          break;
      }
    }
  }
  return image;
}

}  // namespace seamnav::formats
