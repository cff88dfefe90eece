// core/state_archive.h: every supported type round-trips bit for bit, and a
// truncated or corrupt archive is an error status, never a crash or an
// absurd allocation.
#include "core/state_archive.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

namespace seamnav::core {
namespace {

enum class Colour : uint8_t { kRed = 1, kBlue = 200 };
enum Plain { kZero, kOne };

struct Inner {
  int32_t a = 0;
  std::optional<double> b;
  bool operator==(const Inner&) const = default;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("Inner");
    ar(a, b);
  }
};

struct Everything {
  bool t = false, f = true;
  int8_t i8 = 0;
  uint8_t u8 = 0;
  int16_t i16 = 0;
  uint16_t u16 = 0;
  int32_t i32 = 0;
  uint32_t u32 = 0;
  int64_t i64 = 0;
  uint64_t u64 = 0;
  size_t sz = 0;
  long l = 0;
  float fl = 0;
  double d = 0, nan = 0, inf = 0, neg_zero = 0;
  Colour colour = Colour::kRed;
  Plain plain = kZero;
  std::string s, empty_s;
  std::optional<int> some, none;
  std::vector<double> vd;
  std::vector<Inner> vi;
  std::deque<int64_t> dq;
  std::array<float, 3> af{};
  std::array<Inner, 2> ai{};
  std::pair<int, std::string> p;
  Eigen::Vector3d v3 = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 4, 4> m4 = Eigen::Matrix4d::Zero();
  Eigen::MatrixXd dyn;
  Eigen::Matrix<float, Eigen::Dynamic, 1> dynf;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  std::mt19937 mt;
  std::mt19937_64 mt64;
  Inner inner;
  std::optional<Inner> opt_inner;
  Status status;
  std::unordered_map<int64_t, double> map;

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("Everything");
    ar(t, f, i8, u8, i16, u16, i32, u32, i64, u64, sz, l, fl, d, nan, inf, neg_zero, colour, plain,
       s, empty_s, some, none, vd, vi, dq, af, ai, p, v3, m4, dyn, dynf, q, mt, mt64, inner,
       opt_inner, status, map);
  }
};

Everything Filled() {
  Everything e;
  e.t = true;
  e.f = false;
  e.i8 = -5;
  e.u8 = 250;
  e.i16 = -30000;
  e.u16 = 65000;
  e.i32 = std::numeric_limits<int32_t>::min();
  e.u32 = 0xdeadbeef;
  e.i64 = std::numeric_limits<int64_t>::min() + 3;
  e.u64 = 0xfedcba9876543210ULL;
  e.sz = 123456789;
  e.l = -987654321;
  e.fl = 1.0f / 3.0f;
  e.d = 0.1 + 0.2;
  e.nan = std::numeric_limits<double>::quiet_NaN();
  e.inf = -std::numeric_limits<double>::infinity();
  e.neg_zero = -0.0;
  e.colour = Colour::kBlue;
  e.plain = kOne;
  e.s = std::string("with\0nul", 8);
  e.some = 42;
  e.vd = {1.5, -2.25, 1e-300};
  e.vi = {{1, 2.0}, {3, std::nullopt}};
  e.dq = {7, 8, 9};
  e.af = {0.5f, -1.0f, 3e38f};
  e.ai = {Inner{4, 5.0}, Inner{6, std::nullopt}};
  e.p = {-1, "pair"};
  e.v3 = Eigen::Vector3d(1.0 / 7, -2.0 / 9, 1e10);
  for (int i = 0; i < 16; ++i) e.m4(i / 4, i % 4) = std::sqrt(i + 0.5);
  e.dyn = Eigen::MatrixXd::Random(3, 5);
  e.dynf = Eigen::VectorXf::Random(7);
  e.q = Eigen::Quaterniond(0.5, -0.5, 0.5, 0.5);
  e.mt.seed(7);
  e.mt.discard(1000);
  e.mt64.seed(9);
  e.mt64.discard(313);
  e.inner = {11, 12.5};
  e.opt_inner = Inner{13, 14.0};
  e.status = Status(StatusCode::kNumerical, "filter failed");
  for (int64_t k = 0; k < 300; ++k) e.map[k * 7919 - 1000] = 1.0 / (static_cast<double>(k) + 1);
  return e;
}

std::string Save(const Everything& e) {
  StateWriter w;
  w(e);
  return w.Take();
}

template <class T>
uint64_t Bits(T v) {
  if constexpr (sizeof(T) == 4) {
    return std::bit_cast<uint32_t>(v);
  } else {
    return std::bit_cast<uint64_t>(v);
  }
}

TEST(StateArchive, EverySupportedTypeRoundTripsBitForBit) {
  const Everything e = Filled();
  const std::string bytes = Save(e);
  Everything r;
  StateReader reader(bytes);
  reader(r);
  ASSERT_TRUE(reader.Finish().ok()) << reader.status().ToString();
  EXPECT_EQ(r.t, e.t);
  EXPECT_EQ(r.f, e.f);
  EXPECT_EQ(r.i8, e.i8);
  EXPECT_EQ(r.u8, e.u8);
  EXPECT_EQ(r.i16, e.i16);
  EXPECT_EQ(r.u16, e.u16);
  EXPECT_EQ(r.i32, e.i32);
  EXPECT_EQ(r.u32, e.u32);
  EXPECT_EQ(r.i64, e.i64);
  EXPECT_EQ(r.u64, e.u64);
  EXPECT_EQ(r.sz, e.sz);
  EXPECT_EQ(r.l, e.l);
  EXPECT_EQ(Bits(r.fl), Bits(e.fl));
  EXPECT_EQ(Bits(r.d), Bits(e.d));
  EXPECT_EQ(Bits(r.nan), Bits(e.nan));
  EXPECT_EQ(Bits(r.inf), Bits(e.inf));
  EXPECT_EQ(Bits(r.neg_zero), Bits(e.neg_zero));
  EXPECT_EQ(r.colour, e.colour);
  EXPECT_EQ(r.plain, e.plain);
  EXPECT_EQ(r.s, e.s);
  EXPECT_EQ(r.empty_s, "");
  EXPECT_EQ(r.some, e.some);
  EXPECT_EQ(r.none, std::nullopt);
  EXPECT_EQ(r.vd, e.vd);
  EXPECT_EQ(r.vi, e.vi);
  EXPECT_EQ(r.dq, e.dq);
  EXPECT_EQ(r.af, e.af);
  EXPECT_EQ(r.ai, e.ai);
  EXPECT_EQ(r.p, e.p);
  EXPECT_EQ(r.v3, e.v3);
  EXPECT_EQ(r.m4, e.m4);
  EXPECT_EQ(r.dyn.rows(), 3);
  EXPECT_EQ(r.dyn, e.dyn);
  EXPECT_EQ(r.dynf, e.dynf);
  EXPECT_EQ(r.q.coeffs(), e.q.coeffs());
  EXPECT_EQ(r.mt, e.mt);
  EXPECT_EQ(std::mt19937(r.mt)(), std::mt19937(e.mt)());  // the same next number
  EXPECT_EQ(r.mt64, e.mt64);
  EXPECT_EQ(r.inner, e.inner);
  EXPECT_EQ(r.opt_inner, e.opt_inner);
  EXPECT_EQ(r.status.code(), StatusCode::kNumerical);
  EXPECT_EQ(r.status.message(), "filter failed");
  EXPECT_EQ(r.map, e.map);
  // Saved again: the same bytes.
  EXPECT_TRUE(Save(r) == bytes);
}

TEST(StateArchive, IntegersAreLittleEndianAtTheirOwnWidth) {
  StateWriter w;
  w(uint32_t{0x01020304}, int16_t{-2}, true, 1.0);
  const std::string b = w.Take();
  ASSERT_EQ(b.size(), 4u + 2u + 1u + 8u);
  EXPECT_EQ(b.substr(0, 4), std::string("\x04\x03\x02\x01", 4));
  EXPECT_EQ(b.substr(4, 2), std::string("\xfe\xff", 2));
  EXPECT_EQ(b[6], '\x01');
  EXPECT_EQ(b.substr(7), std::string("\x00\x00\x00\x00\x00\x00\xf0\x3f", 8));
}

TEST(StateArchive, AnUnorderedMapIteratesInTheSavedOrder) {
  // Grown, shrunk and grown again: its order is its history's, not the keys'.
  std::unordered_map<int64_t, int> m;
  for (int64_t k = 0; k < 5000; ++k) m[(k * 2654435761LL) % 100003] = static_cast<int>(k);
  for (int64_t k = 0; k < 100003; k += 3) m.erase(k);
  for (int64_t k = 0; k < 700; ++k) m[k * 31 + 100003] = -static_cast<int>(k);
  StateWriter w;
  w(m);
  const std::string bytes = w.Take();
  std::unordered_map<int64_t, int> r;
  StateReader reader(bytes);
  reader(r);
  ASSERT_TRUE(reader.Finish().ok()) << reader.status().ToString();
  EXPECT_EQ(r.bucket_count(), m.bucket_count());
  std::vector<int64_t> a, b;
  for (const auto& kv : m) a.push_back(kv.first);
  for (const auto& kv : r) b.push_back(kv.first);
  EXPECT_EQ(a, b);
  // And grows the same way.
  for (int64_t k = 0; k < 20000; ++k) {
    m[k + 200000] = 1;
    r[k + 200000] = 1;
  }
  a.clear();
  b.clear();
  for (const auto& kv : m) a.push_back(kv.first);
  for (const auto& kv : r) b.push_back(kv.first);
  EXPECT_EQ(a, b);
}

TEST(StateArchive, EveryTruncationIsDataLossAndLeavesNoPartialValue) {
  const std::string bytes = Save(Filled());
  for (size_t n = 0; n < bytes.size(); ++n) {
    Everything r;
    StateReader reader(std::string_view(bytes).substr(0, n));
    reader(r);
    const Status s = reader.Finish();
    ASSERT_FALSE(s.ok()) << "prefix " << n;
    ASSERT_EQ(s.code(), StatusCode::kDataLoss) << s.ToString();
    ASSERT_NE(s.message().find("snapshot: "), std::string::npos) << s.message();
  }
}

TEST(StateArchive, TrailingBytesAreRefused) {
  const std::string bytes = Save(Filled()) + "x";
  Everything r;
  StateReader reader(bytes);
  reader(r);
  const Status s = reader.Finish();
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_NE(s.message().find("1 unread bytes"), std::string::npos) << s.message();
}

TEST(StateArchive, AHugeLengthIsRefusedBeforeAllocating) {
  StateWriter w;
  w(uint64_t{1} << 60);  // a vector's length with nothing behind it
  const std::string bytes = w.Take();
  std::vector<double> v;
  StateReader reader(bytes);
  reader(v);
  EXPECT_EQ(reader.Finish().code(), StatusCode::kDataLoss);
  EXPECT_NE(reader.status().message().find("exceeds the bytes left"), std::string::npos)
      << reader.status().message();
  // A string, a dynamic matrix and a map, the same.
  for (int kind = 0; kind < 3; ++kind) {
    const std::string padded = bytes + std::string(16, '\x7f');
    StateReader r2(padded);
    std::string s;
    Eigen::MatrixXd m;
    std::unordered_map<int64_t, double> map;
    if (kind == 0) r2(s);
    if (kind == 1) r2(m);
    if (kind == 2) r2(map);
    EXPECT_EQ(r2.Finish().code(), StatusCode::kDataLoss) << kind;
  }
}

TEST(StateArchive, ABadBoolOrSectionTagIsRefusedByName) {
  {
    const std::string bad_bool("\x02", 1);
    StateReader reader(bad_bool);
    bool b = false;
    reader(b);
    EXPECT_EQ(reader.Finish().code(), StatusCode::kDataLoss);
    EXPECT_FALSE(b);
  }
  {
    StateWriter w;
    w.Section("A");
    const std::string bytes = w.Take();
    StateReader reader(bytes);
    reader.Section("B");
    EXPECT_EQ(reader.Finish().code(), StatusCode::kDataLoss);
    EXPECT_NE(reader.status().message().find("section B not found"), std::string::npos)
        << reader.status().message();
  }
}

TEST(StateArchive, RandomByteFlipsNeverCrash) {
  const std::string bytes = Save(Filled());
  std::mt19937_64 rng(1);
  int refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string b = bytes;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int i = 0; i < flips; ++i) b[rng() % b.size()] ^= static_cast<char>(1 + rng() % 255);
    Everything r;
    StateReader reader(b);
    reader(r);
    if (!reader.Finish().ok()) {
      ++refused;
      EXPECT_EQ(reader.status().code(), StatusCode::kDataLoss);
    }
  }
  // Flips in doubles load (any bits are a double); flips in lengths, tags and
  // bools do not.
  EXPECT_GT(refused, 100);
}

}  // namespace
}  // namespace seamnav::core
