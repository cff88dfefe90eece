// Door OCR with the real Tesseract: door signs rendered here with Leptonica's
// built-in bitmap font, scaled to photo size, placed on a door, rotated,
// noised and encoded as PNG and JPEG. The candidates must be usable by the
// core's door-text matcher. Skips only when the language data is missing.
#include "server/ocr/door_ocr.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <allheaders.h>
#include <gtest/gtest.h>

#include "core/map/door_text.h"
#include "server/ocr/exif.h"

namespace seamnav::ocr {
namespace {

struct PixDeleter {
  void operator()(Pix* pix) const { pixDestroy(&pix); }
};
using PixPtr = std::unique_ptr<Pix, PixDeleter>;

constexpr l_uint32 Rgb(int r, int g, int b) {
  return (static_cast<l_uint32>(r) << 24) | (static_cast<l_uint32>(g) << 16) |
         (static_cast<l_uint32>(b) << 8);
}

struct SignSpec {
  std::vector<std::string> lines;
  l_uint32 plate = Rgb(242, 240, 230);  // off-white sign
  l_uint32 ink = Rgb(25, 25, 30);
  l_uint32 door = Rgb(110, 80, 58);  // brown door around the sign; 0 = no door (tight crop)
  double glyph_scale = 2.5;          // font size 20 at 2.5x: capitals ~ 70 px
  int door_width_px = 1000;
  int door_height_px = 800;
  double rotation_deg = 3.0;
  double noise_stdev = 8.0;  // gray levels per channel
  uint32_t seed = 1;
};

// The sign as a 32 bpp image: the lines in Leptonica's compiled-in font,
// scaled with interpolation so the strokes are anti-aliased like a photo's.
PixPtr RenderPlate(const SignSpec& spec) {
  L_BMF* bmf = bmfCreate(nullptr, 20);
  EXPECT_NE(bmf, nullptr);
  const int margin = 24;
  PixPtr canvas(
      pixCreate(2000, 60 + bmf->lineheight * static_cast<int>(spec.lines.size()) * 2, 32));
  pixSetAllArbitrary(canvas.get(), spec.plate);
  int max_width = 0;
  int y = margin;
  for (const std::string& line : spec.lines) {
    y += bmf->lineheight;
    l_int32 width = 0, overflow = 0;
    pixSetTextline(canvas.get(), bmf, line.c_str(), spec.ink, margin, y, &width, &overflow);
    max_width = std::max(max_width, width);
    y += bmf->vertlinesep + bmf->lineheight / 3;
  }
  bmfDestroy(&bmf);
  BOX* box = boxCreate(0, 0, max_width + 2 * margin, y + margin);
  PixPtr plate(pixClipRectangle(canvas.get(), box, nullptr));
  boxDestroy(&box);
  const auto s = static_cast<float>(spec.glyph_scale);
  return PixPtr(pixScale(plate.get(), s, s));
}

void AddNoise(Pix* pix, double stdev, uint32_t seed) {
  if (stdev <= 0) return;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, stdev);
  const auto clamp = [](double v) { return static_cast<l_int32>(std::clamp(v, 0.0, 255.0)); };
  for (int y = 0; y < static_cast<int>(pixGetHeight(pix)); ++y) {
    for (int x = 0; x < static_cast<int>(pixGetWidth(pix)); ++x) {
      l_int32 r = 0, g = 0, b = 0;
      pixGetRGBPixel(pix, x, y, &r, &g, &b);
      pixSetRGBPixel(pix, x, y, clamp(r + noise(rng)), clamp(g + noise(rng)),
                     clamp(b + noise(rng)));
    }
  }
}

// A photo of a door with the sign on it.
PixPtr RenderPhoto(const SignSpec& spec) {
  PixPtr plate = RenderPlate(spec);
  PixPtr photo;
  if (spec.door == 0) {
    photo = std::move(plate);
  } else {
    photo.reset(pixCreate(spec.door_width_px, spec.door_height_px, 32));
    pixSetAllArbitrary(photo.get(), spec.door);
    // A door frame and a handle as clutter.
    BOX* frame = boxCreate(0, 0, 40, spec.door_height_px);
    pixSetInRectArbitrary(photo.get(), frame, Rgb(200, 200, 195));
    boxDestroy(&frame);
    BOX* handle = boxCreate(spec.door_width_px - 150, spec.door_height_px - 120, 90, 25);
    pixSetInRectArbitrary(photo.get(), handle, Rgb(180, 180, 185));
    boxDestroy(&handle);
    const int w = pixGetWidth(plate.get()), h = pixGetHeight(plate.get());
    pixRasterop(photo.get(), std::max(0, (spec.door_width_px - w) / 2),
                std::max(0, (spec.door_height_px - h) / 3), w, h, PIX_SRC, plate.get(), 0, 0);
  }
  if (spec.rotation_deg != 0.0) {
    photo.reset(pixRotate(photo.get(),
                          static_cast<float>(spec.rotation_deg * std::numbers::pi / 180.0),
                          L_ROTATE_AREA_MAP, L_BRING_IN_WHITE, 0, 0));
  }
  AddNoise(photo.get(), spec.noise_stdev, spec.seed);
  return photo;
}

// With SEAMNAV_OCR_DUMP_DIR set, every encoded image is also written there
// (to look at what the test feeds Tesseract).
std::string Encode(Pix* pix, int format) {
  l_uint8* data = nullptr;
  size_t size = 0;
  EXPECT_EQ(pixWriteMem(&data, &size, pix, format), 0);
  std::string bytes(reinterpret_cast<const char*>(data), size);
  lept_free(data);
  if (const char* dir = std::getenv("SEAMNAV_OCR_DUMP_DIR")) {
    static int counter = 0;
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string path = std::string(dir) + "/" + (test ? test->name() : "image") + "_" +
                             std::to_string(counter++) + (format == IFF_PNG ? ".png" : ".jpg");
    if (FILE* f = std::fopen(path.c_str(), "wb")) {
      std::fwrite(bytes.data(), 1, bytes.size(), f);
      std::fclose(f);
    }
  }
  return bytes;
}

// An APP1 block with EXIF orientation `value`, inserted after the SOI marker.
std::string WithExifOrientation(const std::string& jpeg, int value, bool little_endian) {
  std::string tiff;
  if (little_endian) {
    tiff = std::string("II\x2a\x00\x08\x00\x00\x00", 8) + std::string("\x01\x00", 2) +
           std::string("\x12\x01\x03\x00\x01\x00\x00\x00", 8) + static_cast<char>(value) +
           std::string("\x00\x00\x00", 3) + std::string(4, '\0');
  } else {
    tiff = std::string("MM\x00\x2a\x00\x00\x00\x08", 8) + std::string("\x00\x01", 2) +
           std::string("\x01\x12\x00\x03\x00\x00\x00\x01", 8) + '\0' + static_cast<char>(value) +
           std::string("\x00\x00", 2) + std::string(4, '\0');
  }
  const std::string payload = std::string("Exif\0\0", 6) + tiff;
  const size_t length = payload.size() + 2;
  std::string segment = "\xFF\xE1";
  segment += static_cast<char>(length >> 8);
  segment += static_cast<char>(length & 0xFF);
  return jpeg.substr(0, 2) + segment + payload + jpeg.substr(2);
}

// The compact form the map lookup compares: lower-case letters and digits.
std::string Compact(std::string_view s) {
  std::string out;
  for (const char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  return out;
}

bool HasCompactCandidate(const OcrResult& r, std::string_view expected) {
  return std::any_of(r.candidates.begin(), r.candidates.end(),
                     [&](const TextCandidate& c) { return Compact(c.text) == expected; });
}

// Best door-lookup score any candidate gets against the door's label.
double BestMatch(const OcrResult& r, std::string_view door_label) {
  const core::map::DoorKey door = core::map::NormaliseDoorText(door_label);
  double best = 0.0;
  for (const TextCandidate& c : r.candidates) {
    if (auto m = core::map::MatchDoorText(core::map::NormaliseDoorText(c.text), door)) {
      best = std::max(best, m->score);
    }
  }
  return best;
}

std::string Describe(const OcrResult& r) {
  std::string s = "strategy " + r.strategy + ", attempts " + std::to_string(r.attempts) +
                  ", confidence " + std::to_string(r.confidence) + ", text \"" + r.text +
                  "\", candidates:";
  for (const TextCandidate& c : r.candidates) {
    s += " [" + c.text + " " + std::to_string(c.confidence) + " " + CandidateSourceName(c.source) +
         "]";
  }
  return s;
}

class DoorOcrTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    DoorOcrOptions options;
    auto created = DoorOcr::Create(options);
    if (!created.ok()) {
      create_status_ = new Status(created.status());
      return;
    }
    ocr_ = created->release();
  }
  static void TearDownTestSuite() {
    delete ocr_;
    ocr_ = nullptr;
    delete create_status_;
    create_status_ = nullptr;
  }
  void SetUp() override {
    if (ocr_ == nullptr) {
      // Only a missing language pack is a reason to skip; anything else is a failure.
      ASSERT_EQ(create_status_->code(), core::StatusCode::kFailedPrecondition)
          << create_status_->ToString();
      GTEST_SKIP() << "door OCR unavailable, Tesseract's language data not found: "
                   << create_status_->ToString();
    }
  }

  static const DoorOcr& ocr() { return *ocr_; }

  static OcrResult ReadOk(const std::string& bytes) {
    auto r = ocr_->Read(bytes);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (r.ok() && std::getenv("SEAMNAV_OCR_VERBOSE") != nullptr)
      std::printf("%s\n", Describe(*r).c_str());
    return r.ok() ? *r : OcrResult{};
  }

 private:
  static inline DoorOcr* ocr_ = nullptr;
  static inline Status* create_status_ = nullptr;
};

TEST_F(DoorOcrTest, ReadsRoomNumberPng) {
  SignSpec spec;
  spec.lines = {"Room 512"};
  const OcrResult r = ReadOk(Encode(RenderPhoto(spec).get(), IFF_PNG));
  EXPECT_TRUE(HasCompactCandidate(r, "512")) << Describe(r);
  EXPECT_GE(BestMatch(r, "512"), core::map::kAcceptScore) << Describe(r);
  EXPECT_EQ(r.image_width_px, static_cast<int>(pixGetWidth(RenderPhoto(spec).get())));
  ASSERT_FALSE(r.candidates.empty());
  // Best first: the door-number token leads, then its line.
  EXPECT_EQ(r.candidates.front().text, "512") << Describe(r);
  EXPECT_EQ(r.candidates.front().source, CandidateSource::kToken);
  ASSERT_EQ(r.lines.size(), 1u) << Describe(r);
  ASSERT_EQ(r.lines[0].words.size(), 2u) << Describe(r);
  // Boxes: "Room" left of "512", both on the sign in the middle of the door.
  const OcrBox& room = r.lines[0].words[0].box;
  const OcrBox& number = r.lines[0].words[1].box;
  EXPECT_LT(room.x_px + room.width_px, number.x_px + 5);
  EXPECT_NEAR((number.y_px + number.height_px / 2.0) / r.image_height_px, 0.4, 0.2);
  EXPECT_GT(number.height_px, 30);
  for (const TextCandidate& c : r.candidates) {
    EXPECT_GE(c.confidence, 0.0);
    EXPECT_LE(c.confidence, 1.0);
  }
}

TEST_F(DoorOcrTest, ReadsHyphenatedNumberJpeg) {
  SignSpec spec;
  spec.lines = {"5-12"};
  spec.rotation_deg = -2.5;
  spec.seed = 2;
  const OcrResult r = ReadOk(Encode(RenderPhoto(spec).get(), IFF_JFIF_JPEG));
  EXPECT_TRUE(HasCompactCandidate(r, "512")) << Describe(r);
  EXPECT_GE(BestMatch(r, "5-12"), core::map::kAcceptScore) << Describe(r);
}

TEST_F(DoorOcrTest, ReadsLetterDigitLabel) {
  SignSpec spec;
  spec.lines = {"A0.07"};
  spec.seed = 3;
  const OcrResult r = ReadOk(Encode(RenderPhoto(spec).get(), IFF_PNG));
  EXPECT_GE(BestMatch(r, "A0.07"), core::map::kAcceptScore) << Describe(r);
}

TEST_F(DoorOcrTest, MultiLineSignGivesPerLineCandidates) {
  SignSpec spec;
  spec.lines = {"Dr. Meyer", "Room 2.14"};
  spec.seed = 4;
  const OcrResult r = ReadOk(Encode(RenderPhoto(spec).get(), IFF_PNG));
  ASSERT_GE(r.lines.size(), 2u) << Describe(r);
  EXPECT_GE(BestMatch(r, "2.14"), core::map::kAcceptScore) << Describe(r);
  EXPECT_TRUE(HasCompactCandidate(r, "214")) << Describe(r);
  // The whole text is a candidate too, after those with the number.
  const auto text = std::find_if(r.candidates.begin(), r.candidates.end(),
                                 [](const auto& c) { return c.source == CandidateSource::kText; });
  ASSERT_NE(text, r.candidates.end()) << Describe(r);
  EXPECT_NE(text->text.find("Meyer"), std::string::npos) << Describe(r);
  for (const OcrLine& line : r.lines) {
    EXPECT_FALSE(line.words.empty());
    EXPECT_GT(line.box.width_px, 0);
    EXPECT_GT(line.box.height_px, 0);
  }
}

TEST_F(DoorOcrTest, ReadsLightTextOnDarkPlate) {
  SignSpec spec;
  spec.lines = {"318"};
  spec.plate = Rgb(20, 70, 150);  // white on blue
  spec.ink = Rgb(250, 250, 250);
  spec.door = Rgb(200, 195, 185);
  spec.seed = 5;
  const OcrResult r = ReadOk(Encode(RenderPhoto(spec).get(), IFF_JFIF_JPEG));
  EXPECT_TRUE(HasCompactCandidate(r, "318")) << Describe(r);
}

TEST_F(DoorOcrTest, UpscalesSmallCrop) {
  SignSpec spec;
  spec.lines = {"B-104"};
  spec.door = 0;  // just the plate
  spec.glyph_scale = 0.6;
  spec.rotation_deg = 0.0;
  spec.noise_stdev = 4.0;
  spec.seed = 6;
  PixPtr photo = RenderPhoto(spec);
  ASSERT_LT(pixGetWidth(photo.get()), 300u);
  const OcrResult r = ReadOk(Encode(photo.get(), IFF_PNG));
  EXPECT_GE(BestMatch(r, "B-104"), core::map::kAcceptScore) << Describe(r);
  // Boxes are in the input's pixels, not the upscaled working image's.
  for (const OcrLine& line : r.lines) {
    EXPECT_LE(line.box.x_px + line.box.width_px, r.image_width_px + 2);
    EXPECT_LE(line.box.y_px + line.box.height_px, r.image_height_px + 2);
  }
}

TEST_F(DoorOcrTest, AppliesExifOrientation) {
  SignSpec spec;
  spec.lines = {"Room 512"};
  spec.rotation_deg = 0.0;
  spec.seed = 7;
  PixPtr upright = RenderPhoto(spec);
  // Stored as a phone held in portrait stores it: turned 90 deg counter-
  // clockwise, with orientation 6 telling viewers to turn it clockwise.
  PixPtr stored(pixRotateOrth(upright.get(), 3));
  const std::string jpeg = WithExifOrientation(Encode(stored.get(), IFF_JFIF_JPEG), 6, false);
  ASSERT_EQ(JpegExifOrientation(jpeg), 6);
  const OcrResult r = ReadOk(jpeg);
  EXPECT_EQ(r.image_width_px, static_cast<int>(pixGetWidth(upright.get())));
  EXPECT_EQ(r.image_height_px, static_cast<int>(pixGetHeight(upright.get())));
  EXPECT_TRUE(HasCompactCandidate(r, "512")) << Describe(r);
}

TEST_F(DoorOcrTest, ReadsTiltedSign) {
  SignSpec spec;
  spec.lines = {"714"};
  spec.rotation_deg = -12.0;  // a hand-held photo; Tesseract alone reads "7\\4"
  spec.seed = 10;
  PixPtr photo = RenderPhoto(spec);
  const OcrResult r = ReadOk(Encode(photo.get(), IFF_PNG));
  EXPECT_TRUE(HasCompactCandidate(r, "714")) << Describe(r);
  // The box (mapped back through the deskew) is on the sign, near the middle.
  ASSERT_EQ(r.lines.size(), 1u) << Describe(r);
  const OcrBox& box = r.lines[0].box;
  const double cx = box.x_px + box.width_px / 2.0, cy = box.y_px + box.height_px / 2.0;
  EXPECT_NEAR(cx / r.image_width_px, 0.5, 0.15) << box.x_px << "," << box.y_px;
  EXPECT_NEAR(cy / r.image_height_px, 0.4, 0.2) << box.x_px << "," << box.y_px;
}

TEST_F(DoorOcrTest, ReadsCloseUpAndFaintPrint) {
  SignSpec close_up;  // capitals ~300 px: Tesseract alone treats them as a picture
  close_up.lines = {"17"};
  close_up.glyph_scale = 5.0;
  close_up.seed = 11;
  const OcrResult big = ReadOk(Encode(RenderPhoto(close_up).get(), IFF_JFIF_JPEG));
  EXPECT_TRUE(HasCompactCandidate(big, "17")) << Describe(big);

  SignSpec faint;  // gray on gray
  faint.lines = {"221"};
  faint.plate = Rgb(200, 200, 200);
  faint.ink = Rgb(140, 140, 140);
  faint.door = Rgb(160, 160, 160);
  faint.seed = 12;
  const OcrResult weak = ReadOk(Encode(RenderPhoto(faint).get(), IFF_PNG));
  EXPECT_TRUE(HasCompactCandidate(weak, "221")) << Describe(weak);
}

TEST_F(DoorOcrTest, BlankImageHasNoCandidates) {
  PixPtr blank(pixCreate(640, 480, 32));
  pixSetAllArbitrary(blank.get(), Rgb(128, 128, 128));
  AddNoise(blank.get(), 3.0, 8);
  const OcrResult r = ReadOk(Encode(blank.get(), IFF_PNG));
  EXPECT_TRUE(r.candidates.empty()) << Describe(r);
  EXPECT_TRUE(r.lines.empty()) << Describe(r);
  EXPECT_EQ(r.confidence, 0.0);
}

TEST_F(DoorOcrTest, ConcurrentReadsAgree) {
  const std::vector<std::pair<std::string, std::string>> signs = {
      {"Room 512", "512"}, {"5-12", "512"}, {"A0.07", "a007"}, {"318", "318"}};
  std::vector<std::string> images;
  for (size_t i = 0; i < signs.size(); ++i) {
    SignSpec spec;
    spec.lines = {signs[i].first};
    spec.seed = 20 + static_cast<uint32_t>(i);
    images.push_back(Encode(RenderPhoto(spec).get(), i % 2 ? IFF_JFIF_JPEG : IFF_PNG));
  }
  std::vector<OcrResult> results(2 * images.size());
  std::vector<std::thread> threads;
  for (size_t t = 0; t < results.size(); ++t) {
    threads.emplace_back([&, t] {
      auto r = ocr().Read(images[t % images.size()]);
      if (r.ok()) results[t] = *r;
    });
  }
  for (std::thread& t : threads) t.join();
  for (size_t t = 0; t < results.size(); ++t) {
    EXPECT_TRUE(HasCompactCandidate(results[t], signs[t % signs.size()].second))
        << t << ": " << Describe(results[t]);
  }
}

TEST_F(DoorOcrTest, RejectsBadInput) {
  auto empty = ocr().Read("");
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(empty.status().message().find("empty"), std::string::npos);

  std::mt19937 rng(9);
  std::string noise(4096, '\0');
  for (char& c : noise) c = static_cast<char>(rng());
  noise[0] = 'x';
  auto random = ocr().Read(noise);
  ASSERT_FALSE(random.ok());
  EXPECT_EQ(random.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(random.status().message().find("not a PNG or JPEG"), std::string::npos)
      << random.status().ToString();

  // Right signature, garbage after it.
  const std::string fake_png = std::string("\x89PNG\r\n\x1a\n", 8) + noise;
  auto bad_png = ocr().Read(fake_png);
  ASSERT_FALSE(bad_png.ok());
  EXPECT_EQ(bad_png.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(bad_png.status().message().find("PNG"), std::string::npos);

  SignSpec spec;
  spec.lines = {"512"};
  const std::string jpeg = Encode(RenderPhoto(spec).get(), IFF_JFIF_JPEG);
  auto truncated = ocr().Read(std::string_view(jpeg).substr(0, 200));
  ASSERT_FALSE(truncated.ok());
  EXPECT_EQ(truncated.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(truncated.status().message().find("JPEG"), std::string::npos)
      << truncated.status().ToString();

  PixPtr small(pixCreate(64, 64, 8));
  auto gif = ocr().Read(Encode(small.get(), IFF_GIF));
  ASSERT_FALSE(gif.ok());
  EXPECT_NE(gif.status().message().find("GIF images are not supported"), std::string::npos)
      << gif.status().ToString();
}

TEST_F(DoorOcrTest, EnforcesSizeLimits) {
  DoorOcrOptions options;
  options.engines = 1;
  options.max_image_bytes = 1000;
  options.max_pixels = 500 * 500;
  auto limited = DoorOcr::Create(options);
  ASSERT_TRUE(limited.ok()) << limited.status().ToString();

  auto oversized = (*limited)->Read(std::string(1001, '\x89'));
  ASSERT_FALSE(oversized.ok());
  EXPECT_EQ(oversized.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(oversized.status().message().find("max_image_bytes"), std::string::npos);

  // A small file that decodes to too many pixels (a decompression bomb).
  PixPtr big(pixCreate(1000, 600, 1));
  const std::string png = Encode(big.get(), IFF_PNG);
  ASSERT_LE(png.size(), 1000u);
  auto bomb = (*limited)->Read(png);
  ASSERT_FALSE(bomb.ok());
  EXPECT_EQ(bomb.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(bomb.status().message().find("1000x600"), std::string::npos)
      << bomb.status().ToString();
}

TEST_F(DoorOcrTest, TimeBudgetIsReported) {
  DoorOcrOptions options;
  options.engines = 1;
  options.time_budget_ms = 1;
  auto hurried = DoorOcr::Create(options);
  ASSERT_TRUE(hurried.ok()) << hurried.status().ToString();
  SignSpec spec;
  spec.lines = {"Room 512"};
  auto r = (*hurried)->Read(Encode(RenderPhoto(spec).get(), IFF_PNG));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->time_budget_exceeded);
}

// Options and the loader; no recognition needed, but Create with the default
// tessdata path is (the fixture skips if the language data is absent).
TEST_F(DoorOcrTest, MissingTessdataIsFailedPrecondition) {
  DoorOcrOptions options;
  options.tessdata_dir = "/nonexistent/tessdata";
  auto missing_dir = DoorOcr::Create(options);
  ASSERT_FALSE(missing_dir.ok());
  EXPECT_EQ(missing_dir.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_NE(missing_dir.status().message().find("/nonexistent/tessdata"), std::string::npos);

  options.tessdata_dir = SEAMNAV_SOURCE_DIR;  // a directory without traineddata
  auto missing_file = DoorOcr::Create(options);
  ASSERT_FALSE(missing_file.ok());
  EXPECT_EQ(missing_file.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_NE(missing_file.status().message().find("eng.traineddata"), std::string::npos)
      << missing_file.status().ToString();

  options.tessdata_dir.clear();
  options.language = "xyz";  // well-formed code, no such language installed
  auto missing_lang = DoorOcr::Create(options);
  ASSERT_FALSE(missing_lang.ok());
  EXPECT_EQ(missing_lang.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_NE(missing_lang.status().message().find("xyz"), std::string::npos);
}

TEST(DoorOcrOptionsTest, Validate) {
  EXPECT_TRUE(DoorOcrOptions{}.Validate().ok());
  const auto bad = [](auto mutate) {
    DoorOcrOptions o;
    mutate(o);
    return o.Validate().code() == core::StatusCode::kInvalidArgument;
  };
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.language = ""; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.language = "../etc/passwd"; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.language = "eng+"; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.language = "eng++deu"; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.max_image_bytes = 0; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.max_pixels = 0; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.engines = 0; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.engines = 17; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.min_work_side_px = 3000; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.min_word_confidence = 1.5; }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.good_enough_confidence = std::nan(""); }));
  EXPECT_TRUE(bad([](DoorOcrOptions& o) { o.time_budget_ms = -1; }));
  DoorOcrOptions two;
  two.language = "eng+deu";
  EXPECT_TRUE(two.Validate().ok());
  // Create validates before touching Tesseract.
  DoorOcrOptions zero;
  zero.engines = 0;
  auto created = DoorOcr::Create(zero);
  ASSERT_FALSE(created.ok());
  EXPECT_EQ(created.status().code(), core::StatusCode::kInvalidArgument);
}

TEST(JpegExifOrientationTest, ReadsBothByteOrdersAndToleratesJunk) {
  // A minimal JPEG-like stream: SOI, then EOI. Orientation defaults to 1.
  const std::string bare("\xFF\xD8\xFF\xD9", 4);
  EXPECT_EQ(JpegExifOrientation(bare), 1);
  for (int v = 1; v <= 8; ++v) {
    EXPECT_EQ(JpegExifOrientation(WithExifOrientation(bare, v, false)), v);
    EXPECT_EQ(JpegExifOrientation(WithExifOrientation(bare, v, true)), v);
  }
  EXPECT_EQ(JpegExifOrientation(WithExifOrientation(bare, 9, false)), 1);  // out of range
  EXPECT_EQ(JpegExifOrientation(""), 1);
  EXPECT_EQ(JpegExifOrientation("not a jpeg"), 1);
  // Every truncation of a valid block is handled without reading past the end.
  const std::string full = WithExifOrientation(bare, 6, true);
  for (size_t n = 0; n < full.size(); ++n) {
    const std::string cut = full.substr(0, n);
    const int o = JpegExifOrientation(cut);
    EXPECT_TRUE(o == 1 || o == 6) << n;
  }
}

}  // namespace
}  // namespace seamnav::ocr
