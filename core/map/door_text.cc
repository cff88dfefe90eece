#include "core/map/door_text.h"

#include <algorithm>
#include <array>
#include <vector>

namespace seamnav::core::map {
namespace {

bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsAsciiLetter(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
// Token characters: ASCII letters and digits, and any byte of a UTF-8 sequence.
bool IsTokenChar(char c) {
  return IsDigit(c) || IsAsciiLetter(c) || static_cast<unsigned char>(c) >= 0x80;
}
char Lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }
bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

// Label words dropped in front of the number (lower case, UTF-8).
constexpr std::array<std::string_view, 14> kLabelWords = {
    "room",   "rm",     "raum", "door", "no",         "nr",         "num",
    "number", "zimmer", "zi",   "tuer", "t\xc3\xbcr", "t\xc3\x9cr", "nummer"};

bool IsLabelWord(std::string_view token) {
  return std::find(kLabelWords.begin(), kLabelWords.end(), token) != kLabelWords.end();
}

// "rm512" -> "512": a label word glued to a number.
std::string_view StripGluedLabel(std::string_view token) {
  for (std::string_view w : kLabelWords) {
    if (token.size() > w.size() && token.substr(0, w.size()) == w && IsDigit(token[w.size()])) {
      return token.substr(w.size());
    }
  }
  return token;
}

char OcrFold(char c) {
  switch (c) {
    case 'o':
      return '0';
    case 'l':
    case 'i':
      return '1';
    case 's':
      return '5';
    case 'b':
      return '8';
    default:
      return c;
  }
}

std::string Printable(std::string_view s) {
  std::string out;
  for (char c : s) {
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out.push_back(c);
  }
  return out;
}

}  // namespace

const char* MatchKindName(MatchKind kind) {
  switch (kind) {
    case MatchKind::kExact:
      return "exact";
    case MatchKind::kNormalised:
      return "normalised";
    case MatchKind::kDigits:
      return "digits";
    case MatchKind::kOcr:
      return "ocr";
    case MatchKind::kEditDistance:
      return "edit_distance";
  }
  return "unknown";
}

DoorKey NormaliseDoorText(std::string_view text) {
  DoorKey key;
  // Step 1.
  bool pending_space = false;
  for (char c : text) {
    if (IsSpace(c)) {
      pending_space = !key.folded_text.empty();
      continue;
    }
    if (pending_space) key.folded_text.push_back(' ');
    pending_space = false;
    key.folded_text.push_back(Lower(c));
  }
  // Step 2.
  std::vector<std::string_view> tokens;
  const std::string_view folded = key.folded_text;
  for (size_t i = 0; i < folded.size();) {
    if (!IsTokenChar(folded[i])) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < folded.size() && IsTokenChar(folded[j])) ++j;
    tokens.push_back(folded.substr(i, j - i));
    i = j;
  }
  // Step 3.
  size_t first = 0;
  while (first + 1 < tokens.size() && IsLabelWord(tokens[first])) ++first;
  // Step 4.
  for (size_t t = first; t < tokens.size(); ++t) {
    key.compact += t == first ? StripGluedLabel(tokens[t]) : tokens[t];
  }
  for (char c : key.compact) {
    (IsDigit(c) ? key.digits : key.letters).push_back(c);
    key.ocr.push_back(OcrFold(c));
  }
  return key;
}

int EditDistance(std::string_view a, std::string_view b) {
  const size_t n = a.size();
  const size_t m = b.size();
  // Three rolling rows: i-2, i-1, i.
  std::vector<int> prev2(m + 1), prev(m + 1), cur(m + 1);
  for (size_t j = 0; j <= m; ++j) prev[j] = static_cast<int>(j);
  for (size_t i = 1; i <= n; ++i) {
    cur[0] = static_cast<int>(i);
    for (size_t j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      int d = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d = std::min(d, prev2[j - 2] + 1);
      }
      cur[j] = d;
    }
    std::swap(prev2, prev);
    std::swap(prev, cur);
  }
  return prev[m];
}

std::optional<TextMatch> MatchDoorText(const DoorKey& query, const DoorKey& door) {
  if (query.compact.empty() || door.compact.empty()) return std::nullopt;
  std::optional<TextMatch> best;
  auto offer = [&](double score, MatchKind kind, std::string reason) {
    if (!best || score > best->score) best = TextMatch{score, kind, std::move(reason)};
  };
  const std::string q = Printable(query.compact);
  const std::string d = Printable(door.compact);

  if (query.folded_text == door.folded_text) offer(1.0, MatchKind::kExact, "same text");
  if (query.compact == door.compact) {
    offer(0.97, MatchKind::kNormalised, "same after normalisation: '" + q + "'");
  }
  if (!query.digits.empty() && query.digits == door.digits && query.compact != door.compact) {
    if (query.letters.empty() != door.letters.empty()) {
      offer(0.85, MatchKind::kDigits,
            "same digits '" + query.digits + "', letters '" +
                Printable(query.letters.empty() ? door.letters : query.letters) + "' only on the " +
                (query.letters.empty() ? "door" : "query"));
    } else {
      offer(0.45, MatchKind::kDigits,
            "same digits '" + query.digits + "' but letters '" + Printable(query.letters) +
                "' vs '" + Printable(door.letters) + "'");
    }
  }
  if (query.ocr == door.ocr && query.compact != door.compact) {
    int confusions = 0;
    std::string first;
    for (size_t i = 0; i < query.compact.size(); ++i) {
      if (query.compact[i] == door.compact[i]) continue;
      if (confusions++ == 0) {
        first = std::string("'") + query.compact[i] + "'->'" + door.compact[i] + "'";
      }
    }
    const double score = std::max(0.70, 0.88 - 0.06 * (confusions - 1));
    offer(score, MatchKind::kOcr,
          confusions == 1
              ? "OCR confusion " + first
              : "OCR confusions (" + std::to_string(confusions) + ", first " + first + ")");
  }
  const size_t len = std::max(query.ocr.size(), door.ocr.size());
  if (len >= 3 && query.ocr != door.ocr) {
    const int allowed = len >= 6 ? 2 : 1;
    const int dist = EditDistance(query.ocr, door.ocr);
    if (dist <= allowed) {
      const double score = 0.75 * (1.0 - static_cast<double>(dist) / static_cast<double>(len));
      offer(score, MatchKind::kEditDistance,
            std::to_string(dist) + (dist == 1 ? " edit" : " edits") + " between '" + q + "' and '" +
                d + "'");
    }
  }
  return best;
}

}  // namespace seamnav::core::map
