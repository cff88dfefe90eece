// Where the shared real recordings live. Data-driven tests call
// SEAMNAV_REQUIRE_DATA("oxford-steps") and skip cleanly when it is absent.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

namespace seamnav::testing {

// $SEAMNAV_DATA_DIR, else <source>/../shared/data, if it exists.
inline std::optional<std::filesystem::path> DataDir() {
  if (const char* env = std::getenv("SEAMNAV_DATA_DIR"); env != nullptr && *env != '\0') {
    std::filesystem::path p(env);
    if (std::filesystem::is_directory(p)) return p;
    return std::nullopt;
  }
  std::filesystem::path p = std::filesystem::path(SEAMNAV_SOURCE_DIR) / ".." / "shared" / "data";
  if (std::filesystem::is_directory(p)) return std::filesystem::canonical(p);
  return std::nullopt;
}

// The files of dir whose extension is ext (e.g. ".txt"), sorted by path.
inline std::vector<std::filesystem::path> FilesWithExtension(const std::filesystem::path& dir,
                                                             std::string_view ext) {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ext) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace seamnav::testing

#define SEAMNAV_REQUIRE_DATA(sub)                                                   \
  const auto seamnav_data_root = ::seamnav::testing::DataDir();                     \
  if (!seamnav_data_root || !std::filesystem::exists(*seamnav_data_root / (sub))) { \
    GTEST_SKIP() << "recordings not present: " << (sub);                            \
  }                                                                                 \
  const std::filesystem::path data_dir = *seamnav_data_root / (sub)
