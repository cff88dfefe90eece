#include "server/ocr/door_ocr.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <optional>
#include <unordered_set>
#include <utility>

#include <allheaders.h>  // Leptonica (pkg-config puts /usr/include/leptonica on the path)
#include <tesseract/baseapi.h>
#include <tesseract/ocrclass.h>
#include <tesseract/resultiterator.h>

#include "server/ocr/exif.h"

namespace seamnav::ocr {
namespace {

using Clock = std::chrono::steady_clock;

struct PixDeleter {
  void operator()(Pix* pix) const { pixDestroy(&pix); }
};
using PixPtr = std::unique_ptr<Pix, PixDeleter>;

struct TessDeleter {
  void operator()(tesseract::TessBaseAPI* api) const {
    api->End();
    delete api;
  }
};
using TessPtr = std::unique_ptr<tesseract::TessBaseAPI, TessDeleter>;

// Tesseract's layout thresholds are tuned for 300 dpi; the LSTM itself
// normalises line height, so the exact figure matters little. Setting it
// also avoids the "Invalid resolution 0 dpi" guess.
constexpr int kAssumedDpi = 300;
constexpr double kMaxUpscale = 4.0;

bool IsAsciiAlnum(unsigned char c) {
  return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}
bool HasDigit(std::string_view s) {
  return std::any_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}
// Letters and digits, counting a non-ASCII UTF-8 character (its lead byte) as one.
int AlnumCount(std::string_view s) {
  int n = 0;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (IsAsciiAlnum(c) || c >= 0xC0) ++n;
  }
  return n;
}
// Weight of a word in confidence means: its characters, at least one.
double Weight(std::string_view s) { return std::max(1, AlnumCount(s)); }

std::string_view TrimSpace(std::string_view s) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}
// "(5-12)," -> "5-12": ASCII punctuation off both ends; UTF-8 bytes stay.
std::string_view TrimPunctuation(std::string_view s) {
  const auto keep = [](char ch) {
    const auto c = static_cast<unsigned char>(ch);
    return IsAsciiAlnum(c) || c >= 0x80;
  };
  while (!s.empty() && !keep(s.front())) s.remove_prefix(1);
  while (!s.empty() && !keep(s.back())) s.remove_suffix(1);
  return s;
}

OcrBox Union(const OcrBox& a, const OcrBox& b) {
  const int x0 = std::min(a.x_px, b.x_px);
  const int y0 = std::min(a.y_px, b.y_px);
  const int x1 = std::max(a.x_px + a.width_px, b.x_px + b.width_px);
  const int y1 = std::max(a.y_px + a.height_px, b.y_px + b.height_px);
  return {x0, y0, x1 - x0, y1 - y0};
}

// ---------------------------------------------------------------------------
// Image checks and decoding.

struct ImageHeader {
  int format = IFF_UNKNOWN;
  const char* name = "";
  int width_px = 0;
  int height_px = 0;
};

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && s.substr(0, prefix.size()) == prefix;
}

// Step 1: everything that can be decided without decoding the pixels.
StatusOr<ImageHeader> CheckImage(std::string_view bytes, const DoorOcrOptions& options) {
  if (bytes.empty()) return core::InvalidArgument("image is empty");
  if (bytes.size() > options.max_image_bytes) {
    return core::InvalidArgument("image is " + std::to_string(bytes.size()) +
                                 " bytes, more than the limit of " +
                                 std::to_string(options.max_image_bytes) + " (max_image_bytes)");
  }
  ImageHeader header;
  if (StartsWith(bytes, "\x89PNG\r\n\x1a\n")) {
    header.format = IFF_PNG;
    header.name = "PNG";
  } else if (StartsWith(bytes, "\xFF\xD8\xFF")) {
    header.format = IFF_JFIF_JPEG;
    header.name = "JPEG";
  } else {
    const char* other = nullptr;
    if (StartsWith(bytes, "GIF8")) other = "GIF";
    if (StartsWith(bytes, "BM")) other = "BMP";
    if (StartsWith(bytes, std::string_view("II*\0", 4)) ||
        StartsWith(bytes, std::string_view("MM\0*", 4))) {
      other = "TIFF";
    }
    if (StartsWith(bytes, "RIFF") && bytes.size() >= 12 && bytes.substr(8, 4) == "WEBP") {
      other = "WebP";
    }
    if (other != nullptr) {
      return core::InvalidArgument(std::string(other) +
                                   " images are not supported (PNG or JPEG only)");
    }
    return core::InvalidArgument("not a PNG or JPEG image (unrecognised signature)");
  }
  l_int32 format = 0, w = 0, h = 0, bps = 0, spp = 0, iscmap = 0;
  if (pixReadHeaderMem(reinterpret_cast<const l_uint8*>(bytes.data()), bytes.size(), &format, &w,
                       &h, &bps, &spp, &iscmap) != 0 ||
      w <= 0 || h <= 0) {
    return core::InvalidArgument(std::string("could not read the ") + header.name +
                                 " header (corrupt or truncated image)");
  }
  const int64_t pixels = int64_t{w} * h;
  if (pixels > options.max_pixels) {
    return core::InvalidArgument("image is " + std::to_string(w) + "x" + std::to_string(h) + " = " +
                                 std::to_string(pixels) + " pixels, more than the limit of " +
                                 std::to_string(options.max_pixels) + " (max_pixels)");
  }
  header.width_px = w;
  header.height_px = h;
  return header;
}

// EXIF orientation (see exif.h) to upright pixels.
PixPtr ApplyOrientation(PixPtr pix, int orientation) {
  Pix* p = pix.get();
  switch (orientation) {
    case 2:
      return PixPtr(pixFlipLR(nullptr, p));
    case 3:
      return PixPtr(pixRotateOrth(p, 2));
    case 4:
      return PixPtr(pixFlipTB(nullptr, p));
    case 5: {  // transpose
      PixPtr r(pixRotateOrth(p, 1));
      return r ? PixPtr(pixFlipLR(nullptr, r.get())) : nullptr;
    }
    case 6:
      return PixPtr(pixRotateOrth(p, 1));
    case 7: {  // transverse
      PixPtr r(pixRotateOrth(p, 1));
      return r ? PixPtr(pixFlipTB(nullptr, r.get())) : nullptr;
    }
    case 8:
      return PixPtr(pixRotateOrth(p, 3));
    default:
      return pix;
  }
}

// Step 2 and 3's grayscale: 8 bpp, upright, alpha over white.
StatusOr<PixPtr> DecodeGray(std::string_view bytes, const ImageHeader& header) {
  PixPtr pix(pixReadMem(reinterpret_cast<const l_uint8*>(bytes.data()), bytes.size()));
  if (!pix) {
    return core::InvalidArgument(std::string("could not decode the ") + header.name +
                                 " image (corrupt or truncated)");
  }
  if (header.format == IFF_JFIF_JPEG) {
    pix = ApplyOrientation(std::move(pix), JpegExifOrientation(bytes));
    if (!pix) return core::InvalidArgument("could not apply the JPEG's EXIF orientation");
  }
  if (pixGetDepth(pix.get()) == 32 && pixGetSpp(pix.get()) == 4) {
    pix.reset(pixAlphaBlendUniform(pix.get(), 0xffffff00));
    if (!pix) return core::InvalidArgument("could not blend the image's alpha channel");
  }
  PixPtr gray(pixConvertTo8(pix.get(), 0));
  if (!gray) {
    return core::InvalidArgument(std::string("could not convert the ") + header.name +
                                 " image to grayscale (depth " +
                                 std::to_string(pixGetDepth(pix.get())) + ")");
  }
  return gray;
}

// ---------------------------------------------------------------------------
// Recognition.

// An image for Tesseract, and how its pixels map back to the input image's:
// input = Rotate(prepared / scale, -skew about centre) for the deskewed
// variants, input = prepared / scale otherwise.
struct Prepared {
  PixPtr pix;
  double scale = 1.0;        // input pixels -> prepared pixels
  double skew_rad = 0.0;     // rotation applied by the deskew, clockwise in image coordinates
  double centre_x_px = 0.0;  // centre of that rotation, input pixels
  double centre_y_px = 0.0;

  OcrBox ToInput(int left, int top, int right, int bottom) const {
    const double cx = 0.5 * (left + right) / scale, cy = 0.5 * (top + bottom) / scale;
    const double dx = cx - centre_x_px, dy = cy - centre_y_px;
    const double c = std::cos(-skew_rad), s = std::sin(-skew_rad);
    const double x = centre_x_px + c * dx - s * dy, y = centre_y_px + s * dx + c * dy;
    const double w = (right - left) / scale, h = (bottom - top) / scale;
    return {static_cast<int>(std::lround(x - w / 2)), static_cast<int>(std::lround(y - h / 2)),
            static_cast<int>(std::lround(w)), static_cast<int>(std::lround(h))};
  }
};

struct Attempt {
  std::vector<OcrLine> lines;
  double confidence = 0.0;  // character-weighted mean over the words
  double score = 0.0;       // confidence, halved for a single character
};

void Summarise(Attempt& attempt) {
  double sum = 0.0, weight = 0.0;
  int chars = 0;
  for (const OcrLine& line : attempt.lines) {
    for (const OcrWord& word : line.words) {
      sum += word.confidence * Weight(word.text);
      weight += Weight(word.text);
      chars += AlnumCount(word.text);
    }
  }
  attempt.confidence = weight > 0 ? sum / weight : 0.0;
  attempt.score = attempt.confidence * std::min(1.0, chars / 2.0);
}

// Words of the last recognition, boxes mapped back to the input image.
Attempt Collect(tesseract::TessBaseAPI& api, const Prepared& image, double min_confidence) {
  Attempt attempt;
  std::unique_ptr<tesseract::ResultIterator> it(api.GetIterator());
  if (!it || it->Empty(tesseract::RIL_WORD)) return attempt;
  bool open_line = false;  // the current line has started (its words may all be dropped)
  do {
    if (it->IsAtBeginningOf(tesseract::RIL_TEXTLINE) || !open_line) {
      if (attempt.lines.empty() || !attempt.lines.back().words.empty())
        attempt.lines.emplace_back();
      open_line = true;
    }
    const std::unique_ptr<char[]> utf8(it->GetUTF8Text(tesseract::RIL_WORD));
    if (!utf8) continue;
    const std::string_view text = TrimSpace(utf8.get());
    const double confidence =
        std::clamp(static_cast<double>(it->Confidence(tesseract::RIL_WORD)) / 100.0, 0.0, 1.0);
    if (text.empty() || AlnumCount(text) == 0 || confidence < min_confidence) continue;
    int left = 0, top = 0, right = 0, bottom = 0;
    OcrWord word{std::string(text), confidence, {}};
    if (it->BoundingBox(tesseract::RIL_WORD, &left, &top, &right, &bottom)) {
      word.box = image.ToInput(left, top, right, bottom);
    }
    attempt.lines.back().words.push_back(std::move(word));
  } while (it->Next(tesseract::RIL_WORD));
  if (!attempt.lines.empty() && attempt.lines.back().words.empty()) attempt.lines.pop_back();

  for (OcrLine& line : attempt.lines) {
    double sum = 0.0, weight = 0.0;
    for (size_t i = 0; i < line.words.size(); ++i) {
      const OcrWord& word = line.words[i];
      if (i > 0) line.text += ' ';
      line.text += word.text;
      line.box = i == 0 ? word.box : Union(line.box, word.box);
      sum += word.confidence * Weight(word.text);
      weight += Weight(word.text);
    }
    line.confidence = sum / weight;
  }
  Summarise(attempt);
  return attempt;
}

std::vector<TextCandidate> Candidates(const std::vector<OcrLine>& lines, double text_confidence,
                                      size_t max_candidates) {
  std::vector<TextCandidate> all;
  for (const OcrLine& line : lines) {
    for (const OcrWord& word : line.words) {
      const std::string_view token = TrimPunctuation(word.text);
      if (HasDigit(token)) {
        all.push_back({std::string(token), word.confidence, CandidateSource::kToken});
      }
    }
    all.push_back({line.text, line.confidence, CandidateSource::kLine});
  }
  if (lines.size() > 1) {
    std::string text;
    for (const OcrLine& line : lines) text += (text.empty() ? "" : " ") + line.text;
    all.push_back({std::move(text), text_confidence, CandidateSource::kText});
  }
  std::stable_sort(all.begin(), all.end(), [](const TextCandidate& a, const TextCandidate& b) {
    const bool da = HasDigit(a.text), db = HasDigit(b.text);
    if (da != db) return da;
    if (a.source != b.source) return static_cast<int>(a.source) < static_cast<int>(b.source);
    return a.confidence > b.confidence;
  });
  std::vector<TextCandidate> out;
  std::unordered_set<std::string> seen;
  for (TextCandidate& c : all) {
    if (max_candidates != 0 && out.size() >= max_candidates) break;
    if (seen.insert(c.text).second) out.push_back(std::move(c));
  }
  return out;
}

// The preprocessed images an attempt may run on, made on first use.
enum class Variant {
  kClean,          // Sauvola binarisation, non-text components removed, text height normalised
  kCleanInverted,  // the same on the inverted grayscale: light text on a dark plate
  kGray,           // the working grayscale as is (Tesseract's own Otsu)
};
constexpr int kVariantCount = 3;

struct AttemptSpec {
  Variant variant;
  tesseract::PageSegMode psm;
  const char* name;
  // Fallbacks run only while the best score is below kFallbackBelow: on a
  // dark-on-light sign the inverted image still offers the glyphs' counters
  // (the holes of "0", "A") as dark shapes, which Tesseract reads as "00".
  bool fallback;
};
constexpr AttemptSpec kAttempts[] = {
    {Variant::kClean, tesseract::PSM_SPARSE_TEXT, "clean/sparse_text", false},
    {Variant::kClean, tesseract::PSM_SINGLE_BLOCK, "clean/single_block", false},
    {Variant::kCleanInverted, tesseract::PSM_SPARSE_TEXT, "inverted/sparse_text", true},
    {Variant::kGray, tesseract::PSM_SPARSE_TEXT, "gray/sparse_text", true},
};
constexpr double kFallbackBelow = 0.7;

// Leptonica keeps 8 bpp pixels MSB-first in 32-bit words and 1 bpp pixels
// likewise; word arithmetic is independent of the host's byte order.
int GetByte(const l_uint32* line, int x) { return (line[x >> 2] >> (8 * (3 - (x & 3)))) & 0xff; }
void SetBit(l_uint32* line, int x) { line[x >> 5] |= 0x80000000u >> (x & 31); }

// Text mask, 1 bpp (1 = ink): dark marks on a lighter local background.
//  - 3x3 mean: sensor noise and JPEG blocking.
//  - Sauvola's local threshold (Sauvola & Pietikainen 2000) with k = 0.15,
//    and ink only kThresholdMargin gray levels below it: uniform regions of
//    any brightness (a dark door, a light wall) become background, faint
//    print stays (k = 0.2 already hollows out the strokes of gray-on-gray
//    print; the usual 0.34 of scanned pages loses it). Global Otsu, Tesseract's default, turns a
//    dark door into one black blob around the sign instead. (Local contrast normalisation first was
//    tried: it amplifies noise next to high-contrast edges.)
// The window scales with the image so that it is larger than a stroke.
constexpr float kSauvolaK = 0.15f;
constexpr int kThresholdMargin = 6;
PixPtr TextMask(Pix* gray) {
  const int w = pixGetWidth(gray), h = pixGetHeight(gray);
  const int side = std::max(w, h);
  const int half_window = std::min(std::clamp(side / 40, 8, 60), (std::min(w, h) - 3) / 2);
  if (half_window < 2) return nullptr;
  PixPtr norm(pixBlockconv(gray, 1, 1));
  if (!norm) return nullptr;
  // Tiles bound the memory of Sauvola's mean and variance images; each must
  // be larger than the window.
  const int sauvola_tile = std::max(600, 4 * half_window + 8);
  Pix* threshold_raw = nullptr;
  Pix* binary_raw = nullptr;
  const bool ok =
      pixSauvolaBinarizeTiled(norm.get(), half_window, kSauvolaK, std::max(1, w / sauvola_tile),
                              std::max(1, h / sauvola_tile), &threshold_raw, &binary_raw) == 0;
  PixPtr threshold(threshold_raw);
  pixDestroy(&binary_raw);
  if (!ok || !threshold || pixGetWidth(threshold.get()) != w ||
      pixGetHeight(threshold.get()) != h) {
    return nullptr;
  }
  PixPtr mask(pixCreate(w, h, 1));
  if (!mask) return nullptr;
  const l_int32 wpl_v = pixGetWpl(norm.get()), wpl_t = pixGetWpl(threshold.get());
  const l_int32 wpl_m = pixGetWpl(mask.get());
  const l_uint32* v = pixGetData(norm.get());
  const l_uint32* t = pixGetData(threshold.get());
  l_uint32* m = pixGetData(mask.get());
  for (int y = 0; y < h; ++y, v += wpl_v, t += wpl_t, m += wpl_m) {
    for (int x = 0; x < w; ++x) {
      if (GetByte(v, x) + kThresholdMargin < GetByte(t, x)) SetBit(m, x);
    }
  }
  return mask;
}

struct CleanBinary {
  PixPtr pix;
  double char_height_px = 0.0;  // typical height of the character-like components; 0 if none
};

// The height of the text: the mode of the component heights in bins 25%
// wide, each component weighted by its box area times its height, so that
// many small specks of noise do not outvote a few large glyphs; then the
// weighted mean height in the winning bin and its neighbours.
double TypicalHeight(const std::vector<std::pair<int, double>>& height_weight) {
  if (height_weight.empty()) return 0.0;
  const double bin_width = std::log(1.25);
  std::vector<double> bins;
  for (const auto& [h, weight] : height_weight) {
    const auto bin = static_cast<size_t>(std::log(h) / bin_width);
    if (bin >= bins.size()) bins.resize(bin + 1, 0.0);
    bins[bin] += weight;
  }
  const auto best = static_cast<size_t>(std::max_element(bins.begin(), bins.end()) - bins.begin());
  double sum = 0.0, weight_sum = 0.0;
  for (const auto& [h, weight] : height_weight) {
    const auto bin = static_cast<size_t>(std::log(h) / bin_width);
    if (bin + 1 >= best && bin <= best + 1) {
      sum += h * weight;
      weight_sum += weight;
    }
  }
  return weight_sum > 0 ? sum / weight_sum : 0.0;
}

// Keeps the connected components that can be characters. Removed:
// components touching the image border (clutter cut off by the frame);
// components spanning most of the image; components whose box contains
// another component's box (a character never encloses another, but a sign's
// outline, the halo around a bright plate, or a door frame do, and
// Tesseract's layout analysis gives up on text inside such a ring); and
// specks, smaller than a twelfth of the text height (a full stop is larger).
CleanBinary RemoveNonText(Pix* binary) {
  struct Box {
    l_int32 x, y, w, h;
  };
  CleanBinary out;
  const int w = pixGetWidth(binary), h = pixGetHeight(binary);
  Pixa* pixa_raw = nullptr;
  Boxa* boxa = pixConnComp(binary, &pixa_raw, 8);
  boxaDestroy(&boxa);
  if (pixa_raw == nullptr) return out;
  const std::unique_ptr<Pixa, void (*)(Pixa*)> pixa(pixa_raw, [](Pixa* p) { pixaDestroy(&p); });
  const int n = pixaGetCount(pixa.get());
  if (n == 0) {
    out.pix.reset(pixCopy(nullptr, binary));
    return out;
  }
  const int min_px = std::max(3, std::max(w, h) / 300);
  std::vector<Box> boxes(n);
  std::vector<int> significant;  // not tiny
  for (int i = 0; i < n; ++i) {
    Box& b = boxes[i];
    pixaGetBoxGeometry(pixa.get(), i, &b.x, &b.y, &b.w, &b.h);
    if (std::max(b.w, b.h) >= min_px) significant.push_back(i);
  }
  // A page of noise: keeping it costs Tesseract time and finds nothing.
  constexpr size_t kMaxComponents = 4000;
  if (significant.size() > kMaxComponents) significant.clear();

  std::vector<int> candidates;
  std::vector<std::pair<int, double>> height_weight;
  for (const int i : significant) {
    const Box& a = boxes[i];
    const bool touches_border = a.x <= 0 || a.y <= 0 || a.x + a.w >= w || a.y + a.h >= h;
    const bool huge = a.w > w * 0.9 || a.h > h * 0.9;
    if (touches_border || huge) continue;
    bool encloses = false;
    for (const int j : significant) {
      const Box& c = boxes[j];
      if (j != i && c.x >= a.x && c.y >= a.y && c.x + c.w <= a.x + a.w && c.y + c.h <= a.y + a.h) {
        encloses = true;
        break;
      }
    }
    if (encloses) continue;
    candidates.push_back(i);
    // Character-like for the height estimate: not a dash or a rule.
    const double aspect = static_cast<double>(a.h) / a.w;
    if (aspect >= 0.5 && aspect <= 12.0) {
      height_weight.emplace_back(a.h, static_cast<double>(a.w) * a.h * a.h);
    }
  }
  out.char_height_px = TypicalHeight(height_weight);

  std::vector<l_float32> keep(n, 0.0f);
  for (const int i : candidates) {
    if (std::max(boxes[i].w, boxes[i].h) * 12.0 >= out.char_height_px) keep[i] = 1.0f;
  }
  Numa* indicator = numaCreateFromFArray(keep.data(), n, L_COPY);
  Pixa* kept = pixaSelectWithIndicator(pixa.get(), indicator, nullptr);
  numaDestroy(&indicator);
  if (kept == nullptr) return out;
  out.pix.reset(pixaDisplay(kept, w, h));
  pixaDestroy(&kept);
  return out;
}

// Tesseract reads best with capitals of a few tens of pixels; much larger
// text (a close-up of a door number) makes its layout analysis treat the
// glyphs as pictures. Scales the cleaned image so the median character
// height is `target_px`, keeping the longer side at most kMaxPreparedSide.
constexpr int kMaxPreparedSide = 4000;
constexpr float kSkewSweepDeg = 15.0f;
constexpr float kMinSkewConfidence = 1.0f;
Prepared PrepareClean(Pix* gray, double gray_scale, int target_px) {
  Prepared prepared;
  PixPtr binary = TextMask(gray);
  if (!binary) return prepared;
  CleanBinary clean = RemoveNonText(binary.get());
  if (!clean.pix) return prepared;
  prepared.scale = gray_scale;
  prepared.centre_x_px = 0.5 * pixGetWidth(gray) / gray_scale;
  prepared.centre_y_px = 0.5 * pixGetHeight(gray) / gray_scale;
  // Hand-held photos are tilted by up to ~15 deg; Tesseract's line finding
  // copes with a few. Leptonica's projection-profile search; a weak or tiny
  // angle leaves the image as it is. The corners turned out of the frame
  // are lost (the sign is what the walker aimed at, rarely in a corner).
  l_float32 angle_deg = 0.0f, confidence = 0.0f;
  if (pixFindSkewSweepAndSearch(clean.pix.get(), &angle_deg, &confidence, 2, 1, kSkewSweepDeg, 1.0f,
                                0.01f) == 0 &&
      confidence >= kMinSkewConfidence && std::abs(angle_deg) >= 0.5f) {
    const double angle_rad = static_cast<double>(angle_deg) * std::numbers::pi / 180.0;
    // Clockwise in y-down image coordinates by the angle found.
    PixPtr rotated(pixRotate(clean.pix.get(), static_cast<float>(angle_rad), L_ROTATE_SHEAR,
                             L_BRING_IN_WHITE, 0, 0));
    if (rotated) {
      clean.pix = std::move(rotated);
      prepared.skew_rad = angle_rad;
    }
  }
  if (clean.char_height_px > 0) {
    const int side = std::max(pixGetWidth(gray), pixGetHeight(gray));
    const double s = std::min({target_px / clean.char_height_px, kMaxUpscale,
                               static_cast<double>(kMaxPreparedSide) / side});
    if (std::abs(s - 1.0) > 0.1) {
      PixPtr scaled(pixScale(clean.pix.get(), static_cast<float>(s), static_cast<float>(s)));
      if (scaled) {
        clean.pix = std::move(scaled);
        prepared.scale *= s;
      }
    }
  }
  prepared.pix = std::move(clean.pix);
  return prepared;
}

}  // namespace

// ---------------------------------------------------------------------------

const char* CandidateSourceName(CandidateSource source) {
  switch (source) {
    case CandidateSource::kToken:
      return "token";
    case CandidateSource::kLine:
      return "line";
    case CandidateSource::kText:
      return "text";
  }
  return "unknown";
}

Status DoorOcrOptions::Validate() const {
  if (language.empty()) return core::InvalidArgument("language is empty");
  for (size_t i = 0; i < language.size(); ++i) {
    const auto c = static_cast<unsigned char>(language[i]);
    const bool plus_ok = c == '+' && i > 0 && i + 1 < language.size() && language[i - 1] != '+';
    if (!(IsAsciiAlnum(c) || c == '_' || plus_ok)) {
      return core::InvalidArgument("language '" + language +
                                   "': expected Tesseract codes like \"eng\" or \"eng+deu\"");
    }
  }
  if (max_image_bytes == 0) return core::InvalidArgument("max_image_bytes must be positive");
  if (max_pixels <= 0) return core::InvalidArgument("max_pixels must be positive");
  if (engines < 1 || engines > 16) {
    return core::InvalidArgument("engines must be in [1, 16], got " + std::to_string(engines));
  }
  if (min_work_side_px < 16 || max_work_side_px > 10'000 || min_work_side_px > max_work_side_px) {
    return core::InvalidArgument("need 16 <= min_work_side_px <= max_work_side_px <= 10000, got " +
                                 std::to_string(min_work_side_px) + " and " +
                                 std::to_string(max_work_side_px));
  }
  const auto unit = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; };
  if (!unit(min_word_confidence)) return core::InvalidArgument("min_word_confidence not in [0, 1]");
  if (!unit(good_enough_confidence)) {
    return core::InvalidArgument("good_enough_confidence not in [0, 1]");
  }
  if (target_char_height_px < 16 || target_char_height_px > 128) {
    return core::InvalidArgument("target_char_height_px must be in [16, 128], got " +
                                 std::to_string(target_char_height_px));
  }
  if (time_budget_ms < 0) return core::InvalidArgument("time_budget_ms must not be negative");
  return Status::Ok();
}

struct DoorOcr::Engines {
  std::vector<TessPtr> all;
  std::mutex mu;
  std::condition_variable idle_cv;
  std::vector<tesseract::TessBaseAPI*> idle;  // guarded by mu
};

namespace {

// One engine borrowed from the pool for the lifetime of the lease.
template <typename EnginesT>
class Lease {
 public:
  explicit Lease(EnginesT& engines) : engines_(engines) {
    std::unique_lock lock(engines_.mu);
    engines_.idle_cv.wait(lock, [&] { return !engines_.idle.empty(); });
    api_ = engines_.idle.back();
    engines_.idle.pop_back();
  }
  ~Lease() {
    {
      std::lock_guard lock(engines_.mu);
      engines_.idle.push_back(api_);
    }
    engines_.idle_cv.notify_one();
  }
  Lease(const Lease&) = delete;
  Lease& operator=(const Lease&) = delete;
  tesseract::TessBaseAPI& api() { return *api_; }

 private:
  EnginesT& engines_;
  tesseract::TessBaseAPI* api_ = nullptr;
};

}  // namespace

StatusOr<std::unique_ptr<DoorOcr>> DoorOcr::Create(const DoorOcrOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (options.silence_library_output) setMsgSeverity(L_SEVERITY_NONE);

  std::vector<std::string> languages;
  for (size_t start = 0; start <= options.language.size();) {
    const size_t end = std::min(options.language.find('+', start), options.language.size());
    languages.push_back(options.language.substr(start, end - start));
    start = end + 1;
  }
  if (!options.tessdata_dir.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_directory(options.tessdata_dir, ec)) {
      return core::FailedPrecondition("tessdata directory '" + options.tessdata_dir +
                                      "' does not exist");
    }
    for (const std::string& lang : languages) {
      const auto file = std::filesystem::path(options.tessdata_dir) / (lang + ".traineddata");
      if (!std::filesystem::is_regular_file(file, ec)) {
        return core::FailedPrecondition("no " + lang + ".traineddata in tessdata directory '" +
                                        options.tessdata_dir + "' (Debian: tesseract-ocr-" + lang +
                                        ")");
      }
    }
  }

  auto engines = std::make_unique<Engines>();
  for (int i = 0; i < options.engines; ++i) {
    TessPtr api(new tesseract::TessBaseAPI());
    // debug_file is a global Tesseract parameter: it must be set before
    // Init() to also silence the loader's messages.
    if (options.silence_library_output) api->SetVariable("debug_file", "/dev/null");
    const char* datapath = options.tessdata_dir.empty() ? nullptr : options.tessdata_dir.c_str();
    if (api->Init(datapath, options.language.c_str(), tesseract::OEM_LSTM_ONLY) != 0) {
      std::string where = "'" + options.tessdata_dir + "'";
      if (options.tessdata_dir.empty()) {
        const char* prefix = std::getenv("TESSDATA_PREFIX");
        where = prefix != nullptr ? "TESSDATA_PREFIX='" + std::string(prefix) + "'"
                                  : "Tesseract's compiled-in tessdata directory (Debian: "
                                    "/usr/share/tesseract-ocr/5/tessdata from tesseract-ocr-" +
                                        languages.front() + ")";
      }
      return core::FailedPrecondition("Tesseract could not load language '" + options.language +
                                      "' (LSTM model) from " + where);
    }
    engines->idle.push_back(api.get());
    engines->all.push_back(std::move(api));
  }
  return std::unique_ptr<DoorOcr>(new DoorOcr(options, std::move(engines)));
}

DoorOcr::DoorOcr(DoorOcrOptions options, std::unique_ptr<Engines> engines)
    : options_(std::move(options)), engines_(std::move(engines)) {}

DoorOcr::~DoorOcr() = default;

StatusOr<OcrResult> DoorOcr::Read(std::string_view image_bytes) const {
  StatusOr<ImageHeader> header = CheckImage(image_bytes, options_);
  if (!header.ok()) return header.status();

  Lease<Engines> lease(*engines_);
  const Clock::time_point start = Clock::now();

  StatusOr<PixPtr> decoded = DecodeGray(image_bytes, *header);
  if (!decoded.ok()) return decoded.status();
  PixPtr gray = std::move(*decoded);

  OcrResult result;
  result.image_width_px = pixGetWidth(gray.get());
  result.image_height_px = pixGetHeight(gray.get());

  // Step 3: working size.
  const int side = std::max(result.image_width_px, result.image_height_px);
  double scale = 1.0;
  if (side > options_.max_work_side_px) {
    scale = static_cast<double>(options_.max_work_side_px) / side;
  } else if (side < options_.min_work_side_px) {
    scale = std::min(kMaxUpscale, static_cast<double>(options_.min_work_side_px) / side);
  }
  if (scale != 1.0) {
    PixPtr scaled(pixScale(gray.get(), static_cast<float>(scale), static_cast<float>(scale)));
    if (!scaled) return core::InvalidArgument("could not scale the image");
    gray = std::move(scaled);
  }

  std::optional<Prepared> variants[kVariantCount];
  const auto variant = [&](Variant v) -> const Prepared& {
    auto& slot = variants[static_cast<int>(v)];
    if (!slot) {
      switch (v) {
        case Variant::kClean:
          slot = PrepareClean(gray.get(), scale, options_.target_char_height_px);
          break;
        case Variant::kCleanInverted: {
          PixPtr inverted(pixInvert(nullptr, gray.get()));
          slot = inverted ? PrepareClean(inverted.get(), scale, options_.target_char_height_px)
                          : Prepared{};
          break;
        }
        case Variant::kGray:
          slot = Prepared{PixPtr(pixClone(gray.get())), scale};
          break;
      }
    }
    return *slot;
  };

  tesseract::TessBaseAPI& api = lease.api();
  std::optional<Attempt> best;
  for (const AttemptSpec& spec : kAttempts) {
    if (spec.fallback && best && best->score >= kFallbackBelow) continue;
    const auto remaining_ms = [&] {
      const auto elapsed =
          std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start).count();
      return static_cast<int>(std::max<int64_t>(options_.time_budget_ms - elapsed, 0));
    };
    if (options_.time_budget_ms > 0 && remaining_ms() == 0) {
      result.time_budget_exceeded = true;
      break;
    }
    const Prepared& image = variant(spec.variant);
    if (!image.pix) continue;  // e.g. too small for the Sauvola window
    // Tesseract checks the deadline between words, not during layout analysis.
    const int deadline_ms = options_.time_budget_ms > 0 ? std::max(remaining_ms(), 1) : 0;

    api.SetPageSegMode(spec.psm);
    api.SetImage(image.pix.get());
    api.SetSourceResolution(kAssumedDpi);
    tesseract::ETEXT_DESC monitor;
    monitor.set_deadline_msecs(deadline_ms);  // no deadline for 0
    ++result.attempts;
    const int rc = api.Recognize(&monitor);
    if (rc != 0 || monitor.deadline_exceeded()) {
      api.Clear();
      if (monitor.deadline_exceeded()) {
        result.time_budget_exceeded = true;
        break;
      }
      continue;
    }
    Attempt attempt = Collect(api, image, options_.min_word_confidence);
    api.Clear();
    if (attempt.score < options_.min_word_confidence) attempt = Attempt{};  // read nothing
    const bool better = !best || attempt.score > best->score;
    if (better) {
      best = std::move(attempt);
      result.strategy = spec.name;
    }
    if (best->score >= options_.good_enough_confidence) break;
  }

  if (best) {
    result.lines = std::move(best->lines);
    result.confidence = best->confidence;
    for (const OcrLine& line : result.lines) {
      result.text += (result.text.empty() ? "" : "\n") + line.text;
    }
    result.candidates = Candidates(result.lines, result.confidence, options_.max_candidates);
    if (result.lines.empty()) result.strategy.clear();
  }
  return result;
}

}  // namespace seamnav::ocr
