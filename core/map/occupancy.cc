#include "core/map/occupancy.h"

#include <cmath>
#include <cstring>

#include "core/geo/wgs84.h"
#include "core/numeric.h"
#include "core/state_archive.h"

namespace seamnav::core::map {

namespace {

constexpr char kMagic[4] = {'S', 'N', 'R', '1'};

// Image axes in the building frame: `right` along a row, `down` along a column.
struct Axes {
  double rx, ry, dx, dy;
};
Axes AxesOf(const OccupancyRaster& r) {
  const double a = geo::DegToRad(r.rotation_deg);
  // Up is (sin a, cos a); right is up turned 90 deg clockwise.
  const double ux = std::sin(a), uy = std::cos(a);
  return {uy * r.m_per_px, -ux * r.m_per_px, -ux * r.m_per_px, -uy * r.m_per_px};
}

}  // namespace

Point2 OccupancyRaster::ImagePoint(double x, double y) const {
  const Axes ax = AxesOf(*this);
  const double cu = x - width / 2.0, cv = y - height / 2.0;
  return {centre.east_m + cu * ax.rx + cv * ax.dx, centre.north_m + cu * ax.ry + cv * ax.dy};
}

Occupancy OccupancyRaster::Sample(double east_m, double north_m) const {
  if (width == 0 || height == 0 || !(m_per_px > 0)) return Occupancy::kOutside;
  const Axes ax = AxesOf(*this);
  const double ex = east_m - centre.east_m, ny = north_m - centre.north_m;
  const double s2 = m_per_px * m_per_px;
  // The axes are orthogonal with length m_per_px: project onto each.
  const double fu = (ex * ax.rx + ny * ax.ry) / s2 + width / 2.0;
  const double fv = (ex * ax.dx + ny * ax.dy) / s2 + height / 2.0;
  if (!(fu >= 0 && fv >= 0 && fu < width && fv < height)) return Occupancy::kOutside;
  return At(static_cast<uint32_t>(fu), static_cast<uint32_t>(fv));
}

std::vector<Point2> OccupancyRaster::Corners() const {
  const double w = width, h = height;
  return {ImagePoint(0, 0), ImagePoint(w, 0), ImagePoint(w, h), ImagePoint(0, h)};
}

std::vector<std::string> RasterErrors(const OccupancyRaster& r) {
  std::vector<std::string> errors;
  if (r.width == 0 || r.height == 0 || r.width > kMaxRasterSide || r.height > kMaxRasterSide ||
      static_cast<size_t>(r.width) * r.height > kMaxRasterPixels) {
    errors.push_back("image is " + std::to_string(r.width) + " x " + std::to_string(r.height) +
                     " pixels (each side 1.." + std::to_string(kMaxRasterSide) + ", at most " +
                     std::to_string(kMaxRasterPixels) + " pixels)");
  } else if (r.cells.size() != static_cast<size_t>(r.width) * r.height) {
    errors.push_back("has " + std::to_string(r.cells.size()) + " cells for " +
                     std::to_string(r.width) + " x " + std::to_string(r.height) + " pixels");
  } else {
    for (size_t i = 0; i < r.cells.size(); ++i) {
      if (r.cells[i] > static_cast<uint8_t>(Occupancy::kOutside)) {
        errors.push_back("cell " + std::to_string(i) + " has value " + std::to_string(r.cells[i]) +
                         " (0 walkable, 1 blocked, 2 outside)");
        break;
      }
    }
  }
  if (!(r.m_per_px >= kMinRasterMPerPx && r.m_per_px <= kMaxRasterMPerPx)) {
    errors.push_back("m_per_px " + FormatNumber(r.m_per_px) + " is outside [" +
                     FormatNumber(kMinRasterMPerPx) + ", " + FormatNumber(kMaxRasterMPerPx) + "]");
  }
  if (!std::isfinite(r.rotation_deg) || std::abs(r.rotation_deg) > 360.0) {
    errors.push_back("rotation_deg must be finite, within [-360, 360]");
  }
  if (!std::isfinite(r.centre.east_m) || !std::isfinite(r.centre.north_m)) {
    errors.push_back("centre is not finite");
  }
  return errors;
}

std::string EncodeRaster(const OccupancyRaster& r) {
  StateWriter header;
  header.WriteRaw(kMagic, sizeof kMagic);
  header(r.width, r.height, r.m_per_px, r.rotation_deg, r.centre.east_m, r.centre.north_m);
  std::string out = header.Take();
  for (size_t i = 0; i < r.cells.size();) {
    const uint8_t value = r.cells[i];
    size_t j = i + 1;
    while (j < r.cells.size() && r.cells[j] == value) ++j;
    out.push_back(static_cast<char>(value));
    for (uint64_t run = j - i;;) {
      const uint8_t low = run & 0x7f;
      run >>= 7;
      out.push_back(static_cast<char>(run != 0 ? (low | 0x80) : low));
      if (run == 0) break;
    }
    i = j;
  }
  return out;
}

StatusOr<OccupancyRaster> DecodeRaster(std::string_view bytes) {
  constexpr size_t kHeader = 4 + 4 + 4 + 4 * 8;
  auto loss = [](std::string what) {
    return Status(StatusCode::kDataLoss, "occupancy raster: " + std::move(what));
  };
  if (bytes.size() < kHeader || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    return loss("no SNR1 header");
  }
  OccupancyRaster r;
  StateReader header(bytes.substr(sizeof kMagic, kHeader - sizeof kMagic));
  header(r.width, r.height, r.m_per_px, r.rotation_deg, r.centre.east_m, r.centre.north_m);
  if (Status s = header.Finish(); !s.ok()) return s;  // (the length was checked above)
  if (r.width == 0 || r.height == 0 || r.width > kMaxRasterSide || r.height > kMaxRasterSide ||
      static_cast<size_t>(r.width) * r.height > kMaxRasterPixels) {
    return loss("bad size " + std::to_string(r.width) + " x " + std::to_string(r.height));
  }
  const size_t total = static_cast<size_t>(r.width) * r.height;
  r.cells.reserve(total);
  size_t i = kHeader;
  while (i < bytes.size()) {
    const auto value = static_cast<uint8_t>(bytes[i++]);
    if (value > static_cast<uint8_t>(Occupancy::kOutside)) {
      return loss("bad cell value " + std::to_string(value));
    }
    uint64_t run = 0;
    for (int shift = 0;; shift += 7) {
      if (i >= bytes.size() || shift > 35) return loss("truncated run");
      const auto b = static_cast<uint8_t>(bytes[i++]);
      run |= uint64_t{b & 0x7fu} << shift;
      if ((b & 0x80) == 0) break;
    }
    if (run == 0 || run > total - r.cells.size()) return loss("runs exceed the image");
    r.cells.insert(r.cells.end(), run, value);
  }
  if (r.cells.size() != total) return loss("runs cover less than the image");
  return r;
}

}  // namespace seamnav::core::map
