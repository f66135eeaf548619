// Landscape pictures of objective slices (viridis map, optimum cross, colour bar).

#include <keylight/planner/spherical_grid.h>
#include <keylight/plot/landscape_image.h>
#include <keylight/render/image_io.h>

#include <test_data.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace keylight {
namespace {

using Rgb = std::array<int, 3>;

class LandscapeImage : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::scratchDir("landscape"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes and reads back; pixel(x, y) then gives 8-bit RGB.
  void write(const SphericalGrid& grid, const std::vector<float>& slice, int optimum, int cell) {
    const auto file = dir_ / "landscape.png";
    writeLandscapePng(file, grid, slice, optimum, cell);
    image_ = readImage(file);
    ASSERT_EQ(image_.channels.size(), 3u);
  }
  Rgb pixel(int x, int y) const {
    Rgb c{};
    for (int k = 0; k < 3; ++k)
      c[k] = static_cast<int>(
          std::lround(255.0f * image_.pixels[(static_cast<std::size_t>(y) * image_.width + x) * 3 + k]));
    return c;
  }

  std::filesystem::path dir_;
  ImageData image_;
};

Rgb toRgb(std::array<std::uint8_t, 3> c) { return {c[0], c[1], c[2]}; }

// Distance from node (40, 20): a single peak there, the minimum at the far corner.
std::vector<float> peakedSlice(const SphericalGrid& grid) {
  std::vector<float> slice(static_cast<std::size_t>(grid.size()));
  for (int k = 0; k < grid.size(); ++k) {
    const double di = grid.lonIndex(k) - 40.0, dj = grid.latIndex(k) - 20.0;
    slice[k] = static_cast<float>(3.0 - 0.01 * (di * di + dj * dj));
  }
  return slice;
}

TEST(Viridis, EndsAndMiddleOfTheTable) {
  EXPECT_EQ(toRgb(viridis8(0.0)), (Rgb{68, 1, 84}));
  EXPECT_EQ(toRgb(viridis8(1.0)), (Rgb{253, 231, 37}));
  EXPECT_EQ(toRgb(viridis8(-3.0)), (Rgb{68, 1, 84}));
  EXPECT_EQ(toRgb(viridis8(7.0)), (Rgb{253, 231, 37}));
  const Rgb mid = toRgb(viridis8(0.5));  // teal: green dominant, red low
  EXPECT_NEAR(mid[0], 33, 2);
  EXPECT_NEAR(mid[1], 145, 2);
  EXPECT_NEAR(mid[2], 140, 2);
}

TEST_F(LandscapeImage, SizeFollowsTheGridAndCellSize) {
  const SphericalGrid grid = keyLightGrid();
  const std::vector<float> slice = peakedSlice(grid);
  write(grid, slice, argmax(slice).index, 4);
  EXPECT_EQ(image_.width, (129 + 5) * 4);
  EXPECT_EQ(image_.height, (43 + 2) * 4);
  write(grid, slice, -1, 1);
  EXPECT_EQ(image_.width, 134);
  EXPECT_EQ(image_.height, 45);
}

TEST_F(LandscapeImage, OptimumCrossMinAndMaxColours) {
  const SphericalGrid grid = keyLightGrid();
  const std::vector<float> slice = peakedSlice(grid);
  const GridArgmax best = argmax(slice);
  ASSERT_EQ(best.index, grid.index(40, 20));
  const int c = 8;
  write(grid, slice, best.index, c);

  const int x0 = (1 + 40) * c, y0 = (1 + 20) * c;  // top-left pixel of the optimum cell
  const Rgb centre = pixel(x0 + c / 2, y0 + c / 2);
  for (int k = 0; k < 3; ++k) EXPECT_GE(centre[k], 250) << k;
  // The cross has a black outline just past the end of its arm (2c pixels long).
  EXPECT_EQ(pixel(x0 + c / 2 + 2 * c + 1, y0 + c / 2), (Rgb{0, 0, 0}));
  // The optimum cell's corner is outside the cross and shows the top colour.
  EXPECT_EQ(pixel(x0, y0), (Rgb{253, 231, 37}));
  // The minimum is the far corner node (128, 42): the bottom colour.
  EXPECT_EQ(pixel((1 + 128) * c + c / 2, (1 + 42) * c + c / 2), (Rgb{68, 1, 84}));
  // Black border, and colour bar with the maximum on top and the minimum at the bottom.
  EXPECT_EQ(pixel(0, 0), (Rgb{0, 0, 0}));
  EXPECT_EQ(pixel(c / 2, image_.height / 2), (Rgb{0, 0, 0}));
  EXPECT_EQ(pixel(image_.width - 1, image_.height - 1), (Rgb{0, 0, 0}));
  const int bar_x = (129 + 2) * c + c;
  EXPECT_EQ(pixel(bar_x, c), (Rgb{253, 231, 37}));
  EXPECT_EQ(pixel(bar_x, (1 + 43) * c - 1), (Rgb{68, 1, 84}));
  // Gap between the map and the bar stays black.
  EXPECT_EQ(pixel((129 + 1) * c + c / 2, image_.height / 2), (Rgb{0, 0, 0}));
}

TEST_F(LandscapeImage, LatitudeZeroIsTheTopRowAndLongitudeRunsRight) {
  const SphericalGrid grid = keyLightGrid(4);  // 17 x 6
  const int c = 3;
  std::vector<float> by_lat(static_cast<std::size_t>(grid.size())), by_lon(by_lat.size());
  for (int k = 0; k < grid.size(); ++k) {
    by_lat[k] = static_cast<float>(grid.latIndex(k));
    by_lon[k] = static_cast<float>(10.0 * grid.lonIndex(k));
  }
  write(grid, by_lat, -1, c);
  for (int j = 0; j < grid.lat_count; ++j)
    for (int i = 0; i < grid.lon_count; ++i)
      EXPECT_EQ(pixel((1 + i) * c + 1, (1 + j) * c + 1), toRgb(viridis8(j / double(grid.lat_count - 1))))
          << i << " " << j;
  write(grid, by_lon, -1, c);
  for (int j = 0; j < grid.lat_count; ++j)
    for (int i = 0; i < grid.lon_count; ++i)
      EXPECT_EQ(pixel((1 + i) * c + 1, (1 + j) * c + 1), toRgb(viridis8(i / double(grid.lon_count - 1))))
          << i << " " << j;
}

TEST_F(LandscapeImage, FlatSliceNaNCellsAndCrossAtTheEdge) {
  const SphericalGrid grid = accessoryLightGrid(3);  // 16 x 5
  const int c = 4;
  std::vector<float> slice(static_cast<std::size_t>(grid.size()), 0.25f);
  slice[grid.index(7, 3)] = std::numeric_limits<float>::quiet_NaN();
  // Optimum on the pole row: the cross is clipped to the map, the border stays black.
  write(grid, slice, grid.index(0, 0), c);
  EXPECT_EQ(pixel((1 + 7) * c + 1, (1 + 3) * c + 1), (Rgb{128, 128, 128}));
  EXPECT_EQ(pixel((1 + 12) * c + 1, (1 + 2) * c + 1), toRgb(viridis8(0.5)));
  const Rgb centre = pixel(c + c / 2, c + c / 2);
  for (int k = 0; k < 3; ++k) EXPECT_GE(centre[k], 250);
  for (int x = 0; x < image_.width; ++x)
    for (int y = 0; y < c; ++y) ASSERT_EQ(pixel(x, y), (Rgb{0, 0, 0})) << x << " " << y;
}

TEST_F(LandscapeImage, RejectsBadArguments) {
  const SphericalGrid grid = keyLightGrid(3);
  const std::vector<float> slice(static_cast<std::size_t>(grid.size()), 1.0f);
  const auto file = dir_ / "bad.png";
  EXPECT_THROW(writeLandscapePng(file, grid, std::vector<float>(3, 1.0f), -1), std::invalid_argument);
  EXPECT_THROW(writeLandscapePng(file, grid, slice, grid.size()), std::invalid_argument);
  EXPECT_THROW(writeLandscapePng(file, grid, slice, -2), std::invalid_argument);
  EXPECT_THROW(writeLandscapePng(file, grid, slice, 0, 0), std::invalid_argument);
  EXPECT_THROW(writeLandscapePng(file, grid, slice, 0, 65), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(file));
}

}  // namespace
}  // namespace keylight
