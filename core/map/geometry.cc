#include "core/map/geometry.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "core/geo/wgs84.h"

namespace seamnav::core::map {
namespace {

double Cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a.east_m - o.east_m) * (b.north_m - o.north_m) -
         (a.north_m - o.north_m) * (b.east_m - o.east_m);
}

double Dist(const Point2& a, const Point2& b) {
  return std::hypot(a.east_m - b.east_m, a.north_m - b.north_m);
}

}  // namespace

std::span<const Point2> OpenRing(std::span<const Point2> ring) {
  if (ring.size() >= 2 && Dist(ring.front(), ring.back()) <= kGeometryEpsilonM) {
    return ring.first(ring.size() - 1);
  }
  return ring;
}

double PointSegmentDistance(const Point2& p, const Point2& a, const Point2& b) {
  const double dx = b.east_m - a.east_m;
  const double dy = b.north_m - a.north_m;
  const double len2 = dx * dx + dy * dy;
  if (len2 <= 0.0) return Dist(p, a);
  double t = ((p.east_m - a.east_m) * dx + (p.north_m - a.north_m) * dy) / len2;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.east_m - (a.east_m + t * dx), p.north_m - (a.north_m + t * dy));
}

bool PointInPolygon(const Point2& p, std::span<const Point2> ring) {
  ring = OpenRing(ring);
  const size_t n = ring.size();
  if (n < 3) return false;
  bool inside = false;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Point2& a = ring[i];
    const Point2& b = ring[j];
    if (PointSegmentDistance(p, a, b) <= kGeometryEpsilonM) return true;
    // Half-open rule on north: an edge counts when it straddles p's northing.
    if ((a.north_m > p.north_m) != (b.north_m > p.north_m)) {
      const double east_at =
          a.east_m + (p.north_m - a.north_m) * (b.east_m - a.east_m) / (b.north_m - a.north_m);
      if (p.east_m < east_at) inside = !inside;
    }
  }
  return inside;
}

double PolygonArea(std::span<const Point2> ring) {
  ring = OpenRing(ring);
  const size_t n = ring.size();
  if (n < 3) return 0.0;
  double twice = 0.0;
  // Relative to the first vertex: exact for rings far from the origin.
  for (size_t i = 1; i + 1 < n; ++i) twice += Cross(ring[0], ring[i], ring[i + 1]);
  return std::abs(twice) / 2.0;
}

Point2 PolygonCentroid(std::span<const Point2> ring) {
  ring = OpenRing(ring);
  const size_t n = ring.size();
  if (n == 0) return {};
  // Triangles fanned from the first vertex, relative to it.
  const Point2& o = ring[0];
  double twice = 0.0, cx = 0.0, cy = 0.0, mx = 0.0, my = 0.0;
  for (size_t i = 0; i < n; ++i) {
    mx += ring[i].east_m - o.east_m;
    my += ring[i].north_m - o.north_m;
  }
  for (size_t i = 1; i + 1 < n; ++i) {
    const double a = Cross(o, ring[i], ring[i + 1]);
    twice += a;
    cx += a * (ring[i].east_m + ring[i + 1].east_m - 2 * o.east_m) / 3.0;
    cy += a * (ring[i].north_m + ring[i + 1].north_m - 2 * o.north_m) / 3.0;
  }
  if (std::abs(twice) < kGeometryEpsilonM * kGeometryEpsilonM) {
    return {o.east_m + mx / static_cast<double>(n), o.north_m + my / static_cast<double>(n)};
  }
  return {o.east_m + cx / twice, o.north_m + cy / twice};
}

double PointPolygonDistance(const Point2& p, std::span<const Point2> ring) {
  ring = OpenRing(ring);
  const size_t n = ring.size();
  if (n == 0) return std::numeric_limits<double>::infinity();
  if (n >= 3 && PointInPolygon(p, ring)) return 0.0;
  double best = std::hypot(p.east_m - ring[0].east_m, p.north_m - ring[0].north_m);
  for (size_t i = 0; i < n && n > 1; ++i) {
    best = std::min(best, PointSegmentDistance(p, ring[i], ring[(i + 1) % n]));
  }
  return best;
}

bool SegmentsIntersect(const Point2& a0, const Point2& a1, const Point2& b0, const Point2& b1) {
  const double d1 = Cross(b0, b1, a0);
  const double d2 = Cross(b0, b1, a1);
  const double d3 = Cross(a0, a1, b0);
  const double d4 = Cross(a0, a1, b1);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) {
    return true;  // proper crossing
  }
  return PointSegmentDistance(a0, b0, b1) <= kGeometryEpsilonM ||
         PointSegmentDistance(a1, b0, b1) <= kGeometryEpsilonM ||
         PointSegmentDistance(b0, a0, a1) <= kGeometryEpsilonM ||
         PointSegmentDistance(b1, a0, a1) <= kGeometryEpsilonM;
}

std::optional<EdgePair> FindSelfIntersection(std::span<const Point2> ring) {
  ring = OpenRing(ring);
  const size_t n = ring.size();
  if (n < 3) return std::nullopt;
  auto start = [&](size_t e) -> const Point2& { return ring[e]; };
  auto end = [&](size_t e) -> const Point2& { return ring[(e + 1) % n]; };
  // Edges i < j are bad if they meet although they are not neighbours, or
  // are neighbours and one folds back onto the other.
  auto bad = [&](size_t i, size_t j) {
    const bool j_follows_i = j == i + 1;
    const bool i_follows_j = i == 0 && j == n - 1;
    if (j_follows_i || i_follows_j) {
      // Neighbours share one vertex; they are bad only if one folds back
      // onto the other (a spike, or a collinear triangle).
      const Point2& far_of_i = j_follows_i ? start(i) : end(i);
      const Point2& far_of_j = j_follows_i ? end(j) : start(j);
      return PointSegmentDistance(far_of_j, start(i), end(i)) <= kGeometryEpsilonM ||
             PointSegmentDistance(far_of_i, start(j), end(j)) <= kGeometryEpsilonM;
    }
    return SegmentsIntersect(start(i), end(i), start(j), end(j));
  };
  // The answer is the first bad pair in (i, j) order, however it is found.
  std::optional<EdgePair> best;
  auto consider = [&](size_t i, size_t j) {
    if (i == j) return;
    if (i > j) std::swap(i, j);
    if (best && (i > best->first || (i == best->first && j >= best->second))) return;
    if (bad(i, j)) best = EdgePair{i, j};
  };

  double min_e = ring[0].east_m, max_e = min_e, min_n = ring[0].north_m, max_n = min_n;
  for (const Point2& p : ring) {
    min_e = std::min(min_e, p.east_m);
    max_e = std::max(max_e, p.east_m);
    min_n = std::min(min_n, p.north_m);
    max_n = std::max(max_n, p.north_m);
  }
  // Cells about twice the mean edge: a ring is a curve, so it crosses
  // O(n) such cells with O(1) edges in each (cells of extent / sqrt(n) would
  // hold O(sqrt(n)) edges each along the curve). Never finer than a
  // millionth of the extent, so cell indices stay small.
  const double extent = std::max(max_e - min_e, max_n - min_n);
  double perimeter = 0.0;
  for (size_t e = 0; e < n; ++e) perimeter += Dist(start(e), end(e));
  const double cell = std::max(2.0 * perimeter / static_cast<double>(n), extent * 1e-6);
  if (n <= 32 || !(cell > kGeometryEpsilonM)) {
    for (size_t i = 0; i < n && !best; ++i) {
      for (size_t j = i + 1; j < n && !best; ++j) consider(i, j);
    }
    return best;
  }
  // Large rings: two edges can only meet where their boxes (grown by the
  // tolerance) overlap, so only edges sharing a cell of a grid over the ring
  // are tested. Edges whose box spans many cells are
  // tested against every edge. About O(n log n) for the rings of real floor
  // plans; never more work than testing every pair.
  constexpr int64_t kMaxCellsPerEdge = 16;
  const int64_t columns = static_cast<int64_t>(std::floor((max_e - min_e) / cell)) + 1;
  auto column_of = [&](double e) {
    return std::clamp<int64_t>(static_cast<int64_t>(std::floor((e - min_e) / cell)), 0,
                               columns - 1);
  };
  const int64_t rows = static_cast<int64_t>(std::floor((max_n - min_n) / cell)) + 1;
  auto row_of = [&](double v) {
    return std::clamp<int64_t>(static_cast<int64_t>(std::floor((v - min_n) / cell)), 0, rows - 1);
  };
  std::vector<std::pair<int64_t, uint32_t>> entries;  // (cell, edge)
  entries.reserve(2 * n);
  std::vector<uint32_t> wide;
  for (size_t e = 0; e < n; ++e) {
    const Point2& a = start(e);
    const Point2& b = end(e);
    const int64_t c0 = column_of(std::min(a.east_m, b.east_m) - kGeometryEpsilonM);
    const int64_t c1 = column_of(std::max(a.east_m, b.east_m) + kGeometryEpsilonM);
    const int64_t r0 = row_of(std::min(a.north_m, b.north_m) - kGeometryEpsilonM);
    const int64_t r1 = row_of(std::max(a.north_m, b.north_m) + kGeometryEpsilonM);
    if ((c1 - c0 + 1) * (r1 - r0 + 1) > kMaxCellsPerEdge) {
      wide.push_back(static_cast<uint32_t>(e));
      continue;
    }
    for (int64_t r = r0; r <= r1; ++r) {
      for (int64_t c = c0; c <= c1; ++c) {
        entries.emplace_back(r * columns + c, static_cast<uint32_t>(e));
      }
    }
  }
  std::sort(entries.begin(), entries.end());
  for (size_t i = 0; i < n; ++i) consider(i, (i + 1) % n);  // neighbours
  for (size_t lo = 0; lo < entries.size();) {
    size_t hi = lo;
    while (hi < entries.size() && entries[hi].first == entries[lo].first) ++hi;
    for (size_t x = lo; x < hi; ++x) {
      for (size_t y = x + 1; y < hi; ++y) consider(entries[x].second, entries[y].second);
    }
    lo = hi;
  }
  for (const uint32_t w : wide) {
    for (size_t e = 0; e < n; ++e) consider(w, e);
  }
  return best;
}

double BearingDeg(const Point2& a, const Point2& b) {
  return geo::Wrap360(geo::RadToDeg(std::atan2(b.east_m - a.east_m, b.north_m - a.north_m)));
}

std::optional<PolylineProjection> ProjectOnPolyline(const Point2& p,
                                                    std::span<const Point2> polyline) {
  if (polyline.size() < 2) return std::nullopt;
  std::optional<PolylineProjection> best;
  for (size_t s = 0; s + 1 < polyline.size(); ++s) {
    const Point2& a = polyline[s];
    const Point2& b = polyline[s + 1];
    const double dx = b.east_m - a.east_m;
    const double dy = b.north_m - a.north_m;
    const double len2 = dx * dx + dy * dy;
    if (len2 <= kGeometryEpsilonM * kGeometryEpsilonM) continue;  // repeated vertex
    double t = ((p.east_m - a.east_m) * dx + (p.north_m - a.north_m) * dy) / len2;
    t = std::clamp(t, 0.0, 1.0);
    const Point2 q{a.east_m + t * dx, a.north_m + t * dy};
    const double d = Dist(p, q);
    if (!best || d < best->distance_m) {
      PolylineProjection r;
      r.segment = s;
      r.point = q;
      r.distance_m = d;
      r.bearing_deg = BearingDeg(a, b);
      // East is x, north is y: the cross product is positive to the LEFT.
      r.signed_offset_m = -Cross(a, b, p) / std::sqrt(len2);
      best = r;
    }
  }
  return best;
}

}  // namespace seamnav::core::map
