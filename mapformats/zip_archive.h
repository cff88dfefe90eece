// The files of a ZIP archive (PKWARE APPNOTE 6.3), read from memory: what an
// IMDF archive is. Stored (method 0) and deflated (method 8) entries; ZIP64,
// encryption, multi-disk archives and other methods are refused by name.
// Folders (names ending in '/') are skipped.
//
// Bounded: at most max_files entries, none larger than max_file_bytes
// uncompressed and at most max_total_bytes in all, each checked against its
// declared size while it is inflated (so a zip bomb stops at the limit) and
// against its CRC-32.
//
// Thread safety: a pure function.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace seamnav::formats {

// One file of a multi-file map: a ZIP entry, an IMDF file (imdf.h).
struct NamedFile {
  std::string name;  // as stored: "venue/level.geojson"
  std::string content;
};
using ZipEntry = NamedFile;

struct ZipLimits {
  size_t max_files = 64;
  size_t max_file_bytes = size_t{16} << 20;
  size_t max_total_bytes = size_t{64} << 20;
};

// INVALID_ARGUMENT naming the entry and the problem ("zip: entry 3
// (level.geojson): CRC-32 mismatch") when the bytes are not such an archive.
core::StatusOr<std::vector<ZipEntry>> ReadZip(std::string_view bytes, const ZipLimits& limits = {});

// True if the bytes start like a ZIP archive (a local file header).
bool LooksLikeZip(std::string_view bytes);

}  // namespace seamnav::formats
