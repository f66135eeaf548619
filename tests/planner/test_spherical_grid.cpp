// Longitude/latitude light-direction grids (docs/objectives.md, "Coordinates of a light
// direction") and slice argmax.

#include <keylight/planner/spherical_grid.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-12;

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol = kTol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

std::vector<float> randomSlice(const SphericalGrid& grid, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(-3.0f, 5.0f);
  std::vector<float> slice(static_cast<std::size_t>(grid.size()));
  for (float& v : slice) v = dist(rng);
  return slice;
}

TEST(SphericalGrid, KeyLightGridHasThePapersNodeCount) {
  const SphericalGrid grid = keyLightGrid();
  EXPECT_EQ(grid.lon_count, 129);
  EXPECT_EQ(grid.lat_count, 43);
  EXPECT_EQ(grid.size(), 5547);
  EXPECT_DOUBLE_EQ(grid.step, kPi / 128.0);
  EXPECT_FALSE(grid.lon_wraps);
  // Coarser levels follow the same rule: lon [0, pi] inclusive, lat up to pi/3.
  EXPECT_EQ(keyLightGrid(4).lon_count, 17);
  EXPECT_EQ(keyLightGrid(4).lat_count, 6);  // 5 * pi/16 = 56.25 deg <= 60 < 6 * pi/16
}

TEST(SphericalGrid, AccessoryLightGridWrapsAndExcludesLonMax) {
  const SphericalGrid grid = accessoryLightGrid(5);
  EXPECT_EQ(grid.lon_count, 64);
  EXPECT_EQ(grid.lat_count, 17);
  EXPECT_EQ(grid.size(), 64 * 17);
  EXPECT_TRUE(grid.lon_wraps);
  EXPECT_DOUBLE_EQ(grid.step, kPi / 32.0);
}

TEST(SphericalGrid, KeyGridCornerNodes) {
  const SphericalGrid grid = keyLightGrid();
  const double step = kPi / 128.0;
  LonLat n = grid.node(0);
  EXPECT_DOUBLE_EQ(n.lon, 0.0);
  EXPECT_DOUBLE_EQ(n.lat, 0.0);
  n = grid.node(grid.index(128, 0));
  EXPECT_NEAR(n.lon, kPi, kTol);
  EXPECT_DOUBLE_EQ(n.lat, 0.0);
  n = grid.node(grid.index(0, 42));
  EXPECT_DOUBLE_EQ(n.lon, 0.0);
  EXPECT_NEAR(n.lat, 42.0 * step, kTol);
  n = grid.node(grid.size() - 1);
  EXPECT_NEAR(n.lon, kPi, kTol);
  EXPECT_NEAR(n.lat, 42.0 * step, kTol);
  EXPECT_LE(n.lat, kPi / 3.0);
  EXPECT_GT(n.lat + step, kPi / 3.0);
  // Longitude is fastest: index 1 is the next longitude, index 129 the next latitude.
  EXPECT_NEAR(grid.node(1).lon, step, kTol);
  EXPECT_NEAR(grid.node(129).lat, step, kTol);
  EXPECT_DOUBLE_EQ(grid.node(129).lon, 0.0);
}

TEST(SphericalGrid, AccessoryGridCornerNodes) {
  const SphericalGrid grid = accessoryLightGrid(5);
  const double step = kPi / 32.0;
  LonLat n = grid.node(0);
  EXPECT_DOUBLE_EQ(n.lon, -kPi);
  EXPECT_DOUBLE_EQ(n.lat, 0.0);
  n = grid.node(grid.index(63, 16));
  EXPECT_NEAR(n.lon, kPi - step, kTol);
  EXPECT_NEAR(n.lat, kPi / 2.0, kTol);
  EXPECT_NEAR(grid.node(grid.index(32, 0)).lon, 0.0, kTol);
  for (int k = 0; k < grid.size(); ++k) EXPECT_LT(grid.node(k).lon, kPi - step / 2.0);
}

TEST(SphericalGrid, IndexRoundTrip) {
  for (const SphericalGrid& grid : {keyLightGrid(), accessoryLightGrid(5), keyLightGrid(3)}) {
    for (int k = 0; k < grid.size(); ++k) {
      const int i = grid.lonIndex(k), j = grid.latIndex(k);
      ASSERT_EQ(grid.index(i, j), k);
      const LonLat n = grid.node(k);
      EXPECT_NEAR(n.lon, grid.lon_min + i * grid.step, kTol);
      EXPECT_NEAR(n.lat, grid.lat_min + j * grid.step, kTol);
    }
    for (int j = 0; j < grid.lat_count; ++j)
      for (int i = 0; i < grid.lon_count; ++i) {
        const int k = grid.index(i, j);
        EXPECT_EQ(grid.lonIndex(k), i);
        EXPECT_EQ(grid.latIndex(k), j);
      }
  }
}

TEST(SphericalGrid, OutOfRangeIndicesThrow) {
  const SphericalGrid grid = keyLightGrid();
  EXPECT_THROW(grid.node(-1), std::out_of_range);
  EXPECT_THROW(grid.node(5547), std::out_of_range);
  EXPECT_THROW(grid.index(129, 0), std::out_of_range);
  EXPECT_THROW(grid.index(0, 43), std::out_of_range);
  EXPECT_THROW(grid.index(-1, 0), std::out_of_range);
  EXPECT_THROW(grid.eyeVector(5547), std::out_of_range);
}

TEST(SphericalGrid, MakeGridRejectsBadArguments) {
  EXPECT_THROW(makeGrid(0, kPi, 0, kPi / 3, -1, false), std::invalid_argument);
  EXPECT_THROW(makeGrid(0, kPi, 0, kPi / 3, 13, false), std::invalid_argument);
  EXPECT_THROW(makeGrid(kPi, 0, 0, kPi / 3, 5, false), std::invalid_argument);
  EXPECT_THROW(makeGrid(0, kPi, -0.1, kPi / 3, 5, false), std::invalid_argument);
  EXPECT_THROW(makeGrid(0, kPi, 0, 4.0, 5, false), std::invalid_argument);
  EXPECT_THROW(makeGrid(0, kPi, 1.0, 0.5, 5, false), std::invalid_argument);
  EXPECT_THROW(makeGrid(0, kPi, 0, kPi / 3, 5, true), std::invalid_argument);  // not a turn
  EXPECT_THROW(makeGrid(0, std::numeric_limits<double>::quiet_NaN(), 0, 1, 5, false), std::invalid_argument);
  // A whole turn starting elsewhere is fine.
  const SphericalGrid g = makeGrid(0, 2 * kPi, 0, kPi / 2, 3, true);
  EXPECT_EQ(g.lon_count, 16);
  EXPECT_EQ(g.lat_count, 5);
}

TEST(SphericalGrid, PoleRowIsTheHeadlight) {
  // Every node of the latitude-0 row is the same direction, the vector toward the eye;
  // the grid keeps the row on purpose (docs/objectives.md, "Coordinates of a light
  // direction").
  for (const SphericalGrid& grid : {keyLightGrid(), accessoryLightGrid(5)})
    for (int i = 0; i < grid.lon_count; ++i) expectNear(grid.eyeVector(grid.index(i, 0)), {0.0, 0.0, 1.0});
}

TEST(SphericalGrid, EyeVectorFromTheTopAtSixtyDegrees) {
  // Nodes at lat pi/3 exactly: lat_min = pi/3, step pi/4, so node (2, 0) is (pi/2, pi/3).
  const SphericalGrid grid = makeGrid(0, kPi, kPi / 3, kPi / 2, 2, false);
  ASSERT_EQ(grid.lat_count, 1);
  const int k = grid.index(2, 0);
  EXPECT_NEAR(grid.node(k).lon, kPi / 2, kTol);
  const glm::dvec3 v = grid.eyeVector(k);
  expectNear(v, {0.0, std::sqrt(3.0) / 2.0, 0.5});
  EXPECT_NEAR(glm::length(v), 1.0, kTol);
  EXPECT_GT(v.y, 0.0);  // up in the image
  EXPECT_GT(v.z, 0.0);  // toward the eye

  // The key grid's node nearest (pi/2, pi/3) points the same way to within half a step.
  const SphericalGrid key = keyLightGrid();
  const glm::dvec3 w = key.eyeVector(key.index(64, 42));
  EXPECT_GT(glm::dot(v, w), std::cos(key.step));
  EXPECT_NEAR(w.x, 0.0, kTol);
}

TEST(SphericalGrid, WorldVectorFollowsTheCameraFrame) {
  Camera camera;
  camera.position = {5.0, 0.0, 0.0};
  camera.focal_point = {0.0, 0.0, 0.0};
  camera.view_up = {0.0, 0.0, 1.0};
  const EyeFrame frame = eyeFrame(camera);
  expectNear(frame.back, {1.0, 0.0, 0.0});
  expectNear(frame.up, {0.0, 0.0, 1.0});

  const SphericalGrid grid = accessoryLightGrid(5);
  // Headlight: toward the eye.
  expectNear(grid.worldVector(grid.index(5, 0), frame), {1.0, 0.0, 0.0});
  // lon pi/2, lat pi/2: straight up in the image, i.e. the camera's view-up.
  expectNear(grid.worldVector(grid.index(48, 16), frame), frame.up);
  // lon 0, lat pi/2: image right.
  expectNear(grid.worldVector(grid.index(32, 16), frame), frame.right);
  // lon -pi, lat pi/2: image left.
  expectNear(grid.worldVector(grid.index(0, 16), frame), -frame.right);
}

TEST(SphericalGridBilinear, ExactAtNodes) {
  for (const SphericalGrid& grid : {keyLightGrid(), accessoryLightGrid(5)}) {
    const std::vector<float> slice = randomSlice(grid, 7);
    for (int k = 0; k < grid.size(); ++k)
      ASSERT_EQ(grid.bilinear(slice, grid.node(k)), static_cast<double>(slice[k])) << k;
  }
}

TEST(SphericalGridBilinear, LinearBetweenNodes) {
  const SphericalGrid grid = keyLightGrid(4);
  // Bilinear interpolation reproduces a + b lon + c lat + d lon lat exactly.
  auto f = [](double lon, double lat) { return 1.0 + 2.0 * lon - 3.0 * lat + 0.5 * lon * lat; };
  std::vector<float> slice(static_cast<std::size_t>(grid.size()));
  for (int k = 0; k < grid.size(); ++k) slice[k] = static_cast<float>(f(grid.node(k).lon, grid.node(k).lat));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> lon(0.0, kPi), lat(0.0, (grid.lat_count - 1) * grid.step);
  for (int trial = 0; trial < 200; ++trial) {
    const LonLat at{lon(rng), lat(rng)};
    EXPECT_NEAR(grid.bilinear(slice, at), f(at.lon, at.lat), 1e-5);
  }
  // Midway between two nodes along longitude: the mean of the two floats.
  const int a = grid.index(3, 2), b = grid.index(4, 2);
  const LonLat mid{(grid.node(a).lon + grid.node(b).lon) / 2, grid.node(a).lat};
  EXPECT_NEAR(grid.bilinear(slice, mid), (double(slice[a]) + double(slice[b])) / 2, 1e-12);
  // A quarter of the way along latitude.
  const int c = grid.index(3, 3);
  const LonLat quarter{grid.node(a).lon, grid.node(a).lat + grid.step / 4};
  EXPECT_NEAR(grid.bilinear(slice, quarter), 0.75 * slice[a] + 0.25 * slice[c], 1e-12);
}

TEST(SphericalGridBilinear, ClampsLatitudeAndNonWrappingLongitude) {
  const SphericalGrid grid = keyLightGrid(4);
  const std::vector<float> slice = randomSlice(grid, 11);
  const int last_row = grid.lat_count - 1;
  // Above the last latitude node (pi/3 itself, and beyond): the last row.
  EXPECT_EQ(grid.bilinear(slice, {grid.node(grid.index(5, 0)).lon, kPi / 3}), double(slice[grid.index(5, last_row)]));
  EXPECT_EQ(grid.bilinear(slice, {grid.node(grid.index(5, 0)).lon, 2.0}), double(slice[grid.index(5, last_row)]));
  // Longitude outside [0, pi] is clamped on the key grid (no wrap).
  EXPECT_EQ(grid.bilinear(slice, {-0.5, 0.0}), double(slice[grid.index(0, 0)]));
  EXPECT_EQ(grid.bilinear(slice, {4.0, 0.0}), double(slice[grid.index(grid.lon_count - 1, 0)]));
}

TEST(SphericalGridBilinear, WrapsAroundOnTheAccessoryGrid) {
  const SphericalGrid grid = accessoryLightGrid(5);
  const std::vector<float> slice = randomSlice(grid, 5);
  const double step = grid.step;
  for (int j : {0, 5, 16}) {
    const double lat = grid.node(grid.index(0, j)).lat;
    const double first = slice[grid.index(0, j)], last = slice[grid.index(63, j)];
    // Between the last node (pi - step) and the first (-pi == pi).
    EXPECT_NEAR(grid.bilinear(slice, {kPi - step / 2, lat}), (first + last) / 2, 1e-12);
    EXPECT_NEAR(grid.bilinear(slice, {-kPi - step / 4, lat}), 0.75 * first + 0.25 * last, 1e-12);
    // lon = pi is the node lon = -pi; whole turns do not matter.
    EXPECT_NEAR(grid.bilinear(slice, {kPi, lat}), first, 1e-12);
    const LonLat n = grid.node(grid.index(10, j));
    EXPECT_NEAR(grid.bilinear(slice, {n.lon + 6 * kPi, lat}), slice[grid.index(10, j)], 1e-12);
    EXPECT_NEAR(grid.bilinear(slice, {n.lon - 4 * kPi, lat}), slice[grid.index(10, j)], 1e-12);
  }
}

TEST(SphericalGridBilinear, RejectsBadInput) {
  const SphericalGrid grid = keyLightGrid(3);
  std::vector<float> slice(static_cast<std::size_t>(grid.size()) + 1, 0.0f);
  EXPECT_THROW(grid.bilinear(slice, {0.1, 0.1}), std::invalid_argument);
  slice.pop_back();
  EXPECT_THROW(grid.bilinear(slice, {std::numeric_limits<double>::quiet_NaN(), 0.1}), std::invalid_argument);
  // A NaN node with zero weight does not leak into an exact node read.
  slice[grid.index(1, 0)] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(grid.bilinear(slice, grid.node(grid.index(0, 0))), 0.0);
  EXPECT_TRUE(std::isnan(grid.bilinear(slice, {grid.step / 2, 0.0})));
}

TEST(GridArgmax, FirstMaximumWinsAndNaNIsSkipped) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  GridArgmax m = argmax({nan, 1.0f, 3.0f, nan, 3.0f, 2.0f});
  EXPECT_EQ(m.index, 2);
  EXPECT_EQ(m.value, 3.0f);
  m = argmax({-5.0f, -2.0f, -3.0f, -2.0f});
  EXPECT_EQ(m.index, 1);
  EXPECT_EQ(m.value, -2.0f);
  m = argmax({1.0f, nan, 7.0f});
  EXPECT_EQ(m.index, 2);
  m = argmax({4.0f});
  EXPECT_EQ(m.index, 0);
  EXPECT_THROW(argmax({}), std::invalid_argument);
  EXPECT_THROW(argmax({nan, nan}), std::invalid_argument);
}

TEST(GridArgmax, MatchesTheGridNodeOfAPeakedSlice) {
  const SphericalGrid grid = keyLightGrid();
  const int peak = grid.index(90, 30);
  std::vector<float> slice(static_cast<std::size_t>(grid.size()));
  const glm::dvec3 target = grid.eyeVector(peak);
  for (int k = 0; k < grid.size(); ++k) slice[k] = static_cast<float>(glm::dot(grid.eyeVector(k), target));
  EXPECT_EQ(argmax(slice).index, peak);
}

}  // namespace
}  // namespace keylight
