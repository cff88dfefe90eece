// A binary archive for the navigation state (snapshots of a session, so it can
// be rebuilt elsewhere without replaying the whole walk). Pure C++ + Eigen.
//
// A class lists its members once, in a member template used both to save and
// to load (the pattern of cereal and boost.serialization):
//
//   template <class Ar>
//   void VisitState(Ar& ar) {
//     ar.Section("pdr.DeadReckoning");
//     ar(east_m_, north_m_, distance_m_, step_count_, rejected_count_);
//   }
//
// StateWriter::operator() writes its arguments, StateReader::operator() reads
// them back in the same order; `Ar::kLoading` tells a visit that must rebuild
// something (a pointer, a derived cache) which side it is on.
//
// Encoding: integers and enums at their own width, little-endian; float and
// double as their IEEE bits (bit-exact, NaN payloads included); bool as one
// byte 0/1; strings, vectors and deques as a uint64 length and the elements;
// std::optional as a presence byte and the value; std::array, std::pair and
// fixed-size Eigen matrices as their elements; dynamic Eigen matrices as rows,
// cols (uint64) and the coefficients in storage order; Eigen quaternions as
// (x, y, z, w); std::mersenne_twister_engine (std::mt19937...) as its text
// form (operator<< / >>); std::unordered_map with its bucket count and its
// elements in iteration order, rebuilt so that it iterates in the same order
// (see ReadUnorderedMap); core::Status as code and message; a class through
// its VisitState. Section() writes a 32-bit tag of its name: a reader that
// meets another tag stops there (a corrupt snapshot, or one written by
// another build whose member lists differ).
//
// The format is this build's: it carries no field names, so a snapshot is
// read only by a build with the same member lists (Navigator::SaveState adds
// a format version and a fingerprint of the options).
//
// Reading never throws and never trusts a length: every length is checked
// against the bytes left before anything is allocated, the first error sticks
// (later reads leave their values unchanged) and comes back from status() /
// Finish() as DATA_LOSS ("snapshot: truncated at byte 812 of 900 (reading 8
// bytes) in pdr.GyroHeading"). Visits check invariants a corrupt snapshot
// could break (ring indices within their buffers...) with Check(), so a
// snapshot that loads is safe to run on.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <deque>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/status.h"

namespace seamnav::core {

// FNV-1a, 64 bits: the options fingerprint and the section tags.
inline uint64_t Fnv1a64(std::string_view bytes, uint64_t h = 0xcbf29ce484222325ULL) {
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

namespace state_archive_internal {

template <class T, class Ar>
concept Visitable = requires(T& t, Ar& ar) {
  t.VisitState(ar);
};

template <class T>
struct IsStdVector : std::false_type {};
template <class T, class A>
struct IsStdVector<std::vector<T, A>> : std::true_type {};
template <class T>
struct IsStdDeque : std::false_type {};
template <class T, class A>
struct IsStdDeque<std::deque<T, A>> : std::true_type {};

template <class T>
inline constexpr bool kScalar = (std::is_arithmetic_v<T> ||
                                 std::is_enum_v<T>)&&!std::is_same_v<T, bool>;

// The fewest bytes one element can take: bounds a length against the bytes
// left before anything is allocated.
template <class T>
constexpr size_t MinEncodedSize() {
  if constexpr (kScalar<T>) {
    return sizeof(T);
  } else if constexpr (std::is_base_of_v<Eigen::PlainObjectBase<T>, T>) {
    if constexpr (T::SizeAtCompileTime != Eigen::Dynamic) {
      return static_cast<size_t>(T::SizeAtCompileTime) * sizeof(typename T::Scalar);
    } else {
      return 2 * sizeof(uint64_t);
    }
  } else if constexpr (std::is_same_v<T, std::string> || IsStdVector<T>::value ||
                       IsStdDeque<T>::value) {
    return sizeof(uint64_t);
  } else {
    return 1;
  }
}

// Bulk copies for vectors of plain numbers on little-endian machines.
template <class T>
inline constexpr bool kBulk = kScalar<T>&& std::endian::native == std::endian::little;

}  // namespace state_archive_internal

class StateWriter {
 public:
  static constexpr bool kLoading = false;

  template <class... T>
  void operator()(const T&... values) {
    (Write(values), ...);
  }
  void Section(std::string_view name) { WriteScalar(static_cast<uint32_t>(Fnv1a64(name))); }
  // Invariants are the reader's business.
  bool Check(bool, std::string_view) { return true; }
  bool ok() const { return true; }

  size_t size() const { return out_.size(); }
  const std::string& bytes() const { return out_; }
  std::string Take() { return std::move(out_); }
  void WriteRaw(const void* data, size_t n) { out_.append(static_cast<const char*>(data), n); }

 private:
  template <class T>
  void WriteScalar(T v) {
    static_assert(state_archive_internal::kScalar<T>);
    if constexpr (std::is_enum_v<T>) {
      WriteScalar(static_cast<std::underlying_type_t<T>>(v));
    } else if constexpr (std::is_floating_point_v<T>) {
      static_assert(sizeof(T) == 4 || sizeof(T) == 8, "float and double only");
      using U = std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>;
      WriteScalar(std::bit_cast<U>(v));
    } else {
      using U = std::make_unsigned_t<T>;
      U u = static_cast<U>(v);
      char b[sizeof(T)];
      for (size_t i = 0; i < sizeof(T); ++i) {
        b[i] = static_cast<char>(u & 0xff);
        if constexpr (sizeof(T) > 1) u = static_cast<U>(u >> 8);
      }
      out_.append(b, sizeof(T));
    }
  }
  void WriteLength(size_t n) { WriteScalar(static_cast<uint64_t>(n)); }

  template <class T>
  void Write(const T& v) {
    using namespace state_archive_internal;
    if constexpr (std::is_same_v<T, bool>) {
      WriteScalar(static_cast<uint8_t>(v ? 1 : 0));
    } else if constexpr (kScalar<T>) {
      WriteScalar(v);
    } else if constexpr (Visitable<T, StateWriter>) {
      // One visit for both directions: it takes the object by reference and
      // only reads it when the archive is a writer.
      const_cast<T&>(v).VisitState(*this);
    } else {
      WriteOther(v);
    }
  }

  void WriteOther(const std::string& s) {
    WriteLength(s.size());
    out_.append(s);
  }
  void WriteOther(const Status& s) {
    WriteScalar(static_cast<int32_t>(s.code()));
    WriteOther(s.message());
  }
  template <class T>
  void WriteOther(const std::optional<T>& o) {
    Write(o.has_value());
    if (o) Write(*o);
  }
  template <class T, class A>
  void WriteOther(const std::vector<T, A>& v) {
    WriteLength(v.size());
    if constexpr (state_archive_internal::kBulk<T>) {
      WriteRaw(v.data(), v.size() * sizeof(T));
    } else {
      for (const auto& x : v) Write(static_cast<const T&>(x));
    }
  }
  template <class T, class A>
  void WriteOther(const std::deque<T, A>& v) {
    WriteLength(v.size());
    for (const auto& x : v) Write(x);
  }
  template <class T, size_t N>
  void WriteOther(const std::array<T, N>& a) {
    if constexpr (state_archive_internal::kBulk<T>) {
      WriteRaw(a.data(), N * sizeof(T));
    } else {
      for (const auto& x : a) Write(x);
    }
  }
  template <class A, class B>
  void WriteOther(const std::pair<A, B>& p) {
    Write(p.first);
    Write(p.second);
  }
  template <class S, int R, int C, int O, int MR, int MC>
  void WriteOther(const Eigen::Matrix<S, R, C, O, MR, MC>& m) {
    if constexpr (R == Eigen::Dynamic || C == Eigen::Dynamic) {
      WriteLength(static_cast<size_t>(m.rows()));
      WriteLength(static_cast<size_t>(m.cols()));
    }
    for (Eigen::Index i = 0; i < m.size(); ++i) Write(m.data()[i]);
  }
  template <class S, int O>
  void WriteOther(const Eigen::Quaternion<S, O>& q) {
    WriteOther(q.coeffs().eval());
  }
  template <class U, size_t W, size_t N, size_t M, size_t R, U A, size_t Us, U D, size_t S, U B,
            size_t T, U C, size_t L, U F>
  void WriteOther(
      const std::mersenne_twister_engine<U, W, N, M, R, A, Us, D, S, B, T, C, L, F>& e) {
    std::ostringstream os;
    os << e;
    WriteOther(os.str());
  }
  template <class K, class V, class H, class E, class A>
  void WriteOther(const std::unordered_map<K, V, H, E, A>& m) {
    WriteLength(m.bucket_count());
    WriteLength(m.size());
    for (const auto& [k, v] : m) {
      Write(k);
      Write(v);
    }
  }

  std::string out_;
};

class StateReader {
 public:
  static constexpr bool kLoading = true;

  // Reads `in` in place: it must outlive the reader.
  explicit StateReader(std::string_view in) : in_(in) {}
  explicit StateReader(std::string&&) = delete;  // a temporary would dangle

  template <class... T>
  void operator()(T&... values) {
    (Read(values), ...);
  }
  void Section(std::string_view name) {
    section_ = name;
    uint32_t tag = 0;
    const size_t at = pos_;
    ReadScalar(tag);
    if (ok() && tag != static_cast<uint32_t>(Fnv1a64(name))) {
      pos_ = at;
      Fail("section " + std::string(name) +
           " not found (a corrupt snapshot, or one written by another build)");
    }
  }
  // A loaded value that breaks an invariant of its class: DATA_LOSS naming it.
  bool Check(bool condition, std::string_view what) {
    if (!condition && ok()) Fail("inconsistent state: " + std::string(what));
    return condition && ok();
  }
  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  // OK once every byte was read; else the first error, or DATA_LOSS for
  // trailing bytes.
  Status Finish() {
    if (ok() && pos_ != in_.size()) {
      Fail(std::to_string(in_.size() - pos_) + " unread bytes at the end");
    }
    return status_;
  }
  size_t position() const { return pos_; }
  size_t remaining() const { return in_.size() - pos_; }
  // n raw bytes, or nullptr (and a DATA_LOSS) when fewer are left.
  const char* ReadRaw(size_t n) {
    if (!ok()) return nullptr;
    if (n > remaining()) {
      Fail("truncated (reading " + std::to_string(n) + " bytes, " + std::to_string(remaining()) +
           " left)");
      return nullptr;
    }
    const char* p = in_.data() + pos_;
    pos_ += n;
    return p;
  }
  // A snapshot that is sound but cannot be loaded here (another map, other
  // options): the caller's status, kept if it is the first error.
  void Refuse(Status status) {
    if (ok()) status_ = std::move(status);
  }
  void Fail(const std::string& what) {
    if (!ok()) return;
    std::string msg = "snapshot: " + what + " at byte " + std::to_string(pos_) + " of " +
                      std::to_string(in_.size());
    if (!section_.empty()) msg += " in " + std::string(section_);
    status_ = Status(StatusCode::kDataLoss, std::move(msg));
  }

 private:
  template <class T>
  void ReadScalar(T& v) {
    static_assert(state_archive_internal::kScalar<T>);
    if constexpr (std::is_enum_v<T>) {
      std::underlying_type_t<T> u{};
      ReadScalar(u);
      if (ok()) v = static_cast<T>(u);
    } else if constexpr (std::is_floating_point_v<T>) {
      using U = std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>;
      U u = 0;
      ReadScalar(u);
      if (ok()) v = std::bit_cast<T>(u);
    } else {
      const char* p = ReadRaw(sizeof(T));
      if (p == nullptr) return;
      using U = std::make_unsigned_t<T>;
      U u = 0;
      for (size_t i = sizeof(T); i-- > 0;) {
        if constexpr (sizeof(T) > 1) u = static_cast<U>(u << 8);
        u = static_cast<U>(u | static_cast<unsigned char>(p[i]));
      }
      v = static_cast<T>(u);
    }
  }
  // A length of elements of at least min_size bytes each, checked against
  // the bytes left.
  bool ReadLength(size_t& n, size_t min_size) {
    uint64_t len = 0;
    ReadScalar(len);
    if (!ok()) return false;
    if (len > remaining() / (min_size == 0 ? 1 : min_size)) {
      pos_ -= sizeof(uint64_t);
      Fail("length " + std::to_string(len) + " exceeds the bytes left (" +
           std::to_string(remaining() - sizeof(uint64_t)) + ")");
      return false;
    }
    n = static_cast<size_t>(len);
    return true;
  }

  template <class T>
  void Read(T& v) {
    using namespace state_archive_internal;
    if constexpr (std::is_same_v<T, bool>) {
      uint8_t b = 0;
      ReadScalar(b);
      if (!ok()) return;
      if (b > 1) {
        pos_ -= 1;
        Fail("bool byte " + std::to_string(b));
        return;
      }
      v = b == 1;
    } else if constexpr (kScalar<T>) {
      ReadScalar(v);
    } else if constexpr (Visitable<T, StateReader>) {
      if (ok()) v.VisitState(*this);
    } else {
      ReadOther(v);
    }
  }

  void ReadOther(std::string& s) {
    size_t n = 0;
    if (!ReadLength(n, 1)) return;
    const char* p = ReadRaw(n);
    if (p != nullptr) s.assign(p, n);
  }
  void ReadOther(Status& s) {
    int32_t code = 0;
    std::string message;
    ReadScalar(code);
    ReadOther(message);
    if (!ok()) return;
    if (code < 0 || code > static_cast<int32_t>(StatusCode::kInternal)) {
      Fail("status code " + std::to_string(code));
      return;
    }
    s = code == 0 ? Status::Ok() : Status(static_cast<StatusCode>(code), std::move(message));
  }
  template <class T>
  void ReadOther(std::optional<T>& o) {
    bool has = false;
    Read(has);
    if (!ok()) return;
    if (!has) {
      o.reset();
      return;
    }
    T value{};
    if (o) value = *o;  // a visit may keep what it does not read (a pointer)
    Read(value);
    if (ok()) o = std::move(value);
  }
  template <class T, class A>
  void ReadOther(std::vector<T, A>& v) {
    using namespace state_archive_internal;
    size_t n = 0;
    if (!ReadLength(n, MinEncodedSize<T>())) return;
    if constexpr (kBulk<T>) {
      const char* p = ReadRaw(n * sizeof(T));
      if (p == nullptr) return;
      v.resize(n);
      if (n > 0) std::memcpy(v.data(), p, n * sizeof(T));
    } else {
      std::vector<T, A> out;
      out.reserve(n);
      for (size_t i = 0; i < n && ok(); ++i) {
        T x{};
        Read(x);
        out.push_back(std::move(x));
      }
      if (ok()) v = std::move(out);
    }
  }
  template <class T, class A>
  void ReadOther(std::deque<T, A>& d) {
    size_t n = 0;
    if (!ReadLength(n, state_archive_internal::MinEncodedSize<T>())) return;
    std::deque<T, A> out;
    for (size_t i = 0; i < n && ok(); ++i) {
      T x{};
      Read(x);
      out.push_back(std::move(x));
    }
    if (ok()) d = std::move(out);
  }
  template <class T, size_t N>
  void ReadOther(std::array<T, N>& a) {
    if constexpr (state_archive_internal::kBulk<T>) {
      const char* p = ReadRaw(N * sizeof(T));
      if (p != nullptr && N > 0) std::memcpy(a.data(), p, N * sizeof(T));
    } else {
      for (auto& x : a) Read(x);
    }
  }
  template <class A, class B>
  void ReadOther(std::pair<A, B>& p) {
    Read(p.first);
    Read(p.second);
  }
  template <class S, int R, int C, int O, int MR, int MC>
  void ReadOther(Eigen::Matrix<S, R, C, O, MR, MC>& m) {
    Eigen::Index rows = R, cols = C;
    if constexpr (R == Eigen::Dynamic || C == Eigen::Dynamic) {
      size_t r = 0, c = 0;
      if (!ReadLength(r, 1) || !ReadLength(c, 1)) return;
      if ((R != Eigen::Dynamic && r != static_cast<size_t>(R)) ||
          (C != Eigen::Dynamic && c != static_cast<size_t>(C)) ||
          (MR != Eigen::Dynamic && r > static_cast<size_t>(MR)) ||
          (MC != Eigen::Dynamic && c > static_cast<size_t>(MC))) {
        Fail("matrix of " + std::to_string(r) + " x " + std::to_string(c));
        return;
      }
      if (c != 0 && r > remaining() / sizeof(S) / c) {
        Fail("matrix of " + std::to_string(r) + " x " + std::to_string(c) +
             " exceeds the bytes left");
        return;
      }
      rows = static_cast<Eigen::Index>(r);
      cols = static_cast<Eigen::Index>(c);
    }
    Eigen::Matrix<S, R, C, O, MR, MC> out(rows, cols);
    for (Eigen::Index i = 0; i < out.size() && ok(); ++i) Read(out.data()[i]);
    if (ok()) m = std::move(out);
  }
  template <class S, int O>
  void ReadOther(Eigen::Quaternion<S, O>& q) {
    Eigen::Matrix<S, 4, 1> c;
    ReadOther(c);
    if (ok()) q.coeffs() = c;
  }
  template <class U, size_t W, size_t N, size_t M, size_t R, U A, size_t Us, U D, size_t S, U B,
            size_t T, U C, size_t L, U F>
  void ReadOther(std::mersenne_twister_engine<U, W, N, M, R, A, Us, D, S, B, T, C, L, F>& e) {
    std::string text;
    ReadOther(text);
    if (!ok()) return;
    std::istringstream is(text);
    std::mersenne_twister_engine<U, W, N, M, R, A, Us, D, S, B, T, C, L, F> out;
    is >> out;
    if (is.fail()) {
      Fail("random engine state does not parse");
      return;
    }
    e = out;
  }
  // libstdc++ keeps an unordered_map's elements in one list, a bucket's
  // elements together; an element inserted into an empty bucket goes to the
  // front of the list, one into a used bucket to the front of that bucket's
  // run. With the original bucket count set first (no rehash while
  // inserting), inserting the saved elements last to first rebuilds the same
  // list, so the map iterates as the saved one did (and rehashes as it would
  // have, the bucket count being the same). state_archive_test checks it.
  template <class K, class V, class H, class E, class A>
  void ReadOther(std::unordered_map<K, V, H, E, A>& m) {
    using namespace state_archive_internal;
    size_t buckets = 0, n = 0;
    if (!ReadLength(buckets, 0) || !ReadLength(n, MinEncodedSize<K>() + MinEncodedSize<V>())) {
      return;
    }
    // A bucket is a pointer: a corrupt count must not allocate more than a
    // few times the snapshot (a map keeps its buckets when elements go).
    if (buckets == 0 || buckets > in_.size() + 64) {
      Fail("bucket count " + std::to_string(buckets) + " for " + std::to_string(n) + " elements");
      return;
    }
    std::vector<std::pair<K, V>> items;
    items.reserve(n);
    for (size_t i = 0; i < n && ok(); ++i) {
      std::pair<K, V> kv{};
      Read(kv.first);
      Read(kv.second);
      items.push_back(std::move(kv));
    }
    if (!ok()) return;
    std::unordered_map<K, V, H, E, A> out;
    if (buckets > 1) out.rehash(buckets);
    for (size_t i = items.size(); i-- > 0;) {
      if (!out.emplace(std::move(items[i])).second) {
        Fail("duplicate key in a map");
        return;
      }
    }
    if (out.bucket_count() != buckets) {
      Fail("bucket count " + std::to_string(buckets) + " cannot be rebuilt");
      return;
    }
    m = std::move(out);
  }

  std::string_view in_;
  size_t pos_ = 0;
  Status status_;
  std::string_view section_;
};

}  // namespace seamnav::core
