#pragma once
// Regular longitude/latitude grids of light directions in the camera's eye frame, the
// search spaces of the planner (paper sections 4.1-4.4 and 5.3; docs/objectives.md,
// "Coordinates of a light direction").

#include <keylight/camera_paths/camera.h>

#include <glm/vec3.hpp>

#include <limits>
#include <vector>

namespace keylight {

// Nodes lon_min + i*step (i < lon_count) by lat_min + j*step (j < lat_count), radians,
// with step = pi / 2^n. lon_min..lat_max are the requested bounds: the last latitude
// node is the last one not above lat_max (for the key grid, 42*pi/128 = 59.06 deg, not
// 60 deg). When lon_wraps the longitude range is a full turn and lon_max is excluded
// (its node is the lon_min node again).
//
// The grid is regular on purpose, pole included: every node of the row lat = lat_min = 0
// is the same direction (the headlight), so that row holds lon_count copies of one
// direction. Geodesic grids under-sample the pole, where the optimum often is (paper
// section 5.3; docs/objectives.md, "Coordinates of a light direction"); the repetition
// costs one row of evaluations. A caller that evaluates the objective per node should
// expect (and may exploit) equal values along that row.
struct SphericalGrid {
  double lon_min = 0.0, lon_max = 0.0;
  double lat_min = 0.0, lat_max = 0.0;
  double step = 0.0;
  bool lon_wraps = false;
  int lon_count = 0, lat_count = 0;

  int size() const { return lon_count * lat_count; }

  // Flat index = lat_index * lon_count + lon_index (longitude fastest, so one latitude
  // row is contiguous). Both throw std::out_of_range outside the grid.
  LonLat node(int index) const;
  int index(int lon_index, int lat_index) const;
  int lonIndex(int index) const;
  int latIndex(int index) const;

  // Unit vector toward the light in eye coordinates (x right, y up, z toward the eye),
  // and the same in world coordinates for a given camera frame.
  glm::dvec3 eyeVector(int index) const;
  glm::dvec3 worldVector(int index, const EyeFrame& frame) const;

  // Bilinear interpolation of a slice (one value per node, size() values) at an
  // arbitrary direction, in (lon, lat) parameter space as section 5.1 of the paper
  // interpolates global effects. Latitude is clamped to the node range; longitude wraps
  // (period 2 pi) when lon_wraps and is clamped otherwise. Exact at nodes. NaN values
  // propagate into the result where they carry weight. Throws std::invalid_argument for
  // a slice of the wrong size or a non-finite direction.
  double bilinear(const std::vector<float>& values, LonLat at) const;
};

// step = pi / 2^n, 0 <= n <= 12 (n = 12 over the whole sphere is 8192 x 4097 nodes).
// Throws std::invalid_argument for n out of range, non-finite bounds, lon_max < lon_min,
// latitudes outside [0, pi] or lat_max < lat_min, or lon_wraps with a longitude range
// other than 2 pi.
SphericalGrid makeGrid(double lon_min, double lon_max, double lat_min, double lat_max, int n, bool lon_wraps);

// The planner's default grids. The key grid is the paper's (section 5.3, n = 7). The
// accessory grid is one step coarser than the paper's n = 5: on the speed-accuracy chart
// (docs/speed-accuracy.md, "Is each default on the front") n = 5 finds the same keys at
// about 1.4x the plan time, and its final rigs are not significantly closer to the
// accurate reference, so n = 4 is the faster of two points on the Pareto front.
inline constexpr int kDefaultKeyGridN = 7;
inline constexpr int kDefaultAccessoryGridN = 4;

// Key light: lon [0, pi] (light from the right, top or left, never from below), lat
// [0, pi/3]; 129 x 43 = 5547 nodes at n = 7.
SphericalGrid keyLightGrid(int n = kDefaultKeyGridN);
// Accessory (fill, detail) lights: lon [-pi, pi) wrapping, lat [0, pi/2]; 64 x 17 nodes
// at the paper's n = 5 (sections 4.2, 4.3, 5.3), 32 x 9 at the default n = 4.
SphericalGrid accessoryLightGrid(int n = kDefaultAccessoryGridN);

struct GridArgmax {
  int index = -1;
  float value = std::numeric_limits<float>::quiet_NaN();
};

// Largest entry of a slice; the first one on ties, so that plans are reproducible
// regardless of how the slice was computed. NaN entries are skipped (+inf counts as a
// value). Throws std::invalid_argument for an empty slice or one with only NaN.
GridArgmax argmax(const std::vector<float>& slice);

}  // namespace keylight
