// Planar geometry for indoor maps, in a building's local ENU frame (metres,
// x = east, y = north; see core/geo/wgs84.h LocalFrame).
//
// Polygons are rings of vertices in order (either orientation). A ring may
// repeat its first vertex at the end (GeoJSON style); that closing vertex is
// ignored everywhere. All functions are pure and thread-safe.
#pragma once

#include <cstddef>
#include <optional>
#include <span>

namespace seamnav::core::map {

// A point in a building's local frame, metres east / north of its origin.
struct Point2 {
  double east_m = 0.0;
  double north_m = 0.0;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(east_m, north_m);
  }
};

// Distance under which two points, or a point and an edge, count as touching:
// 1 mm, well below any surveyed map's accuracy.
inline constexpr double kGeometryEpsilonM = 1e-3;

// The ring without a repeated closing vertex.
std::span<const Point2> OpenRing(std::span<const Point2> ring);

// True if p lies inside the polygon or on its boundary (within
// kGeometryEpsilonM of an edge). Crossing-number test, O(n).
bool PointInPolygon(const Point2& p, std::span<const Point2> ring);

// Absolute area, m^2 (shoelace).
double PolygonArea(std::span<const Point2> ring);

// Area centroid of the polygon (the mean of its vertices when its area is
// about zero); the origin for an empty ring.
Point2 PolygonCentroid(std::span<const Point2> ring);

// Distance from p to the polygon, m: 0 inside or on its boundary, else to its
// nearest edge (infinity for an empty ring).
double PointPolygonDistance(const Point2& p, std::span<const Point2> ring);

// True if the closed segments a0-a1 and b0-b1 share a point (touching,
// crossing or collinear overlap), with kGeometryEpsilonM tolerance.
bool SegmentsIntersect(const Point2& a0, const Point2& a1, const Point2& b0, const Point2& b1);

// Distance from p to the closed segment a-b, m.
double PointSegmentDistance(const Point2& p, const Point2& a, const Point2& b);

// The first pair of edges (i < j; edge k runs from vertex k to vertex k+1 mod
// n) that intersect although they are not neighbours, or neighbours that fold
// back onto each other. Empty for a simple polygon. Large rings are
// searched through a grid (about O(n log n) for real floor plans).
struct EdgePair {
  size_t first = 0;
  size_t second = 0;
};
std::optional<EdgePair> FindSelfIntersection(std::span<const Point2> ring);

// Nearest point of a polyline (>= 2 vertices) to p.
struct PolylineProjection {
  size_t segment = 0;        // index of the nearest segment (vertex segment -> segment+1)
  Point2 point;              // nearest point on the polyline
  double distance_m = 0.0;   // |p - point|
  double bearing_deg = 0.0;  // direction of that segment, clockwise from north, [0, 360)
  // > 0: p lies to the right of the polyline when walking along bearing_deg;
  // < 0: to the left; 0: on it. (2-D cross product, m^2 / segment length.)
  double signed_offset_m = 0.0;
};
std::optional<PolylineProjection> ProjectOnPolyline(const Point2& p,
                                                    std::span<const Point2> polyline);

// Bearing of the vector from a to b, clockwise from north, degrees in [0, 360).
double BearingDeg(const Point2& a, const Point2& b);

}  // namespace seamnav::core::map
