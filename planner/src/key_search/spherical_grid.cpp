#include <keylight/planner/spherical_grid.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kMaxLevel = 12;
// Bounds come from expressions such as pi/3 or 2*pi and are compared with multiples of
// pi/2^n, so "on a node" and "a full turn" allow a few ulps of slack.
constexpr double kNodeSlack = 1e-9;

// Fractional node coordinate with a coordinate within rounding of a node snapped onto
// it, so that bilinear() at a node reads that node alone.
double nodeCoordinate(double value, double origin, double step) {
  const double t = (value - origin) / step;
  const double nearest = std::round(t);
  return std::abs(t - nearest) < kNodeSlack ? nearest : t;
}

// (1-f)*a + f*b, reading only the ends that carry weight: exact at f = 0 and f = 1, and a
// NaN at a neighbour with zero weight does not leak in.
double mix(double a, double b, double f) {
  if (f <= 0.0) return a;
  if (f >= 1.0) return b;
  return (1.0 - f) * a + f * b;
}

}  // namespace

SphericalGrid makeGrid(double lon_min, double lon_max, double lat_min, double lat_max, int n, bool lon_wraps) {
  if (n < 0 || n > kMaxLevel)
    throw std::invalid_argument("makeGrid: level n = " + std::to_string(n) + " outside [0, " +
                                std::to_string(kMaxLevel) + "]");
  if (!std::isfinite(lon_min) || !std::isfinite(lon_max) || !std::isfinite(lat_min) || !std::isfinite(lat_max))
    throw std::invalid_argument("makeGrid: non-finite bound");
  if (lon_max < lon_min) throw std::invalid_argument("makeGrid: lon_max < lon_min");
  // Latitude is an angle from the eye vector, so [0, pi] (docs/objectives.md,
  // "Coordinates of a light direction").
  if (lat_min < 0.0 || lat_max > kPi || lat_max < lat_min)
    throw std::invalid_argument("makeGrid: latitudes must satisfy 0 <= lat_min <= lat_max <= pi");

  SphericalGrid grid;
  grid.lon_min = lon_min;
  grid.lon_max = lon_max;
  grid.lat_min = lat_min;
  grid.lat_max = lat_max;
  grid.step = kPi / static_cast<double>(1 << n);
  grid.lon_wraps = lon_wraps;

  const double lon_steps = (lon_max - lon_min) / grid.step;
  if (lon_wraps) {
    // Wrapping only makes sense over a whole turn: the step from the last node back to
    // the first must be a regular step, or bilinear() across the seam would be wrong.
    if (std::abs((lon_max - lon_min) - 2.0 * kPi) > kNodeSlack * 2.0 * kPi)
      throw std::invalid_argument("makeGrid: a wrapping longitude range must span 2 pi");
    grid.lon_count = 2 << n;  // 2 pi / (pi / 2^n), lon_max excluded
  } else {
    grid.lon_count = static_cast<int>(std::floor(lon_steps + kNodeSlack)) + 1;
  }
  grid.lat_count = static_cast<int>(std::floor((lat_max - lat_min) / grid.step + kNodeSlack)) + 1;
  return grid;
}

SphericalGrid keyLightGrid(int n) { return makeGrid(0.0, kPi, 0.0, kPi / 3.0, n, false); }

SphericalGrid accessoryLightGrid(int n) { return makeGrid(-kPi, kPi, 0.0, kPi / 2.0, n, true); }

int SphericalGrid::index(int lon_index, int lat_index) const {
  if (lon_index < 0 || lon_index >= lon_count || lat_index < 0 || lat_index >= lat_count)
    throw std::out_of_range("SphericalGrid::index: (" + std::to_string(lon_index) + ", " + std::to_string(lat_index) +
                            ") outside the grid");
  return lat_index * lon_count + lon_index;
}

int SphericalGrid::lonIndex(int flat) const {
  if (flat < 0 || flat >= size())
    throw std::out_of_range("SphericalGrid: index " + std::to_string(flat) + " outside the grid");
  return flat % lon_count;
}

int SphericalGrid::latIndex(int flat) const {
  if (flat < 0 || flat >= size())
    throw std::out_of_range("SphericalGrid: index " + std::to_string(flat) + " outside the grid");
  return flat / lon_count;
}

LonLat SphericalGrid::node(int flat) const {
  const int i = lonIndex(flat), j = latIndex(flat);
  return {lon_min + i * step, lat_min + j * step};
}

glm::dvec3 SphericalGrid::eyeVector(int flat) const { return eyeVectorFromLonLat(node(flat)); }

glm::dvec3 SphericalGrid::worldVector(int flat, const EyeFrame& frame) const {
  return worldFromEye(frame, eyeVector(flat));
}

double SphericalGrid::bilinear(const std::vector<float>& values, LonLat at) const {
  if (values.size() != static_cast<std::size_t>(size()))
    throw std::invalid_argument("SphericalGrid::bilinear: slice has " + std::to_string(values.size()) + " values for " +
                                std::to_string(size()) + " nodes");
  if (!std::isfinite(at.lon) || !std::isfinite(at.lat))
    throw std::invalid_argument("SphericalGrid::bilinear: non-finite direction");

  double v = nodeCoordinate(at.lat, lat_min, step);
  v = std::clamp(v, 0.0, static_cast<double>(lat_count - 1));
  const int j0 = std::min(static_cast<int>(std::floor(v)), lat_count - 1);
  const int j1 = std::min(j0 + 1, lat_count - 1);
  const double fv = v - j0;

  double u = nodeCoordinate(at.lon, lon_min, step);
  int i0 = 0, i1 = 0;
  if (lon_wraps) {
    u = std::fmod(u, static_cast<double>(lon_count));
    if (u < 0.0) u += lon_count;
    if (u >= lon_count) u -= lon_count;  // -tiny + lon_count rounds to lon_count
    i0 = std::min(static_cast<int>(std::floor(u)), lon_count - 1);
    i1 = (i0 + 1) % lon_count;  // across the seam lon_max == lon_min
  } else {
    u = std::clamp(u, 0.0, static_cast<double>(lon_count - 1));
    i0 = std::min(static_cast<int>(std::floor(u)), lon_count - 1);
    i1 = std::min(i0 + 1, lon_count - 1);
  }
  const double fu = u - i0;

  auto at_node = [&](int i, int j) { return static_cast<double>(values[static_cast<std::size_t>(j) * lon_count + i]); };
  // Only read the second row when it carries weight, for the same reason as mix().
  const double row0 = mix(at_node(i0, j0), fu > 0.0 ? at_node(i1, j0) : 0.0, fu);
  if (fv <= 0.0) return row0;
  const double row1 = mix(at_node(i0, j1), fu > 0.0 ? at_node(i1, j1) : 0.0, fu);
  return mix(row0, row1, fv);
}

GridArgmax argmax(const std::vector<float>& slice) {
  if (slice.empty()) throw std::invalid_argument("argmax: empty slice");
  GridArgmax best;
  for (std::size_t k = 0; k < slice.size(); ++k) {
    const float value = slice[k];
    if (std::isnan(value)) continue;
    // Strictly greater keeps the first of equal maxima.
    if (best.index < 0 || value > best.value) {
      best.index = static_cast<int>(k);
      best.value = value;
    }
  }
  if (best.index < 0) throw std::invalid_argument("argmax: the slice holds only NaN");
  return best;
}

}  // namespace keylight
