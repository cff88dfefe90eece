// Fuzzy matching of door labels: the text a phone's OCR read off a door
// (Zeng et al. 2018, section III.A.1) against the text the map stores.
//
// Normalisation (NormaliseDoorText), in this order:
//  1. ASCII letters to lower case; runs of whitespace to one space; trimmed.
//     Bytes >= 0x80 (UTF-8) are kept as letters.
//  2. Split into tokens of letters and digits; everything else (spaces, "-",
//     ".", "/", "#", ...) separates tokens and is dropped.
//  3. Leading label words are dropped while another token follows:
//     room, rm, raum, door, no, nr, num, number, zimmer, zi, tuer, tür, also
//     glued to a number ("Rm512", "No.5"). "Room No. 5-12" -> tokens "5","12".
//  4. compact = the remaining tokens concatenated ("512", "a105");
//     digits / letters = its digits / its other characters;
//     ocr = compact with the classic OCR confusions folded to digits:
//     o -> 0, l and i -> 1, s -> 5, b -> 8.
//
// Scores (MatchDoorText): the highest of the rules that apply.
//   1.00  kExact       same text after step 1 ("Room 512" vs "room  512")
//   0.97  kNormalised  same compact form ("5-12", "5.12", "Room 512", "Rm. 512" vs "512")
//   0.88  kOcr         same after OCR folding, one confusion ("5l2", "S12" vs "512");
//                      minus 0.06 per further confusion, at least 0.70
//   0.85  kDigits      same digits, letters on one side only ("512" vs "A512", "512a")
//   0.45  kDigits      same digits but different letters ("A512" vs "B512": other wing)
//   0.75 * (1 - d / L) kEditDistance: d edits (insert, delete, substitute, swap of
//                      neighbours; Damerau OSA) between the ocr forms, L the longer
//                      length; only for L >= 3 and d <= 1 (d <= 2 for L >= 6):
//                      "513" vs "512" -> 0.50, "1250" vs "1205" -> 0.56
// Anything else is no match. So a different number is at most a weak
// candidate (edit-distance scores stay below 0.75), never an acceptable one
// (kAcceptScore), and short numbers two edits apart ("215" vs "512") do not
// match at all.
// Pure functions; thread-safe.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace seamnav::core::map {

// Score from which a match is taken as the door photographed.
inline constexpr double kAcceptScore = 0.8;

struct DoorKey {
  std::string folded_text;  // step 1
  std::string compact;      // step 4
  std::string digits;
  std::string letters;
  std::string ocr;
};

DoorKey NormaliseDoorText(std::string_view text);

enum class MatchKind { kExact, kNormalised, kDigits, kOcr, kEditDistance };
const char* MatchKindName(MatchKind kind);

struct TextMatch {
  double score = 0.0;  // [0, 1]
  MatchKind kind = MatchKind::kExact;
  std::string reason;  // human-readable, e.g. "OCR confusion 'l'->'1'"
};

// How well the query label matches the door label; nullopt for no match (or
// when either compact form is empty).
std::optional<TextMatch> MatchDoorText(const DoorKey& query, const DoorKey& door);

// Damerau (optimal string alignment) edit distance; exposed for tests.
int EditDistance(std::string_view a, std::string_view b);

}  // namespace seamnav::core::map
