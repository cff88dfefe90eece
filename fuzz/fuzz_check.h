// Shared by the fuzz targets: invariant checks that abort (so libFuzzer
// keeps the input as a crash) and a scratch file for the readers that only
// open paths.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

// An invariant of the parser under test. Not assert(): the targets are built
// with NDEBUG (RelWithDebInfo) and the checks must stay on.
#define FUZZ_CHECK(cond)                                                                \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)

namespace seamnav::fuzz {

// One file per process, rewritten for every input: the IPIN and GnssLogger
// readers (and the native replay) read files through their own buffered
// readers, which is part of what is under test. TMPDIR is honoured, so
// scripts/fuzz can put it on tmpfs.
inline const std::filesystem::path& ScratchFile(const char* name) {
  static const std::filesystem::path path = [name] {
    const char* dir = std::getenv("TMPDIR");
    return std::filesystem::path(dir && *dir ? dir : "/tmp") /
           (std::string("seamnav-fuzz-") + name + "-" + std::to_string(getpid()));
  }();
  return path;
}

inline const std::filesystem::path& WriteScratch(const char* name, const uint8_t* data,
                                                 size_t size) {
  const auto& path = ScratchFile(name);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  FUZZ_CHECK(f != nullptr);
  FUZZ_CHECK(size == 0 || std::fwrite(data, 1, size, f) == size);
  FUZZ_CHECK(std::fclose(f) == 0);
  return path;
}

}  // namespace seamnav::fuzz
