#include "proto/wire/batch_pack.h"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <vector>

#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/unknown_field_set.h"

namespace seamnav::wire {
namespace {

// ---------------------------------------------------------------- bit I/O

class BitWriter {
 public:
  // Appends to *out (which it grows ahead in blocks and trims at Finish).
  explicit BitWriter(std::string* out) : out_(out), pos_(out->size()) {}
  // The low `bits` (0-64) of v, least significant first.
  [[gnu::always_inline]] void Put(uint64_t v, int bits) {
    if (bits > 32) {
      Put32(v & 0xffffffffu, 32);
      Put32(v >> 32, bits - 32);
    } else {
      Put32(v, bits);
    }
  }
  // Whole bytes out; the last one padded with zeros.
  void Finish() {
    out_->resize(pos_);
    while (fill_ > 0) {
      out_->push_back(static_cast<char>(acc_ & 0xff));
      acc_ >>= 8;
      fill_ = std::max(0, fill_ - 8);
    }
    acc_ = 0;
    pos_ = out_->size();
  }

 private:
  // bits in [0, 32] (0: nothing).
  [[gnu::always_inline]] void Put32(uint64_t v, int bits) {
    acc_ |= (v & ((uint64_t{1} << bits) - 1)) << fill_;
    fill_ += bits;
    if (fill_ >= 32) {
      if (pos_ + 4 > out_->size()) {
        const size_t room = out_->capacity();  // free up to the capacity
        out_->resize(room >= pos_ + 4 ? room : 2 * room + 64);
      }
      char* p = out_->data() + pos_;
      p[0] = static_cast<char>(acc_ & 0xff);
      p[1] = static_cast<char>((acc_ >> 8) & 0xff);
      p[2] = static_cast<char>((acc_ >> 16) & 0xff);
      p[3] = static_cast<char>((acc_ >> 24) & 0xff);
      pos_ += 4;
      acc_ >>= 32;
      fill_ -= 32;
    }
  }

  std::string* out_;
  size_t pos_;        // the bytes of *out_ written; the rest is room ahead
  uint64_t acc_ = 0;  // fill_ (< 32) bits waiting
  int fill_ = 0;
};

class BitReader {
 public:
  explicit BitReader(std::string_view in) : in_(in) {}
  // The next `bits` (0-64), least significant first; false (and keeps
  // failing) past the end of the input.
  bool Get(int bits, uint64_t* v) {
    if (bits > 32) {
      uint64_t low = 0, high = 0;
      if (!Get32(32, &low) || !Get32(bits - 32, &high)) return false;
      *v = low | (high << 32);
      return true;
    }
    return Get32(bits, v);
  }
  // A run of up to `max` (<= 32) one bits: false past the end; else *ones
  // is the run's length, and the zero that ended it (if it is shorter than
  // max) is taken too.
  bool Ones(int max, uint64_t* ones) {
    if (!ok_) return false;
    Refill();
    const int n = std::countr_one(acc_);  // stops at a zero beyond fill_ too
    if (n >= max && fill_ >= max) {
      Take(max);
      *ones = static_cast<uint64_t>(max);
      return true;
    }
    if (n >= fill_) return ok_ = false;  // no zero before the end
    Take(n + 1);
    *ones = static_cast<uint64_t>(n);
    return true;
  }
  bool ok() const { return ok_; }

 private:
  // bits <= 32.
  bool Get32(int bits, uint64_t* v) {
    if (!ok_) return false;
    if (fill_ < bits) {
      Refill();
      if (fill_ < bits) return ok_ = false;
    }
    *v = acc_ & ((uint64_t{1} << bits) - 1);
    Take(bits);
    return true;
  }
  // Whole bytes into acc_ while they fit (fill_ ends above 56 unless the
  // input ended); the bits above fill_ are zero.
  void Refill() {
    while (fill_ <= 56 && pos_ < in_.size()) {
      acc_ |= uint64_t{static_cast<uint8_t>(in_[pos_++])} << fill_;
      fill_ += 8;
    }
  }
  // bits <= 32 <= fill_.
  void Take(int bits) {
    acc_ >>= bits;
    fill_ -= bits;
  }

  std::string_view in_;
  size_t pos_ = 0;
  uint64_t acc_ = 0;  // fill_ (<= 64) bits read ahead
  int fill_ = 0;
  bool ok_ = true;
};

int BitLength(uint64_t v) { return static_cast<int>(std::bit_width(v)); }

uint64_t ZigZag(uint64_t r) {
  const auto s = static_cast<int64_t>(r);
  return (r << 1) ^ static_cast<uint64_t>(s >> 63);
}
uint64_t UnZigZag(uint64_t u) { return (u >> 1) ^ (~(u & 1) + 1); }

// A number of any size: its bit length (7 bits), then its bits.
void PutWide(BitWriter& w, uint64_t v) {
  const int n = BitLength(v);
  w.Put(static_cast<uint64_t>(n), 7);
  w.Put(v, n);
}
bool GetWide(BitReader& r, uint64_t* v) {
  uint64_t n = 0;
  if (!r.Get(7, &n) || n > 64) return false;
  return r.Get(static_cast<int>(n), v);
}

// Rice code with parameter k; a quotient of kEscape or more is written as
// kEscape ones and the value in full.
constexpr uint64_t kEscape = 16;
void PutRice(BitWriter& w, uint64_t u, int k) {
  const uint64_t q = u >> k;
  if (q < kEscape) {
    // q ones, a zero, the low k bits: one write when they fit in 32 bits.
    const uint64_t unary = (uint64_t{1} << q) - 1;
    const int n = static_cast<int>(q) + 1 + k;
    if (n <= 32) {
      w.Put(unary | ((u & ((uint64_t{1} << k) - 1)) << (q + 1)), n);
    } else {
      w.Put(unary, static_cast<int>(q) + 1);
      w.Put(u, k);
    }
  } else {
    w.Put((uint64_t{1} << kEscape) - 1, static_cast<int>(kEscape));
    PutWide(w, u);
  }
}
bool GetRice(BitReader& r, int k, uint64_t* u) {
  uint64_t q = 0;
  if (!r.Ones(static_cast<int>(kEscape), &q)) return false;
  if (q == kEscape) return GetWide(r, u);
  uint64_t low = 0;
  if (!r.Get(k, &low)) return false;
  *u = (q << k) | low;
  return true;
}

// ------------------------------------------------------- integer columns

constexpr int kMaxOrder = 3;
// More values than this in all columns together are corrupt (a batch is far
// smaller: the wire's 16 MiB hold 4 Mi floats, the decoder's sample limit is
// 20,000 over all series). A column of zeros takes a few bits whatever its
// length, so this bounds what corrupt bytes can make UnpackBatch allocate
// and fill.
constexpr uint64_t kMaxValues = uint64_t{1} << 22;

// The prediction of x[i] by the fixed predictor of order p (its residual
// x[i] - prediction is the p-th difference), modulo 2^64 so that any input
// round-trips.
uint64_t Predict(const uint64_t* x, size_t i, int p) {
  switch (p) {
    case 0:
      return 0;
    case 1:
      return x[i - 1];
    case 2:
      return 2 * x[i - 1] - x[i - 2];
    default:
      return 3 * x[i - 1] - 3 * x[i - 2] + x[i - 3];
  }
}

// Buffers reused column after column, and the times of the series already
// written or read (a series may share another's).
using Times = google::protobuf::RepeatedField<int64_t>;
using Floats = google::protobuf::RepeatedField<float>;
struct Columns {
  std::vector<uint64_t> ints, scratch, ref;
  std::vector<uint64_t> diff;  // the residuals of the order chosen (1-3)
  std::vector<const Times*> times;
  size_t series_n = 0;           // the sample count of the series being written or read
  uint64_t budget = kMaxValues;  // values still allowed in the batch being read
  // Takes n values from the budget; false when they exceed it (corrupt).
  bool Take(size_t n) {
    if (n > budget) return false;
    budget -= n;
    return true;
  }
};

uint64_t Magnitude(uint64_t r) {
  const auto s = static_cast<int64_t>(r);
  return s < 0 ? uint64_t{0} - r : r;
}
// static_cast<double>(Magnitude(r)), in two instructions: rounding to
// nearest is symmetric, and -2^63 converts exactly.
double MagnitudeAsDouble(uint64_t r) {
  return std::fabs(static_cast<double>(static_cast<int64_t>(r)));
}

// x's length is known to the reader. Order (2 bits); the first `order`
// values in full (PutWide of their zigzag); the greatest common divisor of
// the residuals of the rest (PutWide; 0 when they are all 0, and then
// nothing follows: a constant or linear column costs a few bits); the Rice
// parameter (6 bits); the residuals divided by it. The divisor makes
// coarse times cheap (milliseconds in nanoseconds: 10^6); value columns
// rarely have one, so `divisor` false writes 1 without looking.
void PutInts(BitWriter& w, const std::vector<uint64_t>& x, Columns& c, bool divisor) {
  const size_t n = x.size();
  if (n == 0) return;
  // The size of the residuals of every order (successive differences), in
  // one pass; four sums so that they add up independently, each in the
  // order of i.
  double cost[kMaxOrder + 1] = {MagnitudeAsDouble(x[0]), 0, 0, 0};
  if (n > 1) {
    uint64_t d1 = x[1] - x[0];
    cost[0] += MagnitudeAsDouble(x[1]);
    cost[1] += MagnitudeAsDouble(d1);
    if (n > 2) {
      const uint64_t e1 = x[2] - x[1];
      uint64_t d2 = e1 - d1;
      cost[0] += MagnitudeAsDouble(x[2]);
      cost[1] += MagnitudeAsDouble(e1);
      cost[2] += MagnitudeAsDouble(d2);
      d1 = e1;
      for (size_t i = 3; i < n; ++i) {
        const uint64_t f1 = x[i] - x[i - 1];
        const uint64_t f2 = f1 - d1;
        const uint64_t f3 = f2 - d2;
        cost[0] += MagnitudeAsDouble(x[i]);
        cost[1] += MagnitudeAsDouble(f1);
        cost[2] += MagnitudeAsDouble(f2);
        cost[3] += MagnitudeAsDouble(f3);
        d1 = f1;
        d2 = f2;
      }
    }
  }
  int order = 0;
  for (int p = 1; p <= kMaxOrder && static_cast<size_t>(p) < n; ++p) {
    if (cost[p] < cost[order]) order = p;
  }
  w.Put(static_cast<uint64_t>(order), 2);
  const auto start = static_cast<size_t>(order);
  for (size_t i = 0; i < start; ++i) PutWide(w, ZigZag(x[i]));
  if (start == n) return;
  // The chosen order's residuals (its p-th differences, modulo 2^64).
  const uint64_t* res = x.data();
  if (order > 0) {
    std::vector<uint64_t>& d = c.diff;
    d.resize(n);
    const uint64_t* v = x.data();
    // x[i] - Predict(v, i, order), one loop per order.
    switch (order) {
      case 1:
        for (size_t i = start; i < n; ++i) d[i] = v[i] - v[i - 1];
        break;
      case 2:
        for (size_t i = start; i < n; ++i) d[i] = v[i] - (2 * v[i - 1] - v[i - 2]);
        break;
      default:
        for (size_t i = start; i < n; ++i) {
          d[i] = v[i] - (3 * v[i - 1] - 3 * v[i - 2] + v[i - 3]);
        }
        break;
    }
    res = d.data();
  }
  uint64_t g = 0;
  if (divisor) {
    for (size_t i = start; i < n && g != 1; ++i) g = std::gcd(g, Magnitude(res[i]));
  } else {
    // A residual that is not 0 adds at least 1 to the chosen order's cost,
    // which sums their sizes from `start` on.
    g = cost[order] > 0 ? 1 : 0;
  }
  PutWide(w, g);
  if (g == 0) return;
  std::vector<uint64_t>& u = c.scratch;
  u.resize(n - start);
  // The Rice parameter that codes the residuals in the fewest bits, from
  // their count and sum per bit length (exact for the lengths whose
  // quotients are all 0 or all escaped, within a bit per residual for the
  // others). A mean would follow a single outlier (e.g. the first interval
  // of a batch) which the escape codes better.
  uint64_t count[65] = {};
  double sum[65] = {};
  uint64_t all = 0;  // every z's bits: the longest z's length
  for (size_t i = start; i < n; ++i) {
    const uint64_t q = g == 1 ? Magnitude(res[i]) : Magnitude(res[i]) / g;
    const uint64_t z = ZigZag(static_cast<int64_t>(res[i]) < 0 ? uint64_t{0} - q : q);
    u[i - start] = z;
    all |= z;
    const int len = BitLength(z);
    ++count[len];
    sum[len] += static_cast<double>(z);
  }
  // Candidates around the median's bit length.
  int median = 0;
  for (uint64_t below = count[0]; below * 2 < u.size(); below += count[++median]) {
  }
  int lens[65];
  int used = 0;
  for (int len = 0, longest = BitLength(all); len <= longest; ++len) {
    if (count[len] != 0) lens[used++] = len;
  }
  int k = 0;
  double k_bits = -1;
  for (int cand = std::max(0, median - 3); cand <= std::min(63, median + 1); ++cand) {
    double bits = 0;
    for (int j = 0; j < used; ++j) {
      const int len = lens[j];
      const auto m = static_cast<double>(count[len]);
      if (len <= cand) {
        bits += m * (cand + 1);  // quotient 0
      } else if (len - 1 - cand >= 4) {
        bits += m * (static_cast<double>(kEscape) + 7 + len);  // quotient >= 16
      } else {
        bits += sum[len] / Pow2(cand) + m * (cand + 1);
      }
    }
    if (k_bits < 0 || bits < k_bits) {
      k_bits = bits;
      k = cand;
    }
  }
  w.Put(static_cast<uint64_t>(k), 6);
  for (uint64_t v : u) PutRice(w, v, k);
}

bool GetInts(BitReader& r, size_t n, std::vector<uint64_t>* x) {
  x->assign(n, 0);
  if (n == 0) return true;
  uint64_t order = 0, g = 0, k = 0, u = 0;
  if (!r.Get(2, &order)) return false;
  const size_t start = std::min(n, static_cast<size_t>(order));
  for (size_t i = 0; i < start; ++i) {
    if (!GetWide(r, &u)) return false;
    (*x)[i] = UnZigZag(u);
  }
  if (start == n) return true;
  if (!GetWide(r, &g)) return false;
  if (g != 0 && !r.Get(6, &k)) return false;
  for (size_t i = start; i < n; ++i) {
    uint64_t residual = 0;
    if (g != 0) {
      if (!GetRice(r, static_cast<int>(k), &u)) return false;
      residual = UnZigZag(u) * g;
    }
    (*x)[i] = Predict(x->data(), i, static_cast<int>(order)) + residual;
  }
  return true;
}

void PutLength(BitWriter& w, size_t n) { PutWide(w, static_cast<uint64_t>(n)); }
bool GetLength(BitReader& r, size_t* n) {
  uint64_t v = 0;
  if (!GetWide(r, &v) || v > kMaxValues) return false;
  *n = static_cast<size_t>(v);
  return true;
}

// --------------------------------------------------------- value columns

// A value column's length: 1 (1 bit) when it is its series' sample count,
// else 0 and the length.
void PutColumnLength(BitWriter& w, size_t n, const Columns& c) {
  w.Put(n == c.series_n ? 1 : 0, 1);
  if (n != c.series_n) PutLength(w, n);
}
bool GetColumnLength(BitReader& r, size_t* n, const Columns& c) {
  uint64_t same = 0;
  if (!r.Get(1, &same)) return false;
  if (same == 1) {
    *n = c.series_n;
    return true;
  }
  return GetLength(r, n);
}

// The values in units of 2^-exp (QuantiseSample's integers), or false when
// one has none (NaN, infinity, 2^40 steps or more).
template <typename Field>
bool Steps(const Field& values, int exp, std::vector<uint64_t>* out) {
  const double scale = Pow2(exp);
  const double exact = Pow2(24 - exp);  // from here on v * scale is an integer
  const double limit = Pow2(40 - exp);
  constexpr double kRound = 6755399441055744.0;  // as in QuantiseSample
  out->resize(static_cast<size_t>(values.size()));
  uint64_t* o = out->data();
  for (int i = 0; i < values.size(); ++i) {
    const double v = values.Get(i);
    const double a = std::fabs(v);
    if (!(a < limit)) return false;
    const double steps = a < exact ? (v * scale + kRound) - kRound : v * scale;
    o[i] = static_cast<uint64_t>(static_cast<int64_t>(steps));
  }
  return true;
}

// A float column: its length, then a mode bit. 1: quantised: the step's
// exponent (6 bits, +32), a bit saying the integers are differences from
// `ref` (the same sample's integers of a related column), and the integers;
// 0: the float32 bits of the quantised values (NaN and infinities as they
// are).
template <typename Field>
void PutFloats(BitWriter& w, const Field& values, int exp, Columns& c,
               const std::vector<uint64_t>* ref = nullptr) {
  std::vector<uint64_t>& ints = c.ints;
  const int n = values.size();
  PutColumnLength(w, static_cast<size_t>(n), c);
  if (n == 0) return;
  const bool quantised = Steps(values, exp, &ints);
  w.Put(quantised ? 1 : 0, 1);
  if (quantised) {
    w.Put(static_cast<uint64_t>(exp + 32), 6);
    const bool diff = ref != nullptr && ref->size() == ints.size();
    w.Put(diff ? 1 : 0, 1);
    if (diff) {
      for (size_t i = 0; i < ints.size(); ++i) ints[i] -= (*ref)[i];
    }
    PutInts(w, ints, c, /*divisor=*/false);
    return;
  }
  for (int i = 0; i < n; ++i) {
    uint32_t bits = 0;
    const float v = QuantiseSample(values.Get(i), exp);
    std::memcpy(&bits, &v, sizeof bits);
    w.Put(bits, 32);
  }
}

// `ref` as PutFloats had it (nullptr when it had none).
template <typename Field>
bool GetFloats(BitReader& r, Field* values, Columns& c,
               const std::vector<uint64_t>* ref = nullptr) {
  std::vector<uint64_t>& ints = c.ints;
  size_t n = 0;
  if (!GetColumnLength(r, &n, c) || !c.Take(n)) return false;
  values->Clear();
  if (n == 0) return true;
  values->Reserve(static_cast<int>(n));
  uint64_t mode = 0;
  if (!r.Get(1, &mode)) return false;
  if (mode == 1) {
    uint64_t e = 0, diff = 0;
    if (!r.Get(6, &e) || !r.Get(1, &diff)) return false;
    if (diff == 1 && (ref == nullptr || ref->size() != n)) return false;
    if (!GetInts(r, n, &ints)) return false;
    const double step = Pow2(32 - static_cast<int>(e));
    constexpr int64_t kMaxSteps = int64_t{1} << 40;
    for (size_t i = 0; i < n; ++i) {
      const auto k = static_cast<int64_t>(ints[i] + (diff == 1 ? (*ref)[i] : 0));
      if (k >= kMaxSteps || k <= -kMaxSteps) return false;  // never written
      values->Add(static_cast<float>(static_cast<double>(k) * step));
    }
    return true;
  }
  for (size_t i = 0; i < n; ++i) {
    uint64_t bits = 0;
    if (!r.Get(32, &bits)) return false;
    const auto b32 = static_cast<uint32_t>(bits);
    float v = 0;
    std::memcpy(&v, &b32, sizeof v);
    values->Add(v);
  }
  return true;
}

// A series' times: 0 (3 bits) and the column, or the 1-based index of an
// earlier series with the very same times (the uncalibrated magnetometer
// and the calibrated one, accelerometer and gyroscope on some phones).
void PutTimes(BitWriter& w, const Times& dt, Columns& c) {
  for (size_t j = 0; j < c.times.size(); ++j) {
    const Times& other = *c.times[j];
    if (dt.size() > 0 && other.size() == dt.size() &&
        std::memcmp(other.data(), dt.data(), sizeof(int64_t) * static_cast<size_t>(dt.size())) ==
            0) {
      w.Put(j + 1, 3);
      c.times.push_back(&dt);
      c.series_n = static_cast<size_t>(dt.size());
      return;
    }
  }
  w.Put(0, 3);
  c.times.push_back(&dt);
  c.series_n = static_cast<size_t>(dt.size());
  std::vector<uint64_t>& ints = c.ints;
  const int n = dt.size();
  PutLength(w, static_cast<size_t>(n));
  ints.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) ints[static_cast<size_t>(i)] = static_cast<uint64_t>(dt.Get(i));
  PutInts(w, ints, c, /*divisor=*/true);
}

bool GetTimes(BitReader& r, Times* dt, Columns& c) {
  uint64_t same = 0;
  if (!r.Get(3, &same)) return false;
  if (same != 0) {
    if (same > c.times.size() || !c.Take(static_cast<size_t>(c.times[same - 1]->size()))) {
      return false;
    }
    *dt = *c.times[same - 1];
    c.times.push_back(dt);
    c.series_n = static_cast<size_t>(dt->size());
    return true;
  }
  c.times.push_back(dt);
  std::vector<uint64_t>& ints = c.ints;
  size_t n = 0;
  if (!GetLength(r, &n) || !c.Take(n)) return false;
  if (!GetInts(r, n, &ints)) return false;
  dt->Clear();
  dt->Reserve(static_cast<int>(n));
  for (uint64_t v : ints) dt->Add(static_cast<int64_t>(v));
  c.series_n = n;
  return true;
}

// The series, in this order, each as a presence bit, then its times and
// value columns.

// A series of three value columns (vector, attitude).
void PutThree(BitWriter& w, const Times& dt, const Floats& a, const Floats& b, const Floats& z,
              int exp, Columns& c) {
  PutTimes(w, dt, c);
  PutFloats(w, a, exp, c);
  PutFloats(w, b, exp, c);
  PutFloats(w, z, exp, c);
}
bool GetThree(BitReader& r, Times* dt, Floats* a, Floats* b, Floats* z, Columns& c) {
  return GetTimes(r, dt, c) && GetFloats(r, a, c) && GetFloats(r, b, c) && GetFloats(r, z, c);
}
void PutVector3(BitWriter& w, const v1::Vector3Series& s, int exp, Columns& c) {
  PutThree(w, s.dt_ns(), s.x(), s.y(), s.z(), exp, c);
}
bool GetVector3(BitReader& r, v1::Vector3Series* s, Columns& c) {
  return GetThree(r, s->mutable_dt_ns(), s->mutable_x(), s->mutable_y(), s->mutable_z(), c);
}
// The uncalibrated field is the calibrated one plus the bias (Android), so
// with `calibrated` given (the same sample count) its columns are kept as
// differences from calibrated + bias; the bias comes first for that.
std::vector<uint64_t>* MagReference(const v1::MagneticSeries& calibrated, const Floats& cal_axis,
                                    const Floats& bias_axis, int n, Columns& c) {
  if (calibrated.dt_ns_size() != n || cal_axis.size() != n) return nullptr;
  if (!Steps(cal_axis, kMagStepExp, &c.ref)) return nullptr;
  if (bias_axis.size() == n) {
    if (!Steps(bias_axis, kMagStepExp, &c.scratch)) return nullptr;
    for (int i = 0; i < n; ++i) c.ref[static_cast<size_t>(i)] += c.scratch[static_cast<size_t>(i)];
  }
  return &c.ref;
}

void PutMagnetic(BitWriter& w, const v1::MagneticSeries& s, const v1::MagneticSeries* calibrated,
                 Columns& c) {
  PutTimes(w, s.dt_ns(), c);
  PutFloats(w, s.bias_x_ut(), kMagStepExp, c);
  PutFloats(w, s.bias_y_ut(), kMagStepExp, c);
  PutFloats(w, s.bias_z_ut(), kMagStepExp, c);
  const int n = static_cast<int>(c.series_n);  // the times just written: as the reader sees it
  // The reference (in c.ref, which the column's own coding leaves alone) is
  // built before the column is written.
  auto put = [&](const Floats& axis, const Floats& cal_axis, const Floats& bias_axis) {
    PutFloats(w, axis, kMagStepExp, c,
              calibrated ? MagReference(*calibrated, cal_axis, bias_axis, n, c) : nullptr);
  };
  put(s.x_ut(), calibrated ? calibrated->x_ut() : s.x_ut(), s.bias_x_ut());
  put(s.y_ut(), calibrated ? calibrated->y_ut() : s.y_ut(), s.bias_y_ut());
  put(s.z_ut(), calibrated ? calibrated->z_ut() : s.z_ut(), s.bias_z_ut());
}
bool GetMagnetic(BitReader& r, v1::MagneticSeries* s, const v1::MagneticSeries* calibrated,
                 Columns& c) {
  if (!GetTimes(r, s->mutable_dt_ns(), c) || !GetFloats(r, s->mutable_bias_x_ut(), c) ||
      !GetFloats(r, s->mutable_bias_y_ut(), c) || !GetFloats(r, s->mutable_bias_z_ut(), c)) {
    return false;
  }
  const int n = static_cast<int>(c.series_n);
  auto get = [&](Floats* axis, const Floats& cal_axis, const Floats& bias_axis) {
    return GetFloats(r, axis, c,
                     calibrated ? MagReference(*calibrated, cal_axis, bias_axis, n, c) : nullptr);
  };
  return get(s->mutable_x_ut(), calibrated ? calibrated->x_ut() : s->x_ut(), s->bias_x_ut()) &&
         get(s->mutable_y_ut(), calibrated ? calibrated->y_ut() : s->y_ut(), s->bias_y_ut()) &&
         get(s->mutable_z_ut(), calibrated ? calibrated->z_ut() : s->z_ut(), s->bias_z_ut());
}
void PutScalar(BitWriter& w, const v1::ScalarSeries& s, int exp, Columns& c) {
  PutTimes(w, s.dt_ns(), c);
  PutFloats(w, s.value(), exp, c);
}
bool GetScalar(BitReader& r, v1::ScalarSeries* s, Columns& c) {
  return GetTimes(r, s->mutable_dt_ns(), c) && GetFloats(r, s->mutable_value(), c);
}
void PutAttitude(BitWriter& w, const v1::AttitudeSeries& s, Columns& c) {
  PutThree(w, s.dt_ns(), s.yaw_deg(), s.pitch_deg(), s.roll_deg(), kAttitudeStepExp, c);
}
bool GetAttitude(BitReader& r, v1::AttitudeSeries* s, Columns& c) {
  return GetThree(r, s->mutable_dt_ns(), s->mutable_yaw_deg(), s->mutable_pitch_deg(),
                  s->mutable_roll_deg(), c);
}

core::Status Corrupt(const std::string& what) {
  return core::Status(core::StatusCode::kDataLoss, "packed batch: " + what);
}

}  // namespace

bool IsPackedBatch(std::string_view bytes) {
  return !bytes.empty() && bytes[0] == kPackedBatchMark;
}

void QuantiseBatch(v1::SensorBatch* batch) {
  auto round = [](Floats* values, int exp) {
    for (float& v : *values) v = QuantiseSample(v, exp);
  };
  auto vector3 = [&](v1::Vector3Series* s, int exp) {
    round(s->mutable_x(), exp);
    round(s->mutable_y(), exp);
    round(s->mutable_z(), exp);
  };
  auto magnetic = [&](v1::MagneticSeries* s) {
    for (auto* values : {s->mutable_x_ut(), s->mutable_y_ut(), s->mutable_z_ut(),
                         s->mutable_bias_x_ut(), s->mutable_bias_y_ut(), s->mutable_bias_z_ut()}) {
      round(values, kMagStepExp);
    }
  };
  if (batch->has_accel_mps2()) vector3(batch->mutable_accel_mps2(), kAccelStepExp);
  if (batch->has_gyro_radps()) vector3(batch->mutable_gyro_radps(), kGyroStepExp);
  if (batch->has_mag_ut()) magnetic(batch->mutable_mag_ut());
  if (batch->has_mag_uncalibrated_ut()) magnetic(batch->mutable_mag_uncalibrated_ut());
  if (batch->has_light_lux()) round(batch->mutable_light_lux()->mutable_value(), kLightStepExp);
  if (batch->has_proximity_cm()) {
    round(batch->mutable_proximity_cm()->mutable_value(), kProximityStepExp);
  }
  if (batch->has_pressure_hpa()) {
    round(batch->mutable_pressure_hpa()->mutable_value(), kPressureStepExp);
  }
  if (batch->has_attitude_deg()) {
    auto* a = batch->mutable_attitude_deg();
    round(a->mutable_yaw_deg(), kAttitudeStepExp);
    round(a->mutable_pitch_deg(), kAttitudeStepExp);
    round(a->mutable_roll_deg(), kAttitudeStepExp);
  }
}

std::string PackBatch(const v1::SensorBatch& batch) {
  // Every field but the series, as protobuf. Fields added later to
  // SensorBatch or its series must be carried here or in the series' bits
  // (batch_pack_test fails on a field it does not know).
  v1::SensorBatch rest;
  rest.set_sequence(batch.sequence());
  rest.set_t0_ns(batch.t0_ns());
  *rest.mutable_gnss() = batch.gnss();
  *rest.mutable_nmea() = batch.nmea();
  *rest.mutable_doors() = batch.doors();
  rest.set_end_of_walk(batch.end_of_walk());
  *rest.mutable_anchors() = batch.anchors();
  *rest.mutable_wifi() = batch.wifi();
  // Unknown fields (a newer client's), of the batch and of its series: the
  // series keep theirs in `rest`, beside nothing else.
  auto unknown = [](const google::protobuf::Message& from, google::protobuf::Message* to) {
    to->GetReflection()->MutableUnknownFields(to)->MergeFrom(
        from.GetReflection()->GetUnknownFields(from));
  };
  unknown(batch, &rest);
  auto series_unknown = [&](bool has, const google::protobuf::Message& from, auto mutable_to) {
    if (has && !from.GetReflection()->GetUnknownFields(from).empty()) unknown(from, mutable_to());
  };
  series_unknown(batch.has_accel_mps2(), batch.accel_mps2(),
                 [&] { return rest.mutable_accel_mps2(); });
  series_unknown(batch.has_gyro_radps(), batch.gyro_radps(),
                 [&] { return rest.mutable_gyro_radps(); });
  series_unknown(batch.has_mag_ut(), batch.mag_ut(), [&] { return rest.mutable_mag_ut(); });
  series_unknown(batch.has_mag_uncalibrated_ut(), batch.mag_uncalibrated_ut(),
                 [&] { return rest.mutable_mag_uncalibrated_ut(); });
  series_unknown(batch.has_light_lux(), batch.light_lux(),
                 [&] { return rest.mutable_light_lux(); });
  series_unknown(batch.has_proximity_cm(), batch.proximity_cm(),
                 [&] { return rest.mutable_proximity_cm(); });
  series_unknown(batch.has_pressure_hpa(), batch.pressure_hpa(),
                 [&] { return rest.mutable_pressure_hpa(); });
  series_unknown(batch.has_attitude_deg(), batch.attitude_deg(),
                 [&] { return rest.mutable_attitude_deg(); });
  const size_t rest_size = rest.ByteSizeLong();

  std::string out;
  out.reserve(rest_size + 1024);
  out.push_back(kPackedBatchMark);
  out.push_back(static_cast<char>(kPackedBatchVersion));
  uint8_t varint[10];
  const uint8_t* end = google::protobuf::io::CodedOutputStream::WriteVarint64ToArray(
      static_cast<uint64_t>(rest_size), varint);
  out.append(reinterpret_cast<const char*>(varint), static_cast<size_t>(end - varint));
  const size_t at = out.size();
  out.resize(at + rest_size);
  rest.SerializeWithCachedSizesToArray(reinterpret_cast<uint8_t*>(out.data() + at));

  BitWriter w(&out);
  Columns c;
  auto present = [&](bool has) {
    w.Put(has ? 1 : 0, 1);
    return has;
  };
  if (present(batch.has_accel_mps2())) PutVector3(w, batch.accel_mps2(), kAccelStepExp, c);
  if (present(batch.has_gyro_radps())) PutVector3(w, batch.gyro_radps(), kGyroStepExp, c);
  if (present(batch.has_mag_ut())) PutMagnetic(w, batch.mag_ut(), nullptr, c);
  if (present(batch.has_mag_uncalibrated_ut())) {
    PutMagnetic(w, batch.mag_uncalibrated_ut(), &batch.mag_ut(), c);
  }
  if (present(batch.has_light_lux())) PutScalar(w, batch.light_lux(), kLightStepExp, c);
  if (present(batch.has_proximity_cm())) PutScalar(w, batch.proximity_cm(), kProximityStepExp, c);
  if (present(batch.has_pressure_hpa())) PutScalar(w, batch.pressure_hpa(), kPressureStepExp, c);
  if (present(batch.has_attitude_deg())) PutAttitude(w, batch.attitude_deg(), c);
  w.Finish();
  return out;
}

core::Status UnpackBatch(std::string_view bytes, v1::SensorBatch* out) {
  out->Clear();
  if (!IsPackedBatch(bytes)) {
    if (!out->ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
      return core::Status(core::StatusCode::kDataLoss, "stored batch does not parse");
    }
    return core::Status::Ok();
  }
  if (bytes.size() < 2) return Corrupt("no version");
  if (static_cast<int>(static_cast<uint8_t>(bytes[1])) != kPackedBatchVersion) {
    return Corrupt("version " + std::to_string(static_cast<uint8_t>(bytes[1])) +
                   " is not known (this server reads " + std::to_string(kPackedBatchVersion) + ")");
  }
  google::protobuf::io::CodedInputStream in(reinterpret_cast<const uint8_t*>(bytes.data()) + 2,
                                            static_cast<int>(bytes.size() - 2));
  uint64_t rest_size = 0;
  if (!in.ReadVarint64(&rest_size) || rest_size > bytes.size()) return Corrupt("truncated");
  const size_t at = 2 + static_cast<size_t>(in.CurrentPosition());
  if (at + rest_size > bytes.size()) return Corrupt("truncated");
  if (!out->ParseFromArray(bytes.data() + at, static_cast<int>(rest_size))) {
    return Corrupt("its fields do not parse");
  }
  BitReader r(bytes.substr(at + static_cast<size_t>(rest_size)));
  Columns c;
  uint64_t has = 0;
  auto present = [&] { return r.Get(1, &has) && has == 1; };
  bool ok = true;
  if (present()) ok = ok && GetVector3(r, out->mutable_accel_mps2(), c);
  if (ok && present()) ok = GetVector3(r, out->mutable_gyro_radps(), c);
  if (ok && present()) ok = GetMagnetic(r, out->mutable_mag_ut(), nullptr, c);
  if (ok && present()) ok = GetMagnetic(r, out->mutable_mag_uncalibrated_ut(), &out->mag_ut(), c);
  if (ok && present()) ok = GetScalar(r, out->mutable_light_lux(), c);
  if (ok && present()) ok = GetScalar(r, out->mutable_proximity_cm(), c);
  if (ok && present()) ok = GetScalar(r, out->mutable_pressure_hpa(), c);
  if (ok && present()) ok = GetAttitude(r, out->mutable_attitude_deg(), c);
  if (!ok || !r.ok()) return Corrupt("its sample series are truncated or corrupt");
  return core::Status::Ok();
}

}  // namespace seamnav::wire
