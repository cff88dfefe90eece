// Door-number OCR: reads the text on a photographed door sign (Zeng et al.
// 2018, section III.A.1: the walker photographs the number of the door they
// stand at, and the map turns it into a start position and heading) and
// offers text candidates for core::map door lookup (NormaliseDoorText /
// MatchDoorText do the fuzzy part; this module only has to read).
//
// Pipeline of Read():
//  1. Checks on the encoded bytes: not empty, at most max_image_bytes, PNG or
//     JPEG (by signature), header dimensions at most max_pixels. Each failure
//     is INVALID_ARGUMENT naming the problem.
//  2. Decode with Leptonica; a JPEG's EXIF orientation is applied (phones
//     store portrait photos sideways); alpha is blended over white.
//  3. Grayscale (luminance), scaled so the longer side is between
//     min_work_side_px (upscaled at most 4x, for small crops) and
//     max_work_side_px (large photos are downscaled, which bounds the time).
//  4. Recognition attempts, in this order, each one Tesseract LSTM pass:
//       clean/sparse_text     a text mask (3x3 mean, then Sauvola's local
//                             threshold: a dark door and a light wall both
//                             become background), then the components that
//                             cannot be characters are removed (specks,
//                             anything touching the border, anything
//                             enclosing another component: sign outlines,
//                             frames), deskewed, and scaled so the typical
//                             character is target_char_height_px tall;
//                             PSM_SPARSE_TEXT
//       clean/single_block    the same image, PSM_SINGLE_BLOCK
//       inverted/sparse_text  the same from the inverted grayscale (light
//                             text on a dark plate)                 fallback
//       gray/sparse_text      the working grayscale, Tesseract's own Otsu
//                                                                   fallback
//     Fallbacks run only while no attempt has scored 0.7. Words below
//     min_word_confidence are dropped; an attempt scores the character-
//     weighted mean confidence of its words, halved when it has a single
//     alphanumeric character, and counts as empty when that is below
//     min_word_confidence. Attempts stop once one scores
//     good_enough_confidence or the time budget is spent; the best attempt
//     is the result.
//  5. Candidates for door lookup (see TextCandidate), deduplicated, best first.
//
// Coordinates: pixels of the decoded image after EXIF orientation, origin top
// left, x to the right, y down. The binarised variants are deskewed (up to
// 15 deg, Leptonica's projection-profile search) before recognition; their
// boxes are mapped back by rotating the box centre, so a tilted word's box is
// the upright box around its centre, not its tight bounding box.
//
// Thread safety: a DoorOcr owns `engines` Tesseract instances (TessBaseAPI is
// not thread-safe; each instance serves one Read at a time). Read() is const
// and may be called from any number of threads at once: the cheap checks of
// step 1 run immediately, then a call waits for a free instance, and decodes
// and recognises while holding it, so at most `engines` images are in memory
// at once. The DoorOcr must outlive all calls. Tesseract parallelises
// internally with OpenMP; with several engines set OMP_THREAD_LIMIT=1 in the
// environment (the container and the systemd unit do) to avoid
// oversubscribing the cores.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace seamnav::ocr {

using core::Status;
using core::StatusOr;

struct DoorOcrOptions {
  // Directory holding <language>.traineddata. Empty: Tesseract's default
  // (TESSDATA_PREFIX if set, else the compiled-in path; on Debian 12
  // /usr/share/tesseract-ocr/5/tessdata, package tesseract-ocr-eng).
  std::string tessdata_dir;
  // Tesseract language code(s): "eng", or several joined with '+' ("eng+deu").
  std::string language = "eng";
  // Limit on the encoded image, bytes.
  size_t max_image_bytes = size_t{8} << 20;
  // Limit on decoded width * height (a 12 MP phone photo is 12e6; 40e6 is
  // 160 MB of RGBA while decoding).
  int64_t max_pixels = 40'000'000;
  // Number of Tesseract instances = concurrent recognitions (12-18 MB each for
  // "eng"). In [1, 16].
  int engines = 2;
  // Working size of the longer image side, pixels (step 3). Smaller images
  // are upscaled towards min (at most 4x), larger ones downscaled to max.
  int min_work_side_px = 1000;
  int max_work_side_px = 2400;
  // Characters are scaled to about this height for recognition, pixels
  // (Tesseract's layout analysis fails on very large glyphs). In [16, 128].
  int target_char_height_px = 40;
  // Words whose confidence is below this are dropped, and an attempt whose
  // score is below it counts as having read nothing, [0, 1].
  double min_word_confidence = 0.5;
  // An attempt scoring at least this ends the search, [0, 1].
  double good_enough_confidence = 0.85;
  // Wall-clock budget of one Read over all attempts, from when it has an
  // engine, milliseconds; 0 = none. An attempt cut off by the budget is
  // discarded (Tesseract checks it between words, so layout analysis of a
  // huge image can overrun it).
  int time_budget_ms = 20'000;
  // At most this many candidates are returned (0 = all).
  size_t max_candidates = 16;
  // Send Tesseract's and Leptonica's diagnostics (e.g. "Empty page!!",
  // decoder errors) nowhere instead of stderr. Process-wide: it sets the
  // libraries' global settings when Create() is called. libjpeg's own
  // warnings about corrupt data ("Premature end of JPEG file") still reach
  // stderr.
  bool silence_library_output = true;

  // INVALID_ARGUMENT naming the first bad field.
  Status Validate() const;
};

// Axis-aligned box, pixels (see Coordinates above).
struct OcrBox {
  int x_px = 0;
  int y_px = 0;
  int width_px = 0;
  int height_px = 0;
};

struct OcrWord {
  std::string text;         // UTF-8, as Tesseract read it ("5-12", "Room")
  double confidence = 0.0;  // [0, 1]
  OcrBox box;
};

struct OcrLine {
  std::string text;         // the words joined by one space
  double confidence = 0.0;  // character-weighted mean of the words', [0, 1]
  OcrBox box;
  std::vector<OcrWord> words;
};

enum class CandidateSource {
  kToken,  // one word containing a digit, stripped of leading/trailing punctuation
  kLine,   // one line
  kText,   // all lines joined by one space (only with more than one line)
};
const char* CandidateSourceName(CandidateSource source);

// A string to look up as a door label (core::map::DoorQuery::text).
struct TextCandidate {
  std::string text;
  double confidence = 0.0;  // of the words it is made of, [0, 1]
  CandidateSource source = CandidateSource::kToken;
};

struct OcrResult {
  std::vector<OcrLine> lines;  // reading order
  std::string text;            // the lines joined by '\n'; empty when nothing was read
  double confidence = 0.0;     // character-weighted mean over all words; 0 without words
  // Deduplicated (exact text; the first, best, occurrence is kept). Order:
  // candidates containing a digit first (door numbers have digits), then
  // token before line before text (the shortest strings that hold a number
  // first), then by confidence.
  std::vector<TextCandidate> candidates;
  int image_width_px = 0;  // decoded, after EXIF orientation
  int image_height_px = 0;
  std::string strategy;               // the attempt chosen, e.g. "gray/sparse_text"; empty if none
  int attempts = 0;                   // recognition passes run
  bool time_budget_exceeded = false;  // attempts were skipped or cut off
};

class DoorOcr {
 public:
  // Validates the options and loads `engines` Tesseract instances.
  // INVALID_ARGUMENT for bad options; FAILED_PRECONDITION when the language
  // data cannot be loaded (missing tessdata directory or traineddata file).
  static StatusOr<std::unique_ptr<DoorOcr>> Create(const DoorOcrOptions& options);

  ~DoorOcr();
  DoorOcr(const DoorOcr&) = delete;
  DoorOcr& operator=(const DoorOcr&) = delete;

  // Reads a PNG or JPEG photo. INVALID_ARGUMENT for empty, oversized,
  // unsupported or undecodable images. An image without legible text is OK
  // with no lines and no candidates. Thread-safe (see above).
  StatusOr<OcrResult> Read(std::string_view image_bytes) const;

  const DoorOcrOptions& options() const { return options_; }

 private:
  struct Engines;
  DoorOcr(DoorOcrOptions options, std::unique_ptr<Engines> engines);

  DoorOcrOptions options_;
  std::unique_ptr<Engines> engines_;
};

}  // namespace seamnav::ocr
