// Lines of a text file, read in bounded chunks (4 KiB at first, doubling up
// to 1 MiB at a time, however large the file): each without its newline, the last one also when the
// file does not end in one. The log readers share it.
//
// Not thread-safe; one reader per file.
#pragma once

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace seamnav::logs {

class LineReader {
 public:
  // nullptr if the file cannot be opened. strip_bom: the first line loses a
  // leading UTF-8 byte order mark.
  static std::unique_ptr<LineReader> Open(const std::filesystem::path& path,
                                          bool strip_bom = false);

  // The next line into *line (valid until the next call); false at the end
  // of the file or on a read error (see error()).
  bool Next(std::string_view* line);
  // A read error ended the file early.
  bool error() const { return error_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::string buffer_;  // bounded chunk of the file
  size_t pos_ = 0;      // start of the unread part of buffer_
  size_t chunk_ = 0;    // size of the last read, 0 before the first
  bool eof_ = false;
  bool error_ = false;
  bool strip_bom_ = false;
};

}  // namespace seamnav::logs
