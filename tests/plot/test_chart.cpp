// The chart kit: tick choice, the data-to-pixel mapping, the heat map's cells, and the
// writers' all-or-nothing files.

#include <keylight/plot/chart.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <vector>

namespace keylight::chart {
namespace {

namespace fs = std::filesystem;

TEST(Chart, LogTicksAreOneTwoFiveInsideTheRange) {
  EXPECT_EQ(logTicks(0.03, 3.0), (std::vector<double>{0.05, 0.1, 0.2, 0.5, 1.0, 2.0}));
  EXPECT_TRUE(logTicks(0.0, 3.0).empty());
  EXPECT_TRUE(logTicks(2.0, 1.0).empty());
}

TEST(Chart, TickLabelsCarryTheDecimalsOfTheStep) {
  const std::vector<double> ticks = niceTicks(0.0, 1.0, 4);
  ASSERT_GE(ticks.size(), 2u);
  EXPECT_EQ(tickLabel(0.25, ticks), "0.25");
  EXPECT_EQ(tickLabel(90.0, niceTicks(0.0, 180.0, 4, true)), "90");
}

TEST(Chart, AxesMapDataCornersToTheRectangle) {
  Axes a{{10.0, 20.0, 100.0, 50.0}, 0.0, 2.0, -1.0, 1.0};
  EXPECT_DOUBLE_EQ(a.px(0.0), 10.0);
  EXPECT_DOUBLE_EQ(a.px(2.0), 110.0);
  EXPECT_DOUBLE_EQ(a.py(-1.0), 70.0);  // y up: the lowest value at the bottom
  EXPECT_DOUBLE_EQ(a.py(1.0), 20.0);
  a.y_down = true;
  EXPECT_DOUBLE_EQ(a.py(-1.0), 20.0);
  Axes log{{0.0, 0.0, 300.0, 10.0}, -1.0, 2.0, 0.0, 1.0};  // decades 0.1 .. 100
  log.log_x = true;
  EXPECT_NEAR(log.px(1.0), 100.0, 1e-12);
  EXPECT_NEAR(log.px(10.0), 200.0, 1e-12);
}

// Pixel (x, y) of the figure's surface, 0xRRGGBB.
std::uint32_t pixel(const Figure& fig, int x, int y) {
  cairo_surface_t* s = cairo_get_target(fig.cr());
  cairo_surface_flush(s);
  const unsigned char* data = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  std::uint32_t word;
  std::memcpy(&word, data + y * stride + 4 * x, 4);
  return word & 0xffffffu;
}

std::uint32_t word(const Colour& c) {
  auto b = [](double v) { return static_cast<std::uint32_t>(std::lround(v * 255.0)); };
  return (b(c.r) << 16) | (b(c.g) << 8) | b(c.b);
}

TEST(Chart, HeatMapPaintsEachNodeAtItsDirectionWithItsValue) {
  SphericalGrid grid;  // lon 0, 90, 180 deg; lat 0, 90 deg
  grid.lon_max = std::numbers::pi, grid.lat_max = std::numbers::pi / 2, grid.step = std::numbers::pi / 2;
  grid.lon_count = 3, grid.lat_count = 2;
  std::vector<float> v = {0.0f, 0.5f, 1.0f, 1.0f, std::numeric_limits<float>::quiet_NaN(), 0.0f};
  Figure fig(60, 40);
  const Axes a{{0.0, 0.0, 60.0, 40.0}, -45.0, 225.0, -45.0, 135.0, false, true};  // 20 px per node
  heatMap(fig.pen(), a, grid, v, 0.0, 1.0);
  EXPECT_EQ(pixel(fig, 10, 10), word(viridis(0.0)));
  EXPECT_EQ(pixel(fig, 30, 10), word(viridis(0.5)));
  EXPECT_EQ(pixel(fig, 50, 10), word(viridis(1.0)));
  EXPECT_EQ(pixel(fig, 30, 30), word(kMissing));  // NaN
}

TEST(Chart, AFailedDrawingLeavesNoFile) {
  const fs::path dir = fs::temp_directory_path() / "keylight-chart-test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path png = dir / "f.png", svg = dir / "f.svg";
  const Drawing fails = [](cairo_t*) { throw std::runtime_error("drawing failed"); };
  EXPECT_THROW(writePng(png, 40, 30, fails), std::runtime_error);
  EXPECT_THROW(writeSvg(svg, 40, 30, fails), std::runtime_error);
  EXPECT_TRUE(fs::is_empty(dir));
  writePng(png, 40, 30, [](cairo_t* cr) { cairo_paint(cr); });
  std::ifstream in(png, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_THROW(writePng(dir / "no-such-folder" / "f.png", 40, 30, [](cairo_t*) {}), std::runtime_error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace keylight::chart
