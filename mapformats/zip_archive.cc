#include "mapformats/zip_archive.h"

#include <algorithm>
#include <cstdint>

#include <zlib.h>

namespace seamnav::formats {
namespace {

constexpr uint32_t kLocalHeader = 0x04034b50;
constexpr uint32_t kCentralHeader = 0x02014b50;
constexpr uint32_t kEndOfCentral = 0x06054b50;
constexpr size_t kEndOfCentralSize = 22;
constexpr size_t kCentralSize = 46;
constexpr size_t kLocalSize = 30;

uint16_t U16(std::string_view b, size_t at) {
  return static_cast<uint16_t>(static_cast<uint8_t>(b[at]) |
                               (static_cast<uint8_t>(b[at + 1]) << 8));
}
uint32_t U32(std::string_view b, size_t at) {
  return static_cast<uint32_t>(U16(b, at)) | (static_cast<uint32_t>(U16(b, at + 2)) << 16);
}

core::Status Bad(const std::string& what) { return core::InvalidArgument("zip: " + what); }

// Raw deflate of `in` into exactly `size` bytes; false if it does not give them.
bool Inflate(std::string_view in, size_t size, std::string* out) {
  // One byte more than declared, so that data that inflates to more fails.
  out->assign(size + 1, '\0');
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) return false;
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out->data());
  z.avail_out = static_cast<uInt>(size + 1);
  const int rc = inflate(&z, Z_FINISH);
  const bool done = rc == Z_STREAM_END && z.total_out == size;
  inflateEnd(&z);
  out->resize(size);
  return done;
}

}  // namespace

bool LooksLikeZip(std::string_view bytes) {
  return bytes.size() >= 4 && U32(bytes, 0) == kLocalHeader;
}

core::StatusOr<std::vector<ZipEntry>> ReadZip(std::string_view bytes, const ZipLimits& limits) {
  if (bytes.size() < kEndOfCentralSize || bytes.size() > (size_t{1} << 32)) {
    return Bad("not a ZIP archive (" + std::to_string(bytes.size()) + " bytes)");
  }
  // The end of central directory record: within the last 22 + 65535 bytes.
  size_t eocd = std::string_view::npos;
  const size_t lowest =
      bytes.size() > kEndOfCentralSize + 0xffff ? bytes.size() - kEndOfCentralSize - 0xffff : 0;
  for (size_t at = bytes.size() - kEndOfCentralSize + 1; at-- > lowest;) {
    if (U32(bytes, at) == kEndOfCentral) {
      eocd = at;
      break;
    }
  }
  if (eocd == std::string_view::npos) return Bad("no end of central directory (not a ZIP archive)");
  if (U16(bytes, eocd + 4) != 0 || U16(bytes, eocd + 6) != 0) {
    return Bad("multi-disk archives are not supported");
  }
  const size_t entries = U16(bytes, eocd + 10);
  const uint32_t dir_size = U32(bytes, eocd + 12);
  const uint32_t dir_offset = U32(bytes, eocd + 16);
  if (entries == 0xffff || dir_size == 0xffffffff || dir_offset == 0xffffffff) {
    return Bad("ZIP64 archives are not supported");
  }
  if (static_cast<uint64_t>(dir_offset) + dir_size > eocd) {
    return Bad("the central directory lies outside the archive");
  }
  if (entries > limits.max_files) {
    return Bad(std::to_string(entries) + " entries (limit " + std::to_string(limits.max_files) +
               ")");
  }
  std::vector<ZipEntry> out;
  size_t total = 0;
  size_t at = dir_offset;
  for (size_t i = 0; i < entries; ++i) {
    const std::string where = "entry " + std::to_string(i);
    if (at + kCentralSize > eocd || U32(bytes, at) != kCentralHeader) {
      return Bad(where + ": no central directory header");
    }
    const uint16_t flags = U16(bytes, at + 8);
    const uint16_t method = U16(bytes, at + 10);
    const uint32_t crc = U32(bytes, at + 16);
    const uint32_t packed = U32(bytes, at + 20);
    const uint32_t size = U32(bytes, at + 24);
    const size_t name_len = U16(bytes, at + 28);
    const size_t extra_len = U16(bytes, at + 30);
    const size_t comment_len = U16(bytes, at + 32);
    const uint32_t local = U32(bytes, at + 42);
    if (at + kCentralSize + name_len + extra_len + comment_len > eocd) {
      return Bad(where + ": its name runs past the central directory");
    }
    const std::string name(bytes.substr(at + kCentralSize, name_len));
    at += kCentralSize + name_len + extra_len + comment_len;
    const std::string named = where + " (" + name + ")";
    if (!name.empty() && name.back() == '/') continue;  // a folder
    if ((flags & 1) != 0) return Bad(named + ": encrypted entries are not supported");
    if (packed == 0xffffffff || size == 0xffffffff) return Bad(named + ": ZIP64 is not supported");
    if (method != 0 && method != 8) {
      return Bad(named + ": compression method " + std::to_string(method) +
                 " is not supported (stored or deflated only)");
    }
    if (size > limits.max_file_bytes) {
      return Bad(named + ": " + std::to_string(size) + " bytes uncompressed (limit " +
                 std::to_string(limits.max_file_bytes) + ")");
    }
    total += size;
    if (total > limits.max_total_bytes) {
      return Bad("more than " + std::to_string(limits.max_total_bytes) +
                 " bytes uncompressed in all");
    }
    if (static_cast<uint64_t>(local) + kLocalSize > dir_offset ||
        U32(bytes, local) != kLocalHeader) {
      return Bad(named + ": no local header where the directory says");
    }
    const size_t data =
        static_cast<size_t>(local) + kLocalSize + U16(bytes, local + 26) + U16(bytes, local + 28);
    if (static_cast<uint64_t>(data) + packed > dir_offset) {
      return Bad(named + ": its data runs past the central directory");
    }
    const std::string_view stored = bytes.substr(data, packed);
    ZipEntry entry;
    entry.name = name;
    if (method == 0) {
      if (packed != size) return Bad(named + ": stored sizes differ");
      entry.content.assign(stored);
    } else if (!Inflate(stored, size, &entry.content)) {
      return Bad(named + ": the deflated data does not inflate to " + std::to_string(size) +
                 " bytes");
    }
    const uLong got = crc32(0L, reinterpret_cast<const Bytef*>(entry.content.data()),
                            static_cast<uInt>(entry.content.size()));
    if (got != crc) return Bad(named + ": CRC-32 mismatch");
    out.push_back(std::move(entry));
  }
  return out;
}

}  // namespace seamnav::formats
