// PNG files made in memory for tests: any colour type and bit depth, one
// filter type for every row, and knobs to break them (what the floor-plan
// image reader must refuse).
#pragma once

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <zlib.h>

namespace seamnav::testing {

struct PngWriterOptions {
  int colour = 6;  // 0 grey, 2 RGB, 3 palette, 4 grey + alpha, 6 RGBA
  int depth = 8;
  int filter = 0;  // 0..4, every row
  bool interlaced = false;
  std::string palette;  // PLTE body (colour 3)
  std::string trns;     // tRNS body, if any
  // Breakage: the header's declared size instead of the data's (0: real),
  // a CRC off by one on IDAT, extra bytes after the pixel data, the data cut.
  uint32_t declared_width = 0, declared_height = 0;
  bool bad_crc = false;
  size_t extra_bytes = 0;
  size_t cut_bytes = 0;
};

inline void PngPutU32(std::string* out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<char>((v >> s) & 0xff));
}

inline void PngChunk(std::string* out, const char* type, const std::string& body,
                     bool bad_crc = false) {
  PngPutU32(out, static_cast<uint32_t>(body.size()));
  std::string typed = std::string(type, 4) + body;
  out->append(typed);
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, reinterpret_cast<const Bytef*>(typed.data()), static_cast<uInt>(typed.size()));
  PngPutU32(out, static_cast<uint32_t>(crc) + (bad_crc ? 1 : 0));
}

// `rows`: each row's packed sample bytes (row_bytes each, before filtering).
inline std::string WritePng(uint32_t width, uint32_t height, const std::vector<std::string>& rows,
                            const PngWriterOptions& o = {}) {
  const int channels = o.colour == 0 || o.colour == 3 ? 1
                       : o.colour == 2                ? 3
                       : o.colour == 4                ? 2
                                                      : 4;
  const size_t bpp = std::max<size_t>(1, static_cast<size_t>(channels) * o.depth / 8);
  std::string raw;
  std::string prev;
  for (const std::string& row : rows) {
    raw.push_back(static_cast<char>(o.filter));
    for (size_t i = 0; i < row.size(); ++i) {
      const int x = static_cast<uint8_t>(row[i]);
      const int a = i >= bpp ? static_cast<uint8_t>(row[i - bpp]) : 0;
      const int b = prev.empty() ? 0 : static_cast<uint8_t>(prev[i]);
      const int c = (i >= bpp && !prev.empty()) ? static_cast<uint8_t>(prev[i - bpp]) : 0;
      int predicted = 0;
      switch (o.filter) {
        case 1:
          predicted = a;
          break;
        case 2:
          predicted = b;
          break;
        case 3:
          predicted = (a + b) / 2;
          break;
        case 4: {
          const int p = a + b - c;
          const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          predicted = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
          break;
        }
        default:
          break;
      }
      raw.push_back(static_cast<char>((x - predicted) & 0xff));
    }
    prev = row;
  }
  raw.append(o.extra_bytes, '\0');
  uLongf size = compressBound(static_cast<uLong>(raw.size()));
  std::string z(size, '\0');
  compress2(reinterpret_cast<Bytef*>(z.data()), &size, reinterpret_cast<const Bytef*>(raw.data()),
            static_cast<uLong>(raw.size()), 6);
  z.resize(size - std::min<size_t>(o.cut_bytes, size));

  std::string out("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  PngPutU32(&ihdr, o.declared_width != 0 ? o.declared_width : width);
  PngPutU32(&ihdr, o.declared_height != 0 ? o.declared_height : height);
  ihdr.push_back(static_cast<char>(o.depth));
  ihdr.push_back(static_cast<char>(o.colour));
  ihdr.push_back(0);
  ihdr.push_back(0);
  ihdr.push_back(o.interlaced ? 1 : 0);
  PngChunk(&out, "IHDR", ihdr);
  if (!o.palette.empty()) PngChunk(&out, "PLTE", o.palette);
  if (!o.trns.empty()) PngChunk(&out, "tRNS", o.trns);
  // The data in two IDAT chunks, as encoders split it.
  const size_t half = z.size() / 2;
  PngChunk(&out, "IDAT", z.substr(0, half));
  PngChunk(&out, "IDAT", z.substr(half), o.bad_crc);
  PngChunk(&out, "IEND", "");
  return out;
}

// An RGBA image from a function of (x, y) returning {r, g, b, a}.
template <typename F>
std::string WriteRgbaPng(uint32_t width, uint32_t height, F pixel, PngWriterOptions o = {}) {
  std::vector<std::string> rows;
  for (uint32_t y = 0; y < height; ++y) {
    std::string row;
    for (uint32_t x = 0; x < width; ++x) {
      const auto [r, g, b, a] = pixel(x, y);
      row +=
          {static_cast<char>(r), static_cast<char>(g), static_cast<char>(b), static_cast<char>(a)};
    }
    rows.push_back(std::move(row));
  }
  o.colour = 6;
  o.depth = 8;
  return WritePng(width, height, rows, o);
}

}  // namespace seamnav::testing
