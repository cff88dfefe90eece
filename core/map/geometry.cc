#include "core/map/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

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
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const bool j_follows_i = j == i + 1;
      const bool i_follows_j = i == 0 && j == n - 1;
      if (j_follows_i || i_follows_j) {
        // Neighbours share one vertex; they are bad only if one folds back
        // onto the other (a spike, or a collinear triangle).
        const Point2& far_of_i = j_follows_i ? start(i) : end(i);
        const Point2& far_of_j = j_follows_i ? end(j) : start(j);
        if (PointSegmentDistance(far_of_j, start(i), end(i)) <= kGeometryEpsilonM ||
            PointSegmentDistance(far_of_i, start(j), end(j)) <= kGeometryEpsilonM) {
          return EdgePair{i, j};
        }
        continue;
      }
      if (SegmentsIntersect(start(i), end(i), start(j), end(j))) return EdgePair{i, j};
    }
  }
  return std::nullopt;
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
