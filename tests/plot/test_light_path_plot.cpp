// The light-path figure (docs/plotting.md): files, sizes, where the key light is drawn,
// the layout helpers, and the failure behaviour.

#include <keylight/planner/spherical_grid.h>
#include <keylight/plot/light_path_plot.h>
#include <keylight/render/image_io.h>

#include <test_data.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace keylight {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180.0;

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0));
}

// An orbit of `frames` frames around world +Y (camera 20 degrees above the equator, 120
// degrees of azimuth), with the key light moving smoothly in the eye frame and a search
// volume whose per-frame optimum wanders around the path; nodes with longitude > 160 and
// latitude > 40 degrees are forbidden (NaN).
struct Synthetic {
  LightPath path;
  SearchVolume volume;
};

Synthetic syntheticOrbit(int frames = 60, int grid_level = 7) {
  Synthetic s;
  LightPath& p = s.path;
  p.scene = "scenes/synthetic-orbit.json";
  p.fps = 30.0;
  p.continuity = "c1";
  p.bound_frame = "world";
  p.max_speed_deg_s = 60.0;
  p.bound_source = "user";
  p.slowest_feasible_speed_deg_s = 41.0;
  p.grid = keyLightGrid(grid_level);
  p.search_volume = "synthetic.volume.json";
  SearchVolume& v = s.volume;
  v.grid = p.grid;
  v.first_frame = 0;
  v.frame_count = frames;
  v.value.resize(static_cast<std::size_t>(frames) * v.grid.size());
  for (int k = 0; k < frames; ++k) {
    const double t = frames > 1 ? static_cast<double>(k) / (frames - 1) : 0.0;
    LightPathFrame f;
    f.frame = k;
    f.time_s = k / p.fps;
    const double az = (-60.0 + 120.0 * t) * kDeg, el = 20.0 * kDeg;
    f.camera.position = 4.0 * glm::dvec3(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
    f.camera.focal_point = {0.0, 0.0, 0.0};
    f.camera.view_up = {0.0, 1.0, 0.0};
    const EyeFrame eye = eyeFrame(f.camera);
    const LonLat target{(80.0 + 40.0 * t + 14.0 * std::sin(3.0 * std::numbers::pi * t)) * kDeg,
                        (28.0 + 14.0 * std::sin(std::numbers::pi * t) + 6.0 * std::cos(5.0 * t)) * kDeg};
    const glm::dvec3 target_eye = eyeVectorFromLonLat(target);
    float* slice = v.value.data() + static_cast<std::size_t>(k) * v.grid.size();
    for (int n = 0; n < v.grid.size(); ++n) {
      const LonLat d = v.grid.node(n);
      if (d.lon > 160.0 * kDeg && d.lat > 40.0 * kDeg) {
        slice[n] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const double a = angleBetween(v.grid.eyeVector(n), target_eye) / (25.0 * kDeg);
      slice[n] = static_cast<float>(0.2 + std::exp(-0.5 * a * a) + 0.05 * std::cos(3.0 * d.lon));
    }
    const std::vector<float> values(slice, slice + v.grid.size());
    const GridArgmax best = argmax(values);
    f.optimum_node = best.index;
    f.optimum = v.grid.node(best.index);
    f.optimum_world = worldFromEye(eye, eyeVectorFromLonLat(f.optimum));
    f.optimum_value = best.value;
    // The planned path: smooth, lagging behind the optimum.
    f.key = {(78.0 + 42.0 * t) * kDeg, (30.0 + 12.0 * std::sin(std::numbers::pi * t)) * kDeg};
    f.key_world = worldFromEye(eye, eyeVectorFromLonLat(f.key));
    const int li = static_cast<int>(std::lround((f.key.lon - v.grid.lon_min) / v.grid.step));
    const int lj = static_cast<int>(std::lround((f.key.lat - v.grid.lat_min) / v.grid.step));
    f.key_node = v.grid.index(li, lj);
    f.key_node_direction = v.grid.node(f.key_node);
    f.key_value = values[f.key_node];
    f.key_value_smoothed = v.grid.bilinear(values, f.key);
    p.total_value += f.key_value;
    p.independent_total_value += f.optimum_value;
    p.frames.push_back(f);
  }
  return s;
}

std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::size_t fileCount(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

struct Px {
  double r, g, b;
};

class LightPathPlot : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::scratchDir("light-path-plot"); }
  void TearDown() override { fs::remove_all(dir_); }

  void load(const fs::path& png) {
    image_ = readImage(png);
    ASSERT_GE(image_.channels.size(), 3u);
  }
  Px pixel(int x, int y) const {
    const std::size_t nc = image_.channels.size();
    const std::size_t i = (static_cast<std::size_t>(y) * image_.width + x) * nc;
    return {image_.pixels[i], image_.pixels[i + 1], image_.pixels[i + 2]};
  }
  static bool red(const Px& p) { return p.r > 0.7 && p.g < 0.3 && p.b < 0.3; }
  // Whether some pixel within radius (pixels) of (x, y) satisfies pred.
  template <class Pred>
  bool near(double x, double y, int radius, Pred pred) const {
    const int cx = static_cast<int>(std::floor(x)), cy = static_cast<int>(std::floor(y));
    for (int yy = cy - radius; yy <= cy + radius; ++yy)
      for (int xx = cx - radius; xx <= cx + radius; ++xx)
        if (xx >= 0 && yy >= 0 && xx < image_.width && yy < image_.height && pred(pixel(xx, yy))) return true;
    return false;
  }

  fs::path dir_;
  ImageData image_;
};

TEST_F(LightPathPlot, WritesPngAndSvgOfTheRequestedSize) {
  const Synthetic s = syntheticOrbit();
  LightPathPlotOptions options;
  options.width = 1200;
  options.height = 900;
  const fs::path png = dir_ / "path.png", svg = dir_ / "path.svg";
  writeLightPathPlot(s.path, &s.volume, png, svg, options);
  ASSERT_TRUE(fs::exists(png));
  ASSERT_TRUE(fs::exists(svg));
  EXPECT_GT(fs::file_size(png), 10000u);
  load(png);
  EXPECT_EQ(image_.width, 1200);
  EXPECT_EQ(image_.height, 900);
  const std::string text = slurp(svg);
  EXPECT_EQ(text.rfind("<?xml", 0), 0u);
  EXPECT_NE(text.find("<svg"), std::string::npos);
  EXPECT_NE(text.find("width=\"1200"), std::string::npos);
  EXPECT_NE(text.find("height=\"900"), std::string::npos);
  EXPECT_NE(text.find("<image"), std::string::npos);  // the heat maps
  EXPECT_NE(text.find("</svg>"), std::string::npos);
  EXPECT_EQ(fileCount(dir_), 2u);  // no temporary files left
}

TEST_F(LightPathPlot, EmptyOutputPathSkipsThatFile) {
  const Synthetic s = syntheticOrbit(10, 5);
  writeLightPathPlot(s.path, &s.volume, dir_ / "only.png", {});
  writeLightPathPlot(s.path, &s.volume, {}, dir_ / "only.svg");
  EXPECT_TRUE(fs::exists(dir_ / "only.png"));
  EXPECT_TRUE(fs::exists(dir_ / "only.svg"));
  EXPECT_EQ(fileCount(dir_), 2u);
}

TEST_F(LightPathPlot, KeyLightIsRedWhereTheSphereProjectsIt) {
  // Every frame's key light at one world direction, the optimum elsewhere; a fixed view
  // from +Z with the scene's up +Y, so the projection is known: x = v.x, y = v.y.
  Synthetic s = syntheticOrbit(30, 5);
  const glm::dvec3 key = glm::normalize(glm::dvec3(0.5, 0.4, 0.77));
  for (LightPathFrame& f : s.path.frames) {
    f.key_world = key;
    f.optimum_world = glm::normalize(glm::dvec3(-0.6, -0.3, 0.74));
  }
  LightPathPlotOptions options;
  options.sphere_view = {0.0, 0.0, 2.0};
  const detail::SphereView view = detail::lightPathSphereView(s.path, options);
  EXPECT_FALSE(view.automatic);
  EXPECT_NEAR(glm::length(view.toward_viewer - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(view.up - glm::dvec3(0, 1, 0)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(view.right - glm::dvec3(1, 0, 0)), 0.0, 1e-12);
  const detail::SpherePoint p = detail::projectOnSphere(view, key);
  EXPECT_NEAR(p.x, key.x, 1e-12);
  EXPECT_NEAR(p.y, key.y, 1e-12);
  EXPECT_TRUE(p.front);
  EXPECT_FALSE(detail::projectOnSphere(view, -key).front);

  const fs::path png = dir_ / "fixed.png";
  writeLightPathPlot(s.path, &s.volume, png, {}, options);
  load(png);
  const auto layout = detail::lightPathPlotLayout(options, 6);
  const double x = layout.sphere_cx + layout.sphere_radius * p.x, y = layout.sphere_cy - layout.sphere_radius * p.y;
  EXPECT_TRUE(near(x, y, 2, red)) << "no red at " << x << ", " << y;
  // The mirrored place (no light there) is not red, so the test can tell.
  EXPECT_FALSE(near(layout.sphere_cx - layout.sphere_radius * p.x, y, 2, red));
  const detail::SpherePoint o = detail::projectOnSphere(view, s.path.frames[0].optimum_world);
  EXPECT_TRUE(near(layout.sphere_cx + layout.sphere_radius * o.x, layout.sphere_cy - layout.sphere_radius * o.y, 1,
                   [](const Px& q) { return q.r > 0.95 && q.g > 0.95 && q.b > 0.95; }));
}

TEST_F(LightPathPlot, SlicesShowTheKeyRedTheOptimumWhiteAndForbiddenNodesGrey) {
  const Synthetic s = syntheticOrbit();
  const fs::path png = dir_ / "slices.png";
  writeLightPathPlot(s.path, &s.volume, png, {});
  load(png);
  const std::vector<std::size_t> sampled = detail::sampledSliceFrames(s.path, &s.volume, 6);
  ASSERT_EQ(sampled.size(), 6u);
  const auto layout = detail::lightPathPlotLayout({}, 6);
  ASSERT_EQ(layout.slice_plots.size(), 6u);
  for (std::size_t k = 0; k < sampled.size(); ++k) {
    const LightPathFrame& f = s.path.frames[sampled[k]];
    const detail::PlotRect& r = layout.slice_plots[k];
    const glm::dvec2 key = detail::slicePixel(r, s.volume.grid, f.key);
    EXPECT_TRUE(near(key.x, key.y, 1, red)) << "slice " << k;
    const glm::dvec2 opt = detail::slicePixel(r, s.volume.grid, f.optimum);
    if (glm::length(opt - key) > 20.0) {  // the ring, 6.5 px around the optimum
      EXPECT_TRUE(near(opt.x + 6.5, opt.y, 1, [](const Px& q) { return q.r > 0.9 && q.g > 0.9 && q.b > 0.9; }))
          << "slice " << k;
    }
    const glm::dvec2 nan = detail::slicePixel(r, s.volume.grid, {176.0 * kDeg, 55.0 * kDeg});
    const Px g = pixel(static_cast<int>(nan.x), static_cast<int>(nan.y));
    EXPECT_NEAR(g.r, 128.0 / 255.0, 1e-3);
    EXPECT_NEAR(g.g, 128.0 / 255.0, 1e-3);
    EXPECT_NEAR(g.b, 128.0 / 255.0, 1e-3);
  }
}

TEST_F(LightPathPlot, NullVolumeStillPlotsWithoutHeatMaps) {
  const Synthetic s = syntheticOrbit();
  const fs::path png = dir_ / "novolume.png", svg = dir_ / "novolume.svg";
  writeLightPathPlot(s.path, nullptr, png, svg);
  load(png);
  EXPECT_EQ(image_.width, 1500);
  EXPECT_EQ(image_.height, 1100);
  EXPECT_GT(fs::file_size(svg), 1000u);
  EXPECT_EQ(slurp(svg).find("<image"), std::string::npos);
  // Below its legend, panel 2 holds only grey text on white: no coloured pixel.
  const auto layout = detail::lightPathPlotLayout({}, 0);
  EXPECT_TRUE(layout.slice_plots.empty());
  int coloured = 0;
  for (int y = static_cast<int>(layout.sampled_slices.y + 70);
       y < static_cast<int>(layout.sampled_slices.y + layout.sampled_slices.h) - 2; ++y)
    for (int x = static_cast<int>(layout.sampled_slices.x + 2);
         x < static_cast<int>(layout.sampled_slices.x + layout.sampled_slices.w) - 2; ++x) {
      const Px q = pixel(x, y);
      if (std::max({q.r, q.g, q.b}) - std::min({q.r, q.g, q.b}) > 0.05) ++coloured;
    }
  EXPECT_EQ(coloured, 0);
  // With the volume, the same area is full of colour.
  writeLightPathPlot(s.path, &s.volume, png, {});
  load(png);
  coloured = 0;
  for (int y = static_cast<int>(layout.sampled_slices.y + 70);
       y < static_cast<int>(layout.sampled_slices.y + layout.sampled_slices.h) - 2; ++y)
    for (int x = static_cast<int>(layout.sampled_slices.x + 2);
         x < static_cast<int>(layout.sampled_slices.x + layout.sampled_slices.w) - 2; ++x) {
      const Px q = pixel(x, y);
      if (std::max({q.r, q.g, q.b}) - std::min({q.r, q.g, q.b}) > 0.05) ++coloured;
    }
  EXPECT_GT(coloured, 100000);
}

TEST_F(LightPathPlot, MissingFolderThrowsAndLeavesNoFile) {
  const Synthetic s = syntheticOrbit(10, 5);
  const fs::path png = dir_ / "missing" / "plot.png", svg = dir_ / "plot.svg";
  try {
    writeLightPathPlot(s.path, &s.volume, png, svg);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(png.string() + ": ", 0), 0u) << e.what();
  }
  EXPECT_EQ(fileCount(dir_), 0u);  // the SVG, whose folder exists, was not written either

  // The second file's "folder" is a regular file: the first one is not left behind.
  { std::ofstream(dir_ / "not-a-folder") << "x"; }
  EXPECT_THROW(writeLightPathPlot(s.path, &s.volume, dir_ / "a.png", dir_ / "not-a-folder" / "a.svg"),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(dir_ / "a.png"));
  EXPECT_EQ(fileCount(dir_), 1u);
}

TEST_F(LightPathPlot, InvalidOptionsThrow) {
  const Synthetic s = syntheticOrbit(5, 5);
  LightPathPlotOptions small;
  small.width = 100;
  EXPECT_THROW(writeLightPathPlot(s.path, &s.volume, dir_ / "x.png", {}, small), std::invalid_argument);
  LightPathPlotOptions slices;
  slices.slice_count = 0;
  EXPECT_THROW(writeLightPathPlot(s.path, &s.volume, dir_ / "x.png", {}, slices), std::invalid_argument);
  LightPathPlotOptions view;
  view.sphere_view = {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0};
  EXPECT_THROW(writeLightPathPlot(s.path, &s.volume, dir_ / "x.png", {}, view), std::invalid_argument);
  EXPECT_EQ(fileCount(dir_), 0u);
}

TEST_F(LightPathPlot, DegeneratePathsPlot) {
  LightPath empty;
  writeLightPathPlot(empty, nullptr, dir_ / "empty.png", dir_ / "empty.svg");
  EXPECT_GT(fs::file_size(dir_ / "empty.png"), 0u);
  Synthetic one = syntheticOrbit(1, 5);
  one.path.frames[0].key_world = {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0};
  writeLightPathPlot(one.path, &one.volume, dir_ / "one.png", dir_ / "one.svg");
  load(dir_ / "one.png");
  EXPECT_EQ(image_.width, 1500);
  // A volume whose frames do not overlap the path's, and one that is inconsistent.
  Synthetic s = syntheticOrbit(10, 5);
  s.volume.first_frame = 100;
  writeLightPathPlot(s.path, &s.volume, dir_ / "apart.png", {});
  s.volume.value.pop_back();
  writeLightPathPlot(s.path, &s.volume, dir_ / "bad.png", {});
  EXPECT_TRUE(fs::exists(dir_ / "bad.png"));
}

TEST(LightPathPlotDetail, SlicePixelCentresCellsOnNodes) {
  const SphericalGrid g = keyLightGrid(5);
  const detail::PlotRect r{100.0, 50.0, 330.0, 110.0};
  const glm::dvec2 first = detail::slicePixel(r, g, g.node(0));
  EXPECT_NEAR(first.x, r.x + r.w / (2.0 * g.lon_count), 1e-9);
  EXPECT_NEAR(first.y, r.y + r.h - r.h / (2.0 * g.lat_count), 1e-9);
  const glm::dvec2 last = detail::slicePixel(r, g, g.node(g.size() - 1));
  EXPECT_NEAR(last.x, r.x + r.w - r.w / (2.0 * g.lon_count), 1e-9);
  EXPECT_NEAR(last.y, r.y + r.h / (2.0 * g.lat_count), 1e-9);
  // Latitude grows upward, longitude to the right.
  EXPECT_LT(detail::slicePixel(r, g, {1.0, 0.8}).y, detail::slicePixel(r, g, {1.0, 0.2}).y);
  EXPECT_GT(detail::slicePixel(r, g, {2.0, 0.5}).x, detail::slicePixel(r, g, {1.0, 0.5}).x);
}

TEST(LightPathPlotDetail, AutomaticSphereViewFacesThePath) {
  // Clustered key lights: looking from their mean puts that mean at the disc's centre.
  const Synthetic s = syntheticOrbit();
  const detail::SphereView v = detail::lightPathSphereView(s.path, {});
  EXPECT_TRUE(v.automatic);
  glm::dvec3 mean(0.0);
  for (const LightPathFrame& f : s.path.frames) mean += glm::normalize(f.key_world);
  const detail::SpherePoint c = detail::projectOnSphere(v, mean);
  EXPECT_NEAR(c.x, 0.0, 1e-9);
  EXPECT_NEAR(c.y, 0.0, 1e-9);
  for (const LightPathFrame& f : s.path.frames) EXPECT_TRUE(detail::projectOnSphere(v, f.key_world).front);
  EXPECT_NEAR(glm::dot(v.right, v.up), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(v.right, v.toward_viewer), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(glm::cross(v.right, v.up) - v.toward_viewer), 0.0, 1e-12);  // right-handed
  EXPECT_NEAR(glm::length(v.pole - glm::dvec3(0, 1, 0)), 0.0, 1e-12);

  // Key lights all around the equator (a full orbit): the mean vanishes and the view is
  // along the orbit axis, from the scene's up side.
  LightPath orbit;
  for (int k = 0; k < 72; ++k) {
    LightPathFrame f;
    f.frame = k;
    const double a = 5.0 * k * kDeg;
    f.camera.position = {3.0 * std::sin(a + 0.3), 0.0, 3.0 * std::cos(a + 0.3)};
    f.key_world = {std::sin(a), 0.0, std::cos(a)};
    orbit.frames.push_back(f);
  }
  const detail::SphereView w = detail::lightPathSphereView(orbit, {});
  EXPECT_NEAR(glm::length(w.toward_viewer - glm::dvec3(0, 1, 0)), 0.0, 1e-6);
  EXPECT_NEAR(glm::length(w.up), 1.0, 1e-12);
  EXPECT_NEAR(glm::dot(w.up, w.toward_viewer), 0.0, 1e-12);
}

TEST(LightPathPlotDetail, SampledSliceFramesAreSpreadEvenly) {
  Synthetic s = syntheticOrbit(60, 4);
  EXPECT_EQ(detail::sampledSliceFrames(s.path, &s.volume, 6), (std::vector<std::size_t>{0, 12, 24, 35, 47, 59}));
  EXPECT_EQ(detail::sampledSliceFrames(s.path, &s.volume, 1), (std::vector<std::size_t>{0}));
  EXPECT_TRUE(detail::sampledSliceFrames(s.path, nullptr, 6).empty());
  // A volume holding frames 10..29 only.
  SearchVolume part = s.volume;
  part.first_frame = 10;
  part.frame_count = 20;
  part.value.resize(static_cast<std::size_t>(20) * part.grid.size());
  const auto idx = detail::sampledSliceFrames(s.path, &part, 6);
  ASSERT_EQ(idx.size(), 6u);
  EXPECT_EQ(idx.front(), 10u);
  EXPECT_EQ(idx.back(), 29u);
  EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
  part.value.pop_back();
  EXPECT_TRUE(detail::sampledSliceFrames(s.path, &part, 6).empty());
}

TEST(LightPathPlotDetail, KeyLightStepsMeasureTheWorldAndEyeAngles) {
  LightPath p;
  p.fps = 30.0;
  for (int k = 0; k < 5; ++k) {
    LightPathFrame f;
    f.frame = 2 * k;  // every other frame: dt = 2/30 s
    const double a = 1.5 * k * kDeg;
    f.key_world = {std::sin(a), 0.0, std::cos(a)};
    f.key = {0.5, (10.0 + 3.0 * k) * kDeg};  // eye frame: 3 degrees a step along a meridian
    p.frames.push_back(f);
  }
  const auto world = detail::keyLightSteps(p, false);
  ASSERT_EQ(world.size(), 4u);
  for (const auto& s : world) {
    EXPECT_NEAR(s.step_deg, 1.5, 1e-9);
    EXPECT_NEAR(s.speed_deg_s, 1.5 * 15.0, 1e-7);
  }
  EXPECT_DOUBLE_EQ(world[0].frame_mid, 1.0);
  const auto eye = detail::keyLightSteps(p, true);
  for (const auto& s : eye) EXPECT_NEAR(s.step_deg, 3.0, 1e-9);
  // Without fps, time_s decides; equal times give no speed.
  p.fps = 0.0;
  for (auto& f : p.frames) f.time_s = 0.5 * f.frame;
  EXPECT_NEAR(detail::keyLightSteps(p, false)[0].speed_deg_s, 1.5, 1e-9);
  p.frames[1].time_s = p.frames[0].time_s;
  EXPECT_TRUE(std::isnan(detail::keyLightSteps(p, false)[0].speed_deg_s));
}

TEST(LightPathPlotDetail, NiceTicks) {
  EXPECT_EQ(detail::niceTicks(0.0, 180.0, 4, true), (std::vector<double>{0, 45, 90, 135, 180}));
  EXPECT_EQ(detail::niceTicks(0.0, 60.0, 4, true), (std::vector<double>{0, 15, 30, 45, 60}));
  const auto t = detail::niceTicks(0.13, 0.97, 5);
  ASSERT_EQ(t.size(), 4u);
  EXPECT_NEAR(t[0], 0.2, 1e-12);
  EXPECT_NEAR(t[3], 0.8, 1e-12);
  EXPECT_TRUE(detail::niceTicks(1.0, 1.0, 4).empty());
}

// The example figure of docs/plotting.md; KEYLIGHT_PLOT_EXAMPLE_DIR=docs/images/plot
// writes it there too.
TEST_F(LightPathPlot, ExampleFigure) {
  const Synthetic s = syntheticOrbit();
  writeLightPathPlot(s.path, &s.volume, dir_ / "example.png", dir_ / "example.svg");
  EXPECT_TRUE(fs::exists(dir_ / "example.png"));
  if (const char* out = std::getenv("KEYLIGHT_PLOT_EXAMPLE_DIR"); out && *out)
    writeLightPathPlot(s.path, &s.volume, fs::path(out) / "light-path.png", {});
}

}  // namespace
}  // namespace keylight
