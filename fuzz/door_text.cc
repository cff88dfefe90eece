// Door label matching (core/map/door_text.h): the input is "query\ndoor"
// (the OCR text and the map's text; without a newline both are the input).
#include <algorithm>
#include <string_view>

#include "core/map/door_text.h"
#include "fuzz_check.h"

namespace map = seamnav::core::map;

namespace {

void CheckKey(const map::DoorKey& k, std::string_view text) {
  FUZZ_CHECK(k.folded_text.size() <= text.size());
  FUZZ_CHECK(k.compact.size() <= k.folded_text.size());
  FUZZ_CHECK(k.digits.size() + k.letters.size() == k.compact.size());
  FUZZ_CHECK(k.ocr.size() == k.compact.size());
  FUZZ_CHECK(
      std::all_of(k.digits.begin(), k.digits.end(), [](char c) { return c >= '0' && c <= '9'; }));
  // Normalising is idempotent on the folded text.
  FUZZ_CHECK(map::NormaliseDoorText(k.folded_text).folded_text == k.folded_text);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Door labels are short; the edit distance is quadratic in their length.
  if (size > 512) return 0;
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const size_t nl = in.find('\n');
  const std::string_view query = nl == std::string_view::npos ? in : in.substr(0, nl);
  const std::string_view door = nl == std::string_view::npos ? in : in.substr(nl + 1);
  const map::DoorKey q = map::NormaliseDoorText(query);
  const map::DoorKey d = map::NormaliseDoorText(door);
  CheckKey(q, query);
  CheckKey(d, door);

  const auto m = map::MatchDoorText(q, d);
  if (q.compact.empty() || d.compact.empty()) FUZZ_CHECK(!m);
  if (m) {
    FUZZ_CHECK(m->score > 0.0 && m->score <= 1.0);
    FUZZ_CHECK(!m->reason.empty());
    FUZZ_CHECK(map::MatchKindName(m->kind) != nullptr);
    // Only the same text after folding scores 1, and it always does.
    FUZZ_CHECK((m->kind == map::MatchKind::kExact) == (q.folded_text == d.folded_text));
    // A different number is never an accepted match.
    if (q.digits != d.digits && q.ocr != d.ocr) FUZZ_CHECK(m->score < map::kAcceptScore);
  }
  // A label matches itself exactly.
  if (!q.compact.empty()) {
    const auto self = map::MatchDoorText(q, q);
    FUZZ_CHECK(self && self->kind == map::MatchKind::kExact && self->score == 1.0);
  }

  const int ab = map::EditDistance(query, door);
  FUZZ_CHECK(ab == map::EditDistance(door, query));
  FUZZ_CHECK(ab >= 0 && static_cast<size_t>(ab) <= std::max(query.size(), door.size()));
  FUZZ_CHECK(static_cast<size_t>(ab) >=
             std::max(query.size(), door.size()) - std::min(query.size(), door.size()));
  FUZZ_CHECK((ab == 0) == (query == door));
  return 0;
}
