#include "client/logs/line_reader.h"

#include <algorithm>
#include <cstring>

namespace seamnav::logs {

std::unique_ptr<LineReader> LineReader::Open(const std::filesystem::path& path, bool strip_bom) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return nullptr;
  auto r = std::make_unique<LineReader>();
  r->file_.reset(f);
  r->strip_bom_ = strip_bom;
  return r;
}

bool LineReader::Next(std::string_view* line) {
  // Chunks grow from 4 KiB to 1 MiB: a short file costs a short buffer (each
  // chunk is zero-filled before the read), a long one large reads.
  constexpr size_t kFirstChunk = 4 << 10;
  constexpr size_t kMaxChunk = 1 << 20;
  while (true) {
    const char* begin = buffer_.data() + pos_;
    const size_t avail = buffer_.size() - pos_;
    if (const void* nl = std::memchr(begin, '\n', avail); nl != nullptr) {
      const size_t len = static_cast<size_t>(static_cast<const char*>(nl) - begin);
      *line = std::string_view(begin, len);
      pos_ += len + 1;
      break;
    }
    if (eof_) {
      if (avail == 0) return false;
      *line = std::string_view(begin, avail);  // last line without a newline
      pos_ = buffer_.size();
      break;
    }
    // Keep the partial line, read the next chunk after it.
    buffer_.erase(0, pos_);
    pos_ = 0;
    const size_t chunk = chunk_ == 0 ? kFirstChunk : std::min(2 * chunk_, kMaxChunk);
    chunk_ = chunk;
    const size_t old = buffer_.size();
    buffer_.resize(old + chunk);
    const size_t got = std::fread(buffer_.data() + old, 1, chunk, file_.get());
    buffer_.resize(old + got);
    if (got < chunk) {
      eof_ = true;
      error_ = std::ferror(file_.get()) != 0;
    }
  }
  if (strip_bom_) {
    strip_bom_ = false;
    if (line->substr(0, 3) == "\xEF\xBB\xBF") line->remove_prefix(3);
  }
  return true;
}

}  // namespace seamnav::logs
