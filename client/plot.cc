#include "client/plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>

#include "core/geo/wgs84.h"
#include "core/map/geometry.h"
#include "core/numeric.h"

namespace seamnav::client {
namespace {

// The pixels of one value of an image floor plan as rectangles (building
// frame): each row's runs, a run merged with the same run in the rows below.
std::vector<std::vector<core::map::Point2>> RasterRuns(const core::map::OccupancyRaster& r,
                                                       core::map::Occupancy value) {
  struct Open {
    uint32_t u0, u1, v0;
  };
  std::vector<std::vector<core::map::Point2>> out;
  auto close = [&](const Open& o, uint32_t v1) {
    out.push_back({r.ImagePoint(o.u0, o.v0), r.ImagePoint(o.u1, o.v0), r.ImagePoint(o.u1, v1),
                   r.ImagePoint(o.u0, v1)});
  };
  std::vector<Open> open, next;
  for (uint32_t v = 0; v <= r.height; ++v) {
    next.clear();
    size_t k = 0;  // open runs are sorted by u0
    for (uint32_t u = 0; v < r.height && u < r.width;) {
      if (r.At(u, v) != value) {
        ++u;
        continue;
      }
      uint32_t e = u;
      while (e < r.width && r.At(e, v) == value) ++e;
      while (k < open.size() && open[k].u0 < u) close(open[k++], v);
      if (k < open.size() && open[k].u0 == u && open[k].u1 == e) {
        next.push_back(open[k++]);
      } else {
        next.push_back({u, e, v});
      }
      u = e;
    }
    while (k < open.size()) close(open[k++], v);
    open.swap(next);
  }
  return out;
}

using core::detect::Mode;

constexpr double kNsToS = 1e-9;
// A jump between consecutive points further than both of these is a new start.
constexpr double kJumpMinM = 10.0;
constexpr double kJumpMaxSpeedMps = 4.0;
// Track segments across a longer gap in time are not joined.
constexpr int64_t kMaxJoinGapNs = 30'000'000'000;

struct Rgb {
  double r = 0, g = 0, b = 0;
};
Rgb ToRgb(PlotRgb c) { return {c.r / 255.0, c.g / 255.0, c.b / 255.0}; }
// c blended with white: `amount` of c.
Rgb Tint(Rgb c, double amount) {
  return {1 - amount * (1 - c.r), 1 - amount * (1 - c.g), 1 - amount * (1 - c.b)};
}
constexpr Rgb kInk{0.13, 0.13, 0.13};
constexpr Rgb kSubtleInk{0.38, 0.38, 0.38};
constexpr Rgb kRoomFill{0.945, 0.945, 0.93};
constexpr Rgb kLinkFill{0.85, 0.9, 0.97};  // stairs, lifts, escalators
constexpr Rgb kRoomEdge{0.62, 0.62, 0.62};
constexpr Rgb kCorridor{0.93, 0.91, 0.86};
constexpr Rgb kPlanFloor{1.0, 1.0, 1.0};        // a floor plan's walkable outline
constexpr Rgb kPlanObstacle{0.86, 0.86, 0.84};  // shops, pillars, voids
constexpr Rgb kPlanEdge{0.55, 0.55, 0.55};
constexpr Rgb kDoor{0.42, 0.42, 0.42};
constexpr Rgb kRoomNumber{0.52, 0.52, 0.52};
constexpr Rgb kDoorStart{0.0, 0.5, 0.25};

Rgb ModeRgb(Mode m) {
  switch (m) {
    case Mode::kIndoor:
      return ToRgb(kPlotIndoorRgb);
    case Mode::kOutdoor:
      return ToRgb(kPlotOutdoorRgb);
    case Mode::kUnknown:
      break;
  }
  return ToRgb(kPlotUnknownRgb);
}

std::string Metres(double m) { return core::StrFormat(m < 10 ? "%.1f m" : "%.0f m", m); }

std::string Duration(double s) {
  const long total = std::lround(s);
  if (total < 60) return std::to_string(total) + " s";
  return std::to_string(total / 60) + " min " + std::to_string(total % 60) + " s";
}

// A "nice" step (1, 2 or 5 times a power of ten) near range / ticks.
double NiceStep(double range, double ticks) {
  const double raw = std::max(range, 1e-9) / ticks;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * mag;
}

struct Pt {
  double e = 0, n = 0;
};

struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double w() const { return x1 - x0; }
  double h() const { return y1 - y0; }
  bool Overlaps(const Box& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
  bool Within(const Box& o) const { return x0 >= o.x0 && x1 <= o.x1 && y0 >= o.y0 && y1 <= o.y1; }
  bool Contains(double x, double y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

// A bounding box in metres that may be empty.
struct Extent {
  double e0 = std::numeric_limits<double>::infinity(), n0 = e0;
  double e1 = -std::numeric_limits<double>::infinity(), n1 = e1;
  bool empty() const { return e0 > e1; }
  void Add(const Pt& p) {
    e0 = std::min(e0, p.e);
    e1 = std::max(e1, p.e);
    n0 = std::min(n0, p.n);
    n1 = std::max(n1, p.n);
  }
  void Add(const Extent& o) {
    if (o.empty()) return;
    Add(Pt{o.e0, o.n0});
    Add(Pt{o.e1, o.n1});
  }
  bool Intersects(const Extent& o, double margin_m) const {
    return !empty() && !o.empty() && e0 - margin_m <= o.e1 && o.e0 <= e1 + margin_m &&
           n0 - margin_m <= o.n1 && o.n0 <= n1 + margin_m;
  }
};

// A track row in the plot frame.
struct Row {
  int64_t t_ns = 0;
  std::optional<Pt> p;
  int floor = 0;
  bool floor_known = false;
  Mode mode = Mode::kUnknown;
};

// The parts of the map drawn, in the plot frame.
struct RoomShape {
  std::vector<Pt> ring;
  std::string number;
  bool link = false;  // stairs, a lift or an escalator (core::map::RoomUse)
};
struct DoorShape {
  Pt p;
  std::string text;
  int level = 0;
  bool label = false;  // not a room door: entrances and the like
};
struct Scene {
  // The drawn level's floor plans: walkable outlines, then obstacles on top.
  std::vector<std::vector<Pt>> plan_outlines;
  std::vector<std::vector<Pt>> plan_obstacles;
  // Image floor plans: rectangles of pixel runs, filled without edges.
  std::vector<std::vector<Pt>> raster_floor, raster_blocked;
  std::vector<RoomShape> rooms;
  std::vector<std::vector<Pt>> corridors;
  std::vector<DoorShape> doors;      // of the drawn level
  std::vector<DoorShape> all_doors;  // every level: door starts
  std::string level_name;
  Extent extent;
};

// A building's local metres in the plot frame.
class BuildingToPlot {
 public:
  BuildingToPlot(const core::map::Building& b, const core::geo::LocalFrame& plot)
      : same_(b.origin.lat_deg == plot.origin().lat_deg &&
              b.origin.lon_deg == plot.origin().lon_deg && b.origin.alt_m == plot.origin().alt_m),
        building_(b.origin),
        plot_(plot) {}
  Pt operator()(const core::map::Point2& p) const {
    if (same_) return {p.east_m, p.north_m};
    const auto g = building_.ToGeodetic({p.east_m, p.north_m, 0.0});
    const auto enu = plot_.ToEnu(g);
    return {enu.east_m, enu.north_m};
  }

 private:
  bool same_;
  core::geo::LocalFrame building_;
  const core::geo::LocalFrame& plot_;
};

bool HasLetter(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](unsigned char c) { return std::isalpha(c); });
}

Scene BuildScene(const core::map::Map* map, const core::map::Building* only, int level,
                 const core::geo::LocalFrame& frame, const Extent& data) {
  Scene scene;
  if (map == nullptr) return scene;
  constexpr double kNearM = 30.0;  // buildings this close to the walk are drawn
  for (const auto& b : map->buildings) {
    if (only != nullptr && &b != only) continue;
    const BuildingToPlot to_plot(b, frame);
    Scene part;
    auto ring_to_plot = [&](const std::vector<core::map::Point2>& ring) {
      std::vector<Pt> out;
      out.reserve(ring.size());
      for (const auto& v : core::map::OpenRing(ring)) out.push_back(to_plot(v));
      return out;
    };
    // A floor plan may be a whole mall: the view takes in its part around
    // the walk (the walk's box grown by half its size, at least 20 m), so
    // a short walk is not lost in it; the rest is drawn, clipped.
    Extent plan_extent;
    for (const auto& plan : b.floor_plans) {
      if (plan.level != level) continue;
      for (const auto& ring : plan.outlines) {
        part.plan_outlines.push_back(ring_to_plot(ring));
        for (const auto& q : part.plan_outlines.back()) plan_extent.Add(q);
      }
      for (const auto& ring : plan.obstacles) part.plan_obstacles.push_back(ring_to_plot(ring));
      if (plan.raster) {
        // An image plan: its floor as outlines, what blocks as obstacles,
        // each as rectangles of pixel runs.
        for (const auto& ring : RasterRuns(*plan.raster, core::map::Occupancy::kWalkable)) {
          part.raster_floor.push_back(ring_to_plot(ring));
          for (const auto& q : part.raster_floor.back()) plan_extent.Add(q);
        }
        for (const auto& ring : RasterRuns(*plan.raster, core::map::Occupancy::kBlocked)) {
          part.raster_blocked.push_back(ring_to_plot(ring));
        }
      }
    }
    if (!plan_extent.empty() && !data.empty()) {
      const double grow = std::max(20.0, 0.5 * std::max(data.e1 - data.e0, data.n1 - data.n0));
      Extent around;
      around.e0 = std::max(plan_extent.e0, data.e0 - grow);
      around.e1 = std::min(plan_extent.e1, data.e1 + grow);
      around.n0 = std::max(plan_extent.n0, data.n0 - grow);
      around.n1 = std::min(plan_extent.n1, data.n1 + grow);
      part.extent.Add(around);
    } else {
      part.extent.Add(plan_extent);
    }
    for (const auto& r : b.rooms) {
      if (r.level != level) continue;
      RoomShape shape{{}, r.number, r.use != core::map::RoomUse::kRoom};
      for (const auto& v : core::map::OpenRing(r.polygon)) {
        shape.ring.push_back(to_plot(v));
        part.extent.Add(shape.ring.back());
      }
      part.rooms.push_back(std::move(shape));
    }
    for (const auto& c : b.corridors) {
      if (c.level != level) continue;
      std::vector<Pt> line;
      for (const auto& v : c.polyline) {
        line.push_back(to_plot(v));
        part.extent.Add(line.back());
      }
      part.corridors.push_back(std::move(line));
    }
    for (const auto& d : b.doors) {
      DoorShape shape{to_plot(d.position), d.text, d.level, false};
      if (d.level == level) {
        const bool room_door = std::any_of(b.rooms.begin(), b.rooms.end(), [&](const auto& r) {
          return r.level == level && r.number == d.text;
        });
        shape.label = !room_door && HasLetter(d.text);
        part.doors.push_back(shape);
        part.extent.Add(shape.p);
      }
      part.all_doors.push_back(shape);
    }
    // Door starts may be anywhere in the map; drawing only near the walk.
    scene.all_doors.insert(scene.all_doors.end(), part.all_doors.begin(), part.all_doors.end());
    if (only == nullptr && !part.extent.Intersects(data, kNearM)) continue;
    if (scene.level_name.empty()) {
      if (const auto* l = core::map::IndoorMap::FindLevel(b, level)) scene.level_name = l->name;
    }
    scene.extent.Add(part.extent);
    for (auto& r : part.plan_outlines) scene.plan_outlines.push_back(std::move(r));
    for (auto& r : part.plan_obstacles) scene.plan_obstacles.push_back(std::move(r));
    for (auto& r : part.raster_floor) scene.raster_floor.push_back(std::move(r));
    for (auto& r : part.raster_blocked) scene.raster_blocked.push_back(std::move(r));
    for (auto& r : part.rooms) scene.rooms.push_back(std::move(r));
    for (auto& c : part.corridors) scene.corridors.push_back(std::move(c));
    for (auto& d : part.doors) scene.doors.push_back(std::move(d));
  }
  return scene;
}

double Dist(const Pt& a, const Pt& b) { return std::hypot(a.e - b.e, a.n - b.n); }

// ----------------------------------------------------------------- drawing

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

// Places labels where they overlap nothing placed before and cover as little
// of the track and truth as possible.
class LabelPlacer {
 public:
  LabelPlacer(Box area, std::vector<std::pair<double, double>> obstacles)
      : area_(area), obstacles_(std::move(obstacles)) {}
  void Take(const Box& b) { taken_.push_back(b); }
  // The box of a w x h label near the symbol at (x, y) of radius r, and
  // whether it sits far enough to need a leader line. nullopt: no free spot.
  std::optional<std::pair<Box, bool>> Place(double x, double y, double r, double w, double h) {
    std::optional<std::pair<Box, bool>> best;
    double best_cost = std::numeric_limits<double>::infinity();
    for (int ring = 0; ring < 3; ++ring) {
      const double g = r + 3.0 + ring * (h * 1.4);
      const double dx = g * 0.72, dy = g * 0.72;
      const Box candidates[] = {
          {x + g, y - h / 2, x + g + w, y + h / 2},  // right
          {x - g - w, y - h / 2, x - g, y + h / 2},  // left
          {x + dx, y - dy - h, x + dx + w, y - dy},  // upper right
          {x + dx, y + dy, x + dx + w, y + dy + h},  // lower right
          {x - dx - w, y - dy - h, x - dx, y - dy},  // upper left
          {x - dx - w, y + dy, x - dx, y + dy + h},  // lower left
          {x - w / 2, y - g - h, x + w / 2, y - g},  // above
          {x - w / 2, y + g, x + w / 2, y + g + h},  // below
      };
      for (const Box& c : candidates) {
        if (!c.Within(area_)) continue;
        if (std::any_of(taken_.begin(), taken_.end(),
                        [&](const Box& t) { return t.Overlaps(c); })) {
          continue;
        }
        double cost = ring * 6.0;
        for (const auto& [ox, oy] : obstacles_) cost += c.Contains(ox, oy) ? 1.0 : 0.0;
        if (cost < best_cost) {
          best_cost = cost;
          best = std::make_pair(c, ring > 0);
        }
      }
      if (best && best_cost <= ring * 6.0) break;  // a clean spot on this ring
    }
    if (best) Take(best->first);
    return best;
  }

 private:
  Box area_;
  std::vector<std::pair<double, double>> obstacles_;
  std::vector<Box> taken_;
};

class Painter {
 public:
  Painter(cairo_t* cr, double scale) : cr_(cr), s_(scale) {}
  cairo_t* cr() const { return cr_; }
  double s() const { return s_; }

  void Colour(Rgb c, double alpha = 1.0) { cairo_set_source_rgba(cr_, c.r, c.g, c.b, alpha); }
  void Font(double size_px, bool bold = false, bool italic = false) {
    cairo_select_font_face(cr_, "sans-serif",
                           italic ? CAIRO_FONT_SLANT_ITALIC : CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr_, size_px);
    font_px_ = size_px;
  }
  double TextWidth(const std::string& text) {
    cairo_text_extents_t ext;
    cairo_text_extents(cr_, text.c_str(), &ext);
    return ext.x_advance;
  }
  // The label box height of the current font.
  double LineHeight() const { return font_px_ * 1.2; }
  // Text with its baseline at y, starting at x (align 0), centred (0.5) or
  // ending there (1).
  void Text(const std::string& text, double x, double y, Rgb c, double align = 0.0) {
    Colour(c);
    cairo_move_to(cr_, x - align * TextWidth(text), y);
    cairo_show_text(cr_, text.c_str());
  }
  // Text with a white halo, readable over lines.
  void HaloText(const std::string& text, double x, double y, Rgb c, double align = 0.0) {
    cairo_new_path(cr_);
    cairo_move_to(cr_, x - align * TextWidth(text), y);
    cairo_text_path(cr_, text.c_str());
    cairo_set_source_rgba(cr_, 1, 1, 1, 0.9);
    cairo_set_line_width(cr_, 3.0 * s_);
    cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
    cairo_stroke_preserve(cr_);
    Colour(c);
    cairo_fill(cr_);
  }
  // Text in a label box (from LabelPlacer), vertically centred.
  void BoxText(const std::string& text, const Box& b, Rgb c) {
    HaloText(text, b.x0, b.y0 + b.h() / 2 + font_px_ * 0.36, c);
  }
  // Shrinks the current font until the text fits max_width.
  void FitFont(const std::string& text, double max_width, bool bold) {
    for (int i = 0; i < 20 && TextWidth(text) > max_width; ++i) Font(font_px_ * 0.94, bold);
  }
  void Rect(const Box& b) { cairo_rectangle(cr_, b.x0, b.y0, b.w(), b.h()); }
  void Line(double x0, double y0, double x1, double y1, Rgb c, double width, double alpha = 1) {
    cairo_move_to(cr_, x0, y0);
    cairo_line_to(cr_, x1, y1);
    Colour(c, alpha);
    cairo_set_line_width(cr_, width);
    cairo_stroke(cr_);
  }

  // Symbols, centred at (x, y), radius r.
  void Circle(double x, double y, double r, Rgb fill, Rgb edge) {
    cairo_new_sub_path(cr_);
    cairo_arc(cr_, x, y, r, 0, 2 * core::geo::kPi);
    FillAndEdge(fill, edge);
  }
  void Square(double x, double y, double r, Rgb fill, Rgb edge) {
    cairo_rectangle(cr_, x - r, y - r, 2 * r, 2 * r);
    FillAndEdge(fill, edge);
  }
  void Diamond(double x, double y, double r, Rgb fill, Rgb edge) {
    cairo_move_to(cr_, x, y - r * 1.25);
    cairo_line_to(cr_, x + r * 1.25, y);
    cairo_line_to(cr_, x, y + r * 1.25);
    cairo_line_to(cr_, x - r * 1.25, y);
    cairo_close_path(cr_);
    FillAndEdge(fill, edge);
  }

 private:
  void FillAndEdge(Rgb fill, Rgb edge) {
    Colour(fill);
    cairo_fill_preserve(cr_);
    Colour(edge);
    cairo_set_line_width(cr_, 1.3 * s_);
    cairo_stroke(cr_);
  }
  cairo_t* cr_;
  double s_;
  double font_px_ = 12;
};

enum class MarkKind { kStart, kDoorStart, kEnd, kSwitch };

struct Mark {
  MarkKind kind;
  PlotMark mark;               // as shown: label with its time
  Mode mode = Mode::kUnknown;  // kSwitch: the new mode
};

// Everything the drawing needs, computed before any cairo call.
struct Layout {
  double width = 0, height = 0;
  double s = 1;       // size factor (1 at 1200 px)
  double margin = 0;  // outer margin
  double title_y = 0, subtitle_y = 0, legend_y = 0;
  Box plan;     // the map panel, px
  Extent view;  // metres shown in the panel
  double px_per_m = 1;
  Box strip;  // the error strip's plot area, px
  double strip_title_y = 0;
  double strip_axis_y = 0;  // baseline of the x tick labels

  double X(const Pt& p) const { return plan.x0 + (p.e - view.e0) * px_per_m; }
  double Y(const Pt& p) const { return plan.y1 - (p.n - view.n0) * px_per_m; }
};

Layout MakeLayout(int width_px, Extent view) {
  Layout l;
  l.width = width_px;
  l.s = std::clamp(width_px / 1200.0, 0.7, 4.0);
  const double s = l.s;
  l.margin = 22 * s;
  l.title_y = l.margin + 18 * s;
  l.subtitle_y = l.title_y + 22 * s;
  l.legend_y = l.subtitle_y + 26 * s;
  const double plan_top = l.legend_y + 14 * s;
  const double plan_w = l.width - 2 * l.margin;

  // Padding, a minimum size and an aspect ratio between 0.35 and 1.3.
  const double pad = std::max(6.0, 0.05 * std::max(view.e1 - view.e0, view.n1 - view.n0));
  view.e0 -= pad;
  view.e1 += pad;
  view.n0 -= pad;
  view.n1 += pad;
  auto widen = [](double& lo, double& hi, double size) {
    const double c = (lo + hi) / 2;
    lo = c - size / 2;
    hi = c + size / 2;
  };
  if (view.e1 - view.e0 < 30) widen(view.e0, view.e1, 30);
  if (view.n1 - view.n0 < 30) widen(view.n0, view.n1, 30);
  const double aspect = (view.n1 - view.n0) / (view.e1 - view.e0);
  if (aspect < 0.35) widen(view.n0, view.n1, 0.35 * (view.e1 - view.e0));
  if (aspect > 1.3) widen(view.e0, view.e1, (view.n1 - view.n0) / 1.3);
  l.view = view;
  l.px_per_m = plan_w / (view.e1 - view.e0);
  const double plan_h = (view.n1 - view.n0) * l.px_per_m;
  l.plan = {l.margin, plan_top, l.margin + plan_w, plan_top + plan_h};

  l.strip_title_y = l.plan.y1 + 34 * s;
  const double strip_top = l.strip_title_y + 10 * s;
  l.strip = {l.margin + 44 * s, strip_top, l.width - l.margin, strip_top + 170 * s};
  l.strip_axis_y = l.strip.y1 + 16 * s;
  l.height = std::ceil(l.strip_axis_y + 20 * s + l.margin * 0.5);
  return l;
}

struct Figures {
  const PlotInput* input = nullptr;
  std::vector<Row> rows;
  std::vector<Pt> truth;                          // plot frame, parallel to input->truth
  std::vector<std::pair<double, double>> errors;  // (t_s since the first row, m)
  int64_t t0_ns = 0, t1_ns = 0;
  Scene scene;
  PlotSummary summary;
  bool any_other_floor = false;
};

// A mark's symbol centred on (x, y): the legend's (switch_fill empty: a
// hollow diamond) or the plan's (a switch filled with its new mode's colour).
void DrawMarkSymbol(Painter& p, MarkKind kind, double x, double y, double r,
                    std::optional<Rgb> switch_fill) {
  switch (kind) {
    case MarkKind::kDoorStart:
      p.Square(x, y, r, kDoorStart, {1, 1, 1});
      break;
    case MarkKind::kStart:
      p.Circle(x, y, r, {1, 1, 1}, kInk);
      break;
    case MarkKind::kEnd:
      p.Circle(x, y, r, kInk, {1, 1, 1});
      break;
    case MarkKind::kSwitch:
      if (switch_fill) {
        p.Diamond(x, y, r * 0.9, *switch_fill, {1, 1, 1});
      } else {
        p.Diamond(x, y, r * 0.9, {1, 1, 1}, kInk);
      }
      break;
  }
}

void DrawTitle(Painter& p, const Layout& l, const Figures& f) {
  const auto& sum = f.summary;
  std::string title = f.input->title.empty() ? "track" : f.input->title;
  title += "  \u00b7  track " + Metres(sum.distance_m) + " in " + Duration(sum.duration_s);
  title += "  \u00b7  level " + std::to_string(sum.floor);
  if (!f.scene.level_name.empty()) title += " (" + f.scene.level_name + ")";
  const double max_w = l.width - 2 * l.margin;
  p.Font(19 * l.s, true);
  p.FitFont(title, max_w, true);
  p.Text(title, l.margin, l.title_y, kInk);

  std::string sub;
  if (sum.evaluation && sum.evaluation->position && sum.evaluation->position->points > 0) {
    const auto& pos = *sum.evaluation->position;
    sub = "error against the truth at " + std::to_string(pos.points) + " points: mean " +
          Metres(pos.mean_m) + ", 75th percentile " + Metres(pos.p75_m) + ", final " +
          Metres(pos.final_m) + " (" + core::StrFormat("%.2f", pos.final_pct_of_distance) +
          "% of " + Metres(pos.distance_m) + ")";
    if (sum.evaluation->mode) {
      sub += "  \u00b7  mode right in " +
             core::StrFormat("%.1f", 100 * sum.evaluation->mode->accuracy()) + "% of " +
             std::to_string(sum.evaluation->mode->seconds) + " s";
    }
  } else if (sum.evaluation) {
    sub = "truth given, but no positioned track point lies inside its time span";
  } else {
    sub = "no truth given: the error is not known";
  }
  p.Font(13.5 * l.s);
  p.FitFont(sub, max_w, false);
  p.Text(sub, l.margin, l.subtitle_y, kSubtleInk);
}

void DrawLegend(Painter& p, const Layout& l, const Figures& f, const std::vector<Mark>& marks) {
  cairo_t* cr = p.cr();
  const double s = l.s;
  p.Font(12.5 * s);
  double x = l.margin;
  const double y = l.legend_y;
  auto gap = [&] { x += 18 * s; };
  auto line_item = [&](const std::string& label, Rgb c, double width, double alpha, bool dashed) {
    if (dashed) {
      const double dash[] = {4 * s, 3 * s};
      cairo_set_dash(cr, dash, 2, 0);
    }
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    p.Line(x, y - 4 * s, x + 26 * s, y - 4 * s, c, width, alpha);
    cairo_set_dash(cr, nullptr, 0, 0);
    x += 31 * s;
    p.Text(label, x, y, kInk);
    x += p.TextWidth(label);
    gap();
  };
  bool modes[3] = {false, false, false};
  for (const auto& r : f.rows) {
    if (r.p) modes[static_cast<int>(r.mode)] = true;
  }
  const double w = 3.0 * s;
  if (modes[static_cast<int>(Mode::kIndoor)]) {
    line_item("indoor", ModeRgb(Mode::kIndoor), w, 1, false);
  }
  if (modes[static_cast<int>(Mode::kOutdoor)]) {
    line_item("outdoor", ModeRgb(Mode::kOutdoor), w, 1, false);
  }
  if (modes[static_cast<int>(Mode::kUnknown)]) {
    line_item("mode unknown", ModeRgb(Mode::kUnknown), w, 1, false);
  }
  if (f.any_other_floor) line_item("on another level", kSubtleInk, w, 0.45, true);
  if (!f.truth.empty()) line_item("truth", ToRgb(kPlotTruthRgb), 1.4 * s, 1, false);
  const double r = 5 * s;
  auto symbol_item = [&](const std::string& label, MarkKind kind) {
    const double cx = x + r, cy = y - 4 * s;
    DrawMarkSymbol(p, kind, cx, cy, r, std::nullopt);
    x += 2 * r + 5 * s;
    p.Text(label, x, y, kInk);
    x += p.TextWidth(label);
    gap();
  };
  auto has = [&](MarkKind kind) {
    return std::any_of(marks.begin(), marks.end(), [&](const Mark& m) { return m.kind == kind; });
  };
  if (has(MarkKind::kDoorStart)) symbol_item("door start", MarkKind::kDoorStart);
  if (has(MarkKind::kStart)) symbol_item("start", MarkKind::kStart);
  if (has(MarkKind::kEnd)) symbol_item("end", MarkKind::kEnd);
  if (has(MarkKind::kSwitch)) symbol_item("mode switch (new mode)", MarkKind::kSwitch);
}

// Scale bar and north arrow in one box, in the plan corner with the fewest
// track and truth points.
Box ScaleBox(Painter& p, const Layout& l, const std::vector<std::pair<double, double>>& points,
             double* bar_m) {
  const double s = l.s;
  *bar_m = NiceStep(l.plan.w() / 6.0 / l.px_per_m, 1.0);
  while (*bar_m * l.px_per_m > l.plan.w() / 4.0) *bar_m /= 2;
  const double bar_px = *bar_m * l.px_per_m;
  p.Font(11.5 * s);
  const double w =
      std::max(bar_px, p.TextWidth("0 " + core::StrFormat("%g", *bar_m) + " m")) + 58 * s;
  const double h = 50 * s;
  const double in = 8 * s;
  const Box corners[] = {
      {l.plan.x0 + in, l.plan.y1 - in - h, l.plan.x0 + in + w, l.plan.y1 - in},  // bottom left
      {l.plan.x1 - in - w, l.plan.y1 - in - h, l.plan.x1 - in, l.plan.y1 - in},  // bottom right
      {l.plan.x0 + in, l.plan.y0 + in, l.plan.x0 + in + w, l.plan.y0 + in + h},  // top left
      {l.plan.x1 - in - w, l.plan.y0 + in, l.plan.x1 - in, l.plan.y0 + in + h},  // top right
  };
  Box best = corners[0];
  int best_count = std::numeric_limits<int>::max();
  for (const Box& c : corners) {
    int count = 0;
    for (const auto& [x, y] : points) count += c.Contains(x, y);
    if (count < best_count) {
      best_count = count;
      best = c;
    }
  }
  return best;
}

void DrawScale(Painter& p, const Layout& l, const Box& box, double bar_m) {
  cairo_t* cr = p.cr();
  const double s = l.s;
  p.Colour({1, 1, 1}, 0.85);
  p.Rect(box);
  cairo_fill(cr);
  const double bar_px = bar_m * l.px_per_m;
  const double x0 = box.x0 + 10 * s, y = box.y1 - 14 * s, bh = 5 * s;
  for (int i = 0; i < 2; ++i) {
    cairo_rectangle(cr, x0 + i * bar_px / 2, y - bh, bar_px / 2, bh);
    p.Colour(i == 0 ? kInk : Rgb{1, 1, 1});
    cairo_fill_preserve(cr);
    p.Colour(kInk);
    cairo_set_line_width(cr, 1.0 * s);
    cairo_stroke(cr);
  }
  p.Font(11.5 * s);
  p.Text("0", x0, y - bh - 5 * s, kInk, 0.5);
  p.Text(core::StrFormat("%g", bar_m) + " m", x0 + bar_px, y - bh - 5 * s, kInk, 0.5);
  // North arrow.
  const double ax = box.x1 - 18 * s, ay0 = box.y1 - 8 * s, ay1 = box.y0 + 20 * s;
  cairo_move_to(cr, ax, ay1);
  cairo_line_to(cr, ax + 6 * s, ay0);
  cairo_line_to(cr, ax, ay0 - 6 * s);
  cairo_line_to(cr, ax - 6 * s, ay0);
  cairo_close_path(cr);
  p.Colour(kInk);
  cairo_fill(cr);
  p.Font(12 * s, true);
  p.Text("N", ax, ay1 - 3 * s, kInk, 0.5);
}

void DrawPlan(Painter& p, const Layout& l, Figures& f, const PlotOptions& options,
              const std::vector<Mark>& marks) {
  cairo_t* cr = p.cr();
  const double s = l.s;
  const Scene& scene = f.scene;
  auto X = [&](const Pt& q) { return l.X(q); };
  auto Y = [&](const Pt& q) { return l.Y(q); };

  cairo_save(cr);
  p.Rect(l.plan);
  cairo_set_source_rgb(cr, 0.985, 0.985, 0.975);
  cairo_fill_preserve(cr);
  cairo_clip(cr);

  // The floor plan (walkable outlines, obstacles over them), corridors as
  // bands, then rooms on top, then doors.
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_MITER);
  auto ring_path = [&](const std::vector<Pt>& ring) {
    for (size_t i = 0; i < ring.size(); ++i) {
      if (i == 0) {
        cairo_move_to(cr, X(ring[i]), Y(ring[i]));
      } else {
        cairo_line_to(cr, X(ring[i]), Y(ring[i]));
      }
    }
    cairo_close_path(cr);
  };
  // An image plan: its floor, then what blocks, each one filled path.
  for (const auto* rects : {&scene.raster_floor, &scene.raster_blocked}) {
    if (rects->empty()) continue;
    for (const auto& rect : *rects) ring_path(rect);
    p.Colour(rects == &scene.raster_blocked ? kPlanObstacle : kPlanFloor);
    cairo_fill(cr);
    f.summary.plan_image_runs_drawn += static_cast<int>(rects->size());
  }
  for (const auto* rings : {&scene.plan_outlines, &scene.plan_obstacles}) {
    const bool obstacles = rings == &scene.plan_obstacles;
    for (const auto& ring : *rings) {
      ring_path(ring);
      p.Colour(obstacles ? kPlanObstacle : kPlanFloor);
      cairo_fill_preserve(cr);
      p.Colour(kPlanEdge);
      cairo_set_line_width(cr, (obstacles ? 0.75 : 1.25) * s);
      cairo_stroke(cr);
      ++(obstacles ? f.summary.plan_obstacles_drawn : f.summary.plan_outlines_drawn);
    }
  }
  for (const auto& c : scene.corridors) {
    for (size_t i = 0; i < c.size(); ++i) {
      if (i == 0) {
        cairo_move_to(cr, X(c[i]), Y(c[i]));
      } else {
        cairo_line_to(cr, X(c[i]), Y(c[i]));
      }
    }
    p.Colour(kCorridor);
    cairo_set_line_width(cr, options.corridor_width_m * l.px_per_m);
    cairo_stroke(cr);
  }
  for (const auto& r : scene.rooms) {
    for (size_t i = 0; i < r.ring.size(); ++i) {
      if (i == 0) {
        cairo_move_to(cr, X(r.ring[i]), Y(r.ring[i]));
      } else {
        cairo_line_to(cr, X(r.ring[i]), Y(r.ring[i]));
      }
    }
    cairo_close_path(cr);
    p.Colour(r.link ? kLinkFill : kRoomFill);
    cairo_fill_preserve(cr);
    p.Colour(kRoomEdge);
    cairo_set_line_width(cr, 1.0 * s);
    cairo_stroke(cr);
  }
  // Room numbers where they fit inside the room.
  p.Font(10.5 * s);
  for (const auto& r : scene.rooms) {
    std::vector<core::map::Point2> ring;
    for (const auto& v : r.ring) ring.push_back({v.e, v.n});
    if (core::map::PolygonArea(ring) < 0.5e-9) continue;
    const core::map::Point2 centre = core::map::PolygonCentroid(ring);
    const double cx = centre.east_m, cy = centre.north_m;
    const double w_m = (p.TextWidth(r.number) + 4 * s) / l.px_per_m;
    const double h_m = 10.5 * s * 1.1 / l.px_per_m;
    bool fits = true;
    for (double dx : {-0.5, 0.5}) {
      for (double dy : {-0.5, 0.5}) {
        fits = fits && core::map::PointInPolygon({cx + dx * w_m, cy + dy * h_m}, ring);
      }
    }
    if (!fits) continue;
    const Pt c{cx, cy};
    p.Text(r.number, X(c), Y(c) + 10.5 * s * 0.36, kRoomNumber, 0.5);
    ++f.summary.rooms_drawn;
  }
  for (const auto& d : scene.doors) p.Circle(X(d.p), Y(d.p), 1.8 * s, kDoor, kDoor);

  // Label spots: markers first, then entrance names; the scale box is taken.
  std::vector<std::pair<double, double>> obstacles;
  for (const auto& r : f.rows) {
    if (r.p) obstacles.emplace_back(X(*r.p), Y(*r.p));
  }
  for (const auto& q : f.truth) obstacles.emplace_back(X(q), Y(q));
  double bar_m = 0;
  const Box scale_box = ScaleBox(p, l, obstacles, &bar_m);
  LabelPlacer placer(l.plan, obstacles);
  placer.Take(scale_box);
  const double r = 5.5 * s;
  for (const auto& m : marks) {
    const Pt q{m.mark.east_m, m.mark.north_m};
    placer.Take({X(q) - r - 1, Y(q) - r - 1, X(q) + r + 1, Y(q) + r + 1});
  }
  p.Font(12.5 * s, true);
  std::vector<std::optional<std::pair<Box, bool>>> mark_boxes;
  for (const auto& m : marks) {
    const Pt q{m.mark.east_m, m.mark.north_m};
    mark_boxes.push_back(placer.Place(X(q), Y(q), r, p.TextWidth(m.mark.label), p.LineHeight()));
  }
  p.Font(10.5 * s, false, true);
  std::vector<std::pair<const DoorShape*, Box>> door_labels;
  for (const auto& d : scene.doors) {
    if (!d.label) continue;
    auto b = placer.Place(X(d.p), Y(d.p), 2 * s, p.TextWidth(d.text), p.LineHeight());
    if (b && !b->second) door_labels.emplace_back(&d, b->first);
  }
  for (const auto& [d, b] : door_labels) p.BoxText(d->text, b, kSubtleInk);

  // The truth: a thin grey line, faded on other levels.
  auto truth_alpha = [&](size_t i) {
    const auto& fl = f.input->truth[i].floor;
    return fl && *fl != f.summary.floor ? 0.35 : 1.0;
  };
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (size_t i = 0; i < f.truth.size();) {
    const double alpha = truth_alpha(i);
    cairo_move_to(cr, X(f.truth[i]), Y(f.truth[i]));
    size_t j = i + 1;
    for (; j < f.truth.size(); ++j) {
      cairo_line_to(cr, X(f.truth[j]), Y(f.truth[j]));
      if (truth_alpha(j) != alpha) break;
    }
    p.Colour(ToRgb(kPlotTruthRgb), alpha);
    cairo_set_line_width(cr, 1.4 * s);
    cairo_stroke(cr);
    i = j;
  }

  // The track: one path per run of the same mode and level.
  const double track_w = 3.0 * s;
  auto other_floor = [&](const Row& row) { return row.floor != f.summary.floor; };
  const Row* prev = nullptr;
  bool open = false;
  Mode path_mode = Mode::kUnknown;
  bool path_faded = false;
  auto finish = [&] {
    if (!open) return;
    if (path_faded) {
      const double dash[] = {5 * s, 4 * s};
      cairo_set_dash(cr, dash, 2, 0);
    }
    p.Colour(ModeRgb(path_mode), path_faded ? 0.45 : 1.0);
    cairo_set_line_width(cr, track_w);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    open = false;
  };
  for (const auto& row : f.rows) {
    if (!row.p) continue;
    const bool joined = prev != nullptr && row.t_ns - prev->t_ns <= kMaxJoinGapNs;
    const bool faded = other_floor(row);
    if (open && (!joined || row.mode != path_mode || faded != path_faded)) {
      // Close this run at the new point so runs meet without gaps.
      if (joined) cairo_line_to(cr, X(*row.p), Y(*row.p));
      finish();
    }
    if (!open) {
      cairo_move_to(cr, X(joined ? *prev->p : *row.p), Y(joined ? *prev->p : *row.p));
      open = true;
      path_mode = row.mode;
      path_faded = faded;
    }
    cairo_line_to(cr, X(*row.p), Y(*row.p));
    prev = &row;
  }
  finish();

  // Markers and their labels.
  for (size_t i = 0; i < marks.size(); ++i) {
    const auto& m = marks[i];
    const Pt q{m.mark.east_m, m.mark.north_m};
    const double x = X(q), y = Y(q);
    DrawMarkSymbol(p, m.kind, x, y, r, ModeRgb(m.mode));
    const Rgb label_colour = m.kind == MarkKind::kDoorStart ? kDoorStart
                             : m.kind == MarkKind::kSwitch  ? ModeRgb(m.mode)
                                                            : kInk;
    const auto& placed = mark_boxes[i];
    if (!placed) continue;
    const Box& b = placed->first;
    if (placed->second) {
      const double lx = std::clamp(x, b.x0, b.x1), ly = std::clamp(y, b.y0, b.y1);
      p.Line(x, y, lx, ly, kSubtleInk, 0.8 * s);
    }
    p.Font(12.5 * s, true);
    p.BoxText(m.mark.label, b, label_colour);
  }

  DrawScale(p, l, scale_box, bar_m);
  cairo_restore(cr);
  p.Rect(l.plan);
  p.Colour(kRoomEdge);
  cairo_set_line_width(cr, 1.0 * s);
  cairo_stroke(cr);
}

void DrawStrip(Painter& p, const Layout& l, const Figures& f) {
  cairo_t* cr = p.cr();
  const double s = l.s;
  const Box& b = l.strip;
  const double t_span_s = std::max(1.0, static_cast<double>(f.t1_ns - f.t0_ns) * kNsToS);
  auto TX = [&](int64_t t_ns) {
    const double t = std::clamp(static_cast<double>(t_ns - f.t0_ns) * kNsToS, 0.0, t_span_s);
    return b.x0 + t / t_span_s * b.w();
  };
  const bool truth_mode = std::any_of(f.input->truth.begin(), f.input->truth.end(),
                                      [](const auto& r) { return r.indoor.has_value(); });
  const bool has_errors = !f.errors.empty();

  p.Font(13 * s, true);
  const std::string title = has_errors ? "Position error against the truth, m"
                                       : "Estimated mode over time (no truth: error not known)";
  p.Text(title, l.margin, l.strip_title_y, kInk);
  p.Font(11.5 * s);
  p.Text(truth_mode ? "background: true mode  \u00b7  top band: estimated mode"
                    : "background: estimated mode",
         l.width - l.margin, l.strip_title_y, kSubtleInk, 1.0);

  // Background shading.
  cairo_set_source_rgb(cr, 1, 1, 1);
  p.Rect(b);
  cairo_fill(cr);
  auto shade = [&](int64_t from, int64_t to, Mode m, double y0, double y1, double amount) {
    const double x0 = TX(from), x1 = TX(to);
    if (x1 <= x0) return;
    cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
    p.Colour(Tint(ModeRgb(m), amount));
    cairo_fill(cr);
  };
  // One rectangle per run of the same mode (adjacent rectangles would show
  // seams where their antialiased edges meet).
  struct Run {
    int64_t from = 0, to = 0;
    std::optional<Mode> mode;
  };
  auto runs = [](const auto& rows, auto mode_of) {
    std::vector<Run> out;
    for (size_t i = 0; i + 1 < rows.size(); ++i) {
      const std::optional<Mode> m = mode_of(rows[i]);
      if (!out.empty() && out.back().mode == m && out.back().to == rows[i].t_ns) {
        out.back().to = rows[i + 1].t_ns;
      } else {
        out.push_back({rows[i].t_ns, rows[i + 1].t_ns, m});
      }
    }
    return out;
  };
  const double band_h = 9 * s;
  if (truth_mode) {
    for (const auto& run : runs(f.input->truth, [](const EvalTruthPoint& r) {
           return r.indoor ? std::optional<Mode>(*r.indoor ? Mode::kIndoor : Mode::kOutdoor)
                           : std::nullopt;
         })) {
      if (run.mode) shade(run.from, run.to, *run.mode, b.y0, b.y1, 0.16);
    }
  }
  for (const auto& run : runs(f.rows, [](const Row& r) { return std::optional<Mode>(r.mode); })) {
    if (truth_mode) {
      shade(run.from, run.to, *run.mode, b.y0, b.y0 + band_h, 1.0);
    } else {
      shade(run.from, run.to, *run.mode, b.y0, b.y1, 0.16);
    }
  }

  // Axes, ticks and the error line.
  double y_max = 1.0;
  for (const auto& [t, e] : f.errors) y_max = std::max(y_max, e);
  const double y_step = NiceStep(y_max, 4);
  y_max = std::ceil(y_max * 1.08 / y_step) * y_step;
  const double plot_y0 = b.y0 + (truth_mode ? band_h + 4 * s : 4 * s);
  auto EY = [&](double e) { return b.y1 - e / y_max * (b.y1 - plot_y0); };
  p.Font(11 * s);
  if (has_errors) {
    for (double v = 0; v <= y_max + 1e-9; v += y_step) {
      p.Line(b.x0, EY(v), b.x1, EY(v), {0.8, 0.8, 0.8}, 0.7 * s);
      p.Text(core::StrFormat("%g", v), b.x0 - 6 * s, EY(v) + 4 * s, kSubtleInk, 1.0);
    }
  }
  const double t_step = NiceStep(t_span_s, 8);
  for (double t = 0; t <= t_span_s + 1e-9; t += t_step) {
    const double x = b.x0 + t / t_span_s * b.w();
    p.Line(x, b.y1, x, b.y1 + 4 * s, kSubtleInk, 0.8 * s);
    p.Text(core::StrFormat("%g", t), x, l.strip_axis_y, kSubtleInk, 0.5);
  }
  p.Text("time since the first track point, s", b.x1, l.strip_axis_y + 15 * s, kSubtleInk, 1.0);
  if (has_errors) {
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    for (size_t i = 0; i < f.errors.size(); ++i) {
      const double x = b.x0 + f.errors[i].first / t_span_s * b.w();
      const double y = EY(f.errors[i].second);
      if (i == 0) {
        cairo_move_to(cr, x, y);
      } else {
        cairo_line_to(cr, x, y);
      }
    }
    p.Colour(kInk);
    cairo_set_line_width(cr, 1.5 * s);
    cairo_stroke(cr);
  }
  p.Rect(b);
  p.Colour(kRoomEdge);
  cairo_set_line_width(cr, 1.0 * s);
  cairo_stroke(cr);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

core::StatusOr<PlotFormat> PlotFormatFor(const std::filesystem::path& out) {
  const std::string ext = Lower(out.extension().string());
  if (ext == ".svg") return PlotFormat::kSvg;
  if (ext == ".png") return PlotFormat::kPng;
  return core::InvalidArgument("the picture's file name must end in .svg or .png: '" +
                               out.string() + "'");
}

core::Status PlotOptions::Validate() const {
  if (auto f = PlotFormatFor(out); !f.ok()) return f.status();
  if (width_px < 400 || width_px > 8000) {
    return core::InvalidArgument("--width must be 400..8000 px; got " + std::to_string(width_px));
  }
  if (!std::isfinite(corridor_width_m) || corridor_width_m <= 0) {
    return core::InvalidArgument("corridor width must be > 0 m");
  }
  if (!std::isfinite(door_start_radius_m) || door_start_radius_m <= 0) {
    return core::InvalidArgument("door start radius must be > 0 m");
  }
  return core::Status::Ok();
}

core::StatusOr<PlotSummary> RenderPlot(const PlotInput& input, const PlotOptions& options) {
  if (auto s = options.Validate(); !s.ok()) return s;
  const PlotFormat format = *PlotFormatFor(options.out);
  for (size_t i = 1; i < input.track.size(); ++i) {
    if (input.track[i].t_ns < input.track[i - 1].t_ns) {
      return core::InvalidArgument("the track is not sorted by time (row " + std::to_string(i + 1) +
                                   ")");
    }
  }
  for (size_t i = 1; i < input.truth.size(); ++i) {
    if (input.truth[i].t_ns < input.truth[i - 1].t_ns) {
      return core::InvalidArgument("the truth is not sorted by time (row " + std::to_string(i + 1) +
                                   ")");
    }
  }
  const auto first_positioned =
      std::find_if(input.track.begin(), input.track.end(),
                   [](const EvalTrackPoint& p) { return p.lat_deg && p.lon_deg; });
  if (first_positioned == input.track.end()) {
    return core::FailedPrecondition(
        input.track.empty() ? "the track is empty: nothing to draw"
                            : "no track row has a position (lat_deg, lon_deg): nothing to draw "
                              "(a track needs a geographic start, e.g. replay --start)");
  }

  // The frame: the chosen (or first) building's origin, else the first point.
  const core::map::Building* only = nullptr;
  if (options.building_id) {
    if (input.map == nullptr) {
      return core::InvalidArgument("--building " + *options.building_id + " needs a map (--map)");
    }
    std::string ids;
    for (const auto& b : input.map->buildings) {
      if (b.id == *options.building_id) only = &b;
      ids += (ids.empty() ? "" : ", ") + b.id;
    }
    if (only == nullptr) {
      return core::InvalidArgument("building '" + *options.building_id +
                                   "' is not in the map (it has: " + ids + ")");
    }
  }
  core::geo::Geodetic origin{*first_positioned->lat_deg, *first_positioned->lon_deg, 0.0};
  if (only != nullptr) {
    origin = only->origin;
  } else if (input.map != nullptr && !input.map->buildings.empty()) {
    origin = input.map->buildings.front().origin;
  }
  const core::geo::LocalFrame frame(origin);
  auto to_plot = [&](double lat, double lon) {
    const auto enu = frame.ToEnu({lat, lon, origin.alt_m});
    return Pt{enu.east_m, enu.north_m};
  };

  Figures f;
  f.input = &input;
  Extent data;
  for (const auto& t : input.track) {
    Row row;
    row.t_ns = t.t_ns;
    if (t.lat_deg && t.lon_deg) {
      row.p = to_plot(*t.lat_deg, *t.lon_deg);
      data.Add(*row.p);
    }
    row.floor_known = t.floor.has_value();
    row.floor = t.floor.value_or(0);
    row.mode = t.mode.value_or(Mode::kUnknown);
    f.rows.push_back(row);
  }
  for (const auto& t : input.truth) {
    f.truth.push_back(to_plot(t.lat_deg, t.lon_deg));
    data.Add(f.truth.back());
  }
  f.t0_ns = f.rows.front().t_ns;
  f.t1_ns = f.rows.back().t_ns;
  PlotSummary& sum = f.summary;
  sum.duration_s = static_cast<double>(f.t1_ns - f.t0_ns) * kNsToS;
  sum.first_t_ns = f.t0_ns;

  // The level: given, or where the track spends most time.
  if (options.floor) {
    sum.floor = *options.floor;
  } else {
    std::map<int, int64_t> time_on;
    for (size_t i = 0; i < f.rows.size(); ++i) {
      const int64_t dt = i + 1 < f.rows.size() ? f.rows[i + 1].t_ns - f.rows[i].t_ns : 1;
      time_on[f.rows[i].floor] += std::max<int64_t>(dt, 1);
    }
    int64_t most = -1;
    for (const auto& [level, t] : time_on) {
      if (t > most) {
        most = t;
        sum.floor = level;
      }
    }
  }
  for (const auto& r : f.rows)
    f.any_other_floor = f.any_other_floor || (r.p && r.floor != sum.floor);
  f.scene = BuildScene(input.map, only, sum.floor, frame, data);

  // Distance, starts, end and mode switches.
  const Row* prev = nullptr;
  for (const auto& r : f.rows) {
    if (!r.p) continue;
    bool start = prev == nullptr;
    if (prev != nullptr) {
      const double d = Dist(*prev->p, *r.p);
      const double dt_s = static_cast<double>(r.t_ns - prev->t_ns) * kNsToS;
      if (d > kJumpMinM && d > kJumpMaxSpeedMps * dt_s) {
        start = true;
      } else {
        sum.distance_m += d;
      }
    }
    if (start) {
      PlotMark m{r.t_ns, r.p->e, r.p->n, "start"};
      double best = options.door_start_radius_m;
      for (const auto& d : f.scene.all_doors) {
        if (r.floor_known && d.level != r.floor) continue;
        const double dist = Dist(d.p, *r.p);
        if (dist <= best) {
          best = dist;
          m.label = "door " + d.text;
        }
      }
      sum.starts.push_back(m);
    }
    prev = &r;
  }
  std::optional<Mode> last_mode;
  for (size_t i = 0; i < f.rows.size(); ++i) {
    const Mode m = f.rows[i].mode;
    if (m == Mode::kUnknown) continue;
    if (last_mode && *last_mode != m) {
      // At the row, or the next positioned one.
      for (size_t j = i; j < f.rows.size(); ++j) {
        if (!f.rows[j].p) continue;
        sum.mode_switches.push_back(
            {f.rows[i].t_ns, f.rows[j].p->e, f.rows[j].p->n, core::detect::ModeName(m)});
        break;
      }
    }
    last_mode = m;
  }

  // With truth: the figures (eval.h) and the error at each scored truth row.
  if (!input.truth.empty()) {
    auto e = Evaluate(input.track, input.truth);
    if (!e.ok()) return e.status();
    sum.evaluation = std::move(*e);
    if (sum.evaluation->position) {
      // Evaluate() scores the truth rows with score_position inside the span of
      // the positioned track rows, in order (eval.h ScoreTrack).
      int64_t geo_first = 0, geo_last = 0;
      bool any = false;
      for (const auto& t : input.track) {
        if (!t.lat_deg || !t.lon_deg) continue;
        if (!any) geo_first = t.t_ns;
        geo_last = t.t_ns;
        any = true;
      }
      const auto& errors = sum.evaluation->position->errors_m;
      size_t k = 0;
      for (const auto& t : input.truth) {
        if (!t.score_position || t.t_ns < geo_first || t.t_ns > geo_last) continue;
        if (k >= errors.size()) break;
        f.errors.emplace_back(static_cast<double>(t.t_ns - f.t0_ns) * kNsToS, errors[k++]);
      }
    }
  }

  Extent view = data;
  view.Add(f.scene.extent);
  const Layout l = MakeLayout(options.width_px, view);
  sum.width_px = static_cast<int>(l.width);
  sum.height_px = static_cast<int>(l.height);

  // Marks, in label priority order: starts, switches, end. An end on top of
  // a start shares its symbol.
  std::vector<Mark> marks;
  std::optional<Row> last;
  for (auto it = f.rows.rbegin(); it != f.rows.rend() && !last; ++it) {
    if (it->p) last = *it;
  }
  const PlotMark end_mark{last->t_ns, last->p->e, last->p->n, "end"};
  bool end_shown = false;
  const double symbol_m = 2 * 5.5 * l.s / l.px_per_m;
  for (const auto& m : sum.starts) {
    const bool door = m.label != "start";
    Mark mark{door ? MarkKind::kDoorStart : MarkKind::kStart, m};
    if (!end_shown && Dist({m.east_m, m.north_m}, {end_mark.east_m, end_mark.north_m}) < symbol_m) {
      mark.mark.label += ", end";
      end_shown = true;
    }
    marks.push_back(mark);
  }
  for (const auto& m : sum.mode_switches) {
    PlotMark shown = m;
    shown.label = "\u2192 " + m.label + " " +
                  core::StrFormat("%.0f s", static_cast<double>(m.t_ns - f.t0_ns) * kNsToS);
    marks.push_back(
        {MarkKind::kSwitch, shown, m.label == "indoor" ? Mode::kIndoor : Mode::kOutdoor});
  }
  if (!end_shown) marks.push_back({MarkKind::kEnd, end_mark});

  // One drawing routine for both surfaces.
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface;
  const std::string path = options.out.string();
  if (format == PlotFormat::kSvg) {
    surface.reset(cairo_svg_surface_create(path.c_str(), l.width, l.height));
    if (cairo_surface_status(surface.get()) == CAIRO_STATUS_SUCCESS) {
      cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_PX);
    }
  } else {
    surface.reset(cairo_image_surface_create(CAIRO_FORMAT_RGB24, sum.width_px, sum.height_px));
  }
  auto cairo_error = [&](cairo_status_t st) {
    return core::Status(core::StatusCode::kDataLoss,
                        "cannot write " + path + ": " + cairo_status_to_string(st));
  };
  if (const auto st = cairo_surface_status(surface.get()); st != CAIRO_STATUS_SUCCESS) {
    return cairo_error(st);
  }
  {
    std::unique_ptr<cairo_t, ContextDeleter> cr(cairo_create(surface.get()));
    cairo_set_source_rgb(cr.get(), 1, 1, 1);
    cairo_paint(cr.get());
    Painter p(cr.get(), l.s);
    DrawTitle(p, l, f);
    DrawLegend(p, l, f, marks);
    DrawPlan(p, l, f, options, marks);
    DrawStrip(p, l, f);
    if (const auto st = cairo_status(cr.get()); st != CAIRO_STATUS_SUCCESS) return cairo_error(st);
  }
  if (format == PlotFormat::kPng) {
    if (const auto st = cairo_surface_write_to_png(surface.get(), path.c_str());
        st != CAIRO_STATUS_SUCCESS) {
      return cairo_error(st);
    }
  }
  cairo_surface_finish(surface.get());
  if (const auto st = cairo_surface_status(surface.get()); st != CAIRO_STATUS_SUCCESS) {
    return cairo_error(st);
  }
  return sum;
}

}  // namespace seamnav::client
