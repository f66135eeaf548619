#include <keylight/plot/chart.h>
#include <keylight/plot/light_path_plot.h>

#include <keylight/plot/landscape_image.h>
#include <keylight/render/atomic_file.h>

#include <cairo-svg.h>
#include <cairo.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>

namespace keylight {
namespace detail {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kRadPerDeg = kPi / 180.0;
constexpr double kDegPerRad = 180.0 / kPi;

bool finite3(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Normalised v, or fallback when v is (near) zero or not finite.
glm::dvec3 unitOr(const glm::dvec3& v, const glm::dvec3& fallback) {
  const double n = glm::length(v);
  return finite3(v) && n > 1e-12 ? v / n : fallback;
}

double angleDeg(const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 ua = unitOr(a, {0, 0, 0}), ub = unitOr(b, {0, 0, 0});
  // atan2 of |a x b| and a.b: accurate for small angles too.
  return std::atan2(glm::length(glm::cross(ua, ub)), glm::dot(ua, ub)) * kDegPerRad;
}

glm::dvec3 cameraDirection(const Camera& camera) {
  return unitOr(camera.position - camera.focal_point, {0.0, 0.0, 1.0});
}

// Eigenvector of the smallest eigenvalue of a symmetric positive semi-definite 3x3
// matrix (rows), by power iteration on trace * I - M.
glm::dvec3 smallestEigenvector(const glm::dvec3 m[3]) {
  const double tr = m[0].x + m[1].y + m[2].z + 1e-9;
  glm::dvec3 a[3] = {-m[0], -m[1], -m[2]};
  a[0].x += tr;
  a[1].y += tr;
  a[2].z += tr;
  glm::dvec3 v = glm::normalize(glm::dvec3(0.31, 0.83, 0.47));
  for (int it = 0; it < 200; ++it) {
    const glm::dvec3 w{glm::dot(a[0], v), glm::dot(a[1], v), glm::dot(a[2], v)};
    const double n = glm::length(w);
    if (!(n > 1e-15)) break;
    v = w / n;
  }
  return v;
}

}  // namespace

std::vector<double> niceTicks(double lo, double hi, int target, bool angles) {
  return chart::niceTicks(lo, hi, target, angles);
}

LightPathPlotLayout lightPathPlotLayout(const LightPathPlotOptions& options, int slice_count) {
  const double W = options.width, H = options.height;
  const double u = std::min(W / 1500.0, H / 1100.0);
  const double m = 14.0 * u;
  LightPathPlotLayout l;
  l.title = {0.0, 0.0, W, 84.0 * u};
  const double top = l.title.h;
  const double split = top + 0.47 * (H - top);
  const double col = std::round(0.6 * W);
  l.key_per_frame = {m, top, col - 1.5 * m, split - top - 0.5 * m};
  l.sphere_path = {col, top, W - col - m, split - top - 0.5 * m};
  l.sampled_slices = {m, split + 0.5 * m, W - 2.0 * m, H - split - 1.5 * m};

  // Panel 1: three stacked plots sharing the frame axis (heights 1 : 1 : 0.75).
  {
    const PlotRect& p = l.key_per_frame;
    const double x0 = p.x + 70.0 * u, x1 = p.x + p.w - 16.0 * u;
    const double y0 = p.y + 60.0 * u, y1 = p.y + p.h - 42.0 * u;
    const double gap = 10.0 * u;
    const double unit = (y1 - y0 - 2.0 * gap) / 2.75;
    l.lon_plot = {x0, y0, x1 - x0, unit};
    l.lat_plot = {x0, y0 + unit + gap, x1 - x0, unit};
    l.speed_plot = {x0, y0 + 2.0 * (unit + gap), x1 - x0, 0.75 * unit};
  }
  // Panel 3: the disc, with two lines of notes below it.
  {
    const PlotRect& p = l.sphere_path;
    const double y0 = p.y + 62.0 * u, y1 = p.y + p.h - 44.0 * u;
    l.sphere_radius = std::max(10.0, 0.5 * std::min(p.w - 60.0 * u, y1 - y0));
    l.sphere_cx = p.x + 0.5 * p.w;
    l.sphere_cy = 0.5 * (y0 + y1);
  }
  // Panel 2: a grid of slice plots (up to 3 per row for 6 or fewer), the colour bar at
  // the right. Plot rectangles are whole pixels so that the heat maps are crisp.
  {
    const PlotRect& p = l.sampled_slices;
    const int n = std::max(1, slice_count);
    const int cols = n <= 3 ? n : (n + 1) / 2;
    const int rows = (n + cols - 1) / cols;
    const double x0 = p.x + 24.0 * u, x1 = p.x + p.w - 96.0 * u;
    const double y0 = p.y + 60.0 * u, y1 = p.y + p.h - 26.0 * u;
    const double cw = (x1 - x0) / cols, ch = (y1 - y0) / rows;
    for (int k = 0; k < slice_count; ++k) {
      const int r = k / cols, c = k % cols;
      const double cx0 = x0 + c * cw + 46.0 * u, cx1 = x0 + (c + 1) * cw - 14.0 * u;
      const double cy0 = y0 + r * ch + 22.0 * u, cy1 = y0 + (r + 1) * ch - 22.0 * u;
      PlotRect s;
      s.x = std::round(cx0);
      s.y = std::round(cy0);
      s.w = std::max(1.0, std::round(cx1 - cx0));
      s.h = std::max(1.0, std::round(std::min(cy1 - cy0, 0.62 * (cx1 - cx0))));
      l.slice_plots.push_back(s);
    }
    l.colour_bar = {std::round(x1 + 22.0 * u), std::round(y0 + 8.0 * u), std::max(1.0, std::round(16.0 * u)),
                    std::max(1.0, std::round(y1 - y0 - 30.0 * u))};
  }
  return l;
}

namespace {
struct SliceAxes {
  double lon0, lon1, lat0, lat1;  // degrees at the plot's edges
};
SliceAxes sliceAxes(const SphericalGrid& grid) {
  const double s = grid.step * kDegPerRad;
  const double lon_first = grid.lon_min * kDegPerRad, lat_first = grid.lat_min * kDegPerRad;
  return {lon_first - 0.5 * s, lon_first + (std::max(grid.lon_count, 1) - 0.5) * s, lat_first - 0.5 * s,
          lat_first + (std::max(grid.lat_count, 1) - 0.5) * s};
}
}  // namespace

glm::dvec2 slicePixel(const PlotRect& plot, const SphericalGrid& grid, LonLat direction) {
  const SliceAxes a = sliceAxes(grid);
  const double lon = direction.lon * kDegPerRad, lat = direction.lat * kDegPerRad;
  return {plot.x + (lon - a.lon0) / (a.lon1 - a.lon0) * plot.w,
          plot.y + plot.h - (lat - a.lat0) / (a.lat1 - a.lat0) * plot.h};
}

SphereView lightPathSphereView(const LightPath& path, const LightPathPlotOptions& options) {
  SphereView v;
  glm::dvec3 up_sum(0.0), key_sum(0.0), cam_sum(0.0);
  int n = 0;
  for (const LightPathFrame& f : path.frames) {
    if (finite3(f.camera.view_up)) up_sum += unitOr(f.camera.view_up, {0, 0, 0});
    if (!finite3(f.key_world)) continue;
    key_sum += unitOr(f.key_world, {0, 0, 0});
    cam_sum += cameraDirection(f.camera);
    ++n;
  }
  v.pole = unitOr(up_sum, {0.0, 1.0, 0.0});

  const bool given = glm::length(options.sphere_view) > 0.0;
  v.automatic = !given;
  if (given) {
    v.toward_viewer = glm::normalize(options.sphere_view);
  } else if (n == 0) {
    v.toward_viewer = {0.0, 0.0, 1.0};
  } else {
    const glm::dvec3 mean = key_sum / static_cast<double>(n);
    if (glm::length(mean) >= 0.35) {
      v.toward_viewer = glm::normalize(mean);
    } else {
      // The key directions spread around the sphere (an orbit): look along the axis of
      // their plane, the smallest principal direction of the key and camera vectors.
      glm::dvec3 m[3] = {glm::dvec3(0.0), glm::dvec3(0.0), glm::dvec3(0.0)};
      for (const LightPathFrame& f : path.frames) {
        if (!finite3(f.key_world)) continue;
        for (const glm::dvec3& d : {unitOr(f.key_world, {0, 0, 0}), cameraDirection(f.camera)}) {
          m[0] += d.x * d;
          m[1] += d.y * d;
          m[2] += d.z * d;
        }
      }
      glm::dvec3 axis = smallestEigenvector(m);
      const glm::dvec3 side = glm::length(mean) > 1e-6 ? mean : v.pole;
      if (glm::dot(axis, side) < 0.0) axis = -axis;
      v.toward_viewer = axis;
    }
  }
  // Image up: the first candidate not (nearly) along the viewing direction.
  const glm::dvec3 cam_mean = n > 0 ? cam_sum / static_cast<double>(n) : glm::dvec3(0.0);
  const glm::dvec3 first_cam = path.frames.empty() ? glm::dvec3(0.0) : cameraDirection(path.frames.front().camera);
  for (const glm::dvec3& c : {v.pole, -cam_mean, -first_cam, glm::dvec3(0, 0, 1), glm::dvec3(1, 0, 0)}) {
    const glm::dvec3 perp = c - glm::dot(c, v.toward_viewer) * v.toward_viewer;
    if (glm::length(perp) > 0.35 * std::max(glm::length(c), 1e-12) && glm::length(perp) > 1e-6) {
      v.up = glm::normalize(perp);
      break;
    }
  }
  v.right = glm::normalize(glm::cross(v.up, v.toward_viewer));
  return v;
}

SpherePoint projectOnSphere(const SphereView& view, const glm::dvec3& direction) {
  const glm::dvec3 d = unitOr(direction, view.toward_viewer);
  return {glm::dot(d, view.right), glm::dot(d, view.up), glm::dot(d, view.toward_viewer) >= 0.0};
}

namespace {
bool volumeConsistent(const SearchVolume* volume) {
  return volume && volume->grid.size() > 0 && volume->frame_count > 0 &&
         volume->value.size() == static_cast<std::size_t>(volume->frame_count) * volume->grid.size();
}
int sliceOf(const SearchVolume& volume, int frame) {
  const int k = frame - volume.first_frame;
  return k >= 0 && k < volume.frame_count ? k : -1;
}
}  // namespace

std::vector<std::size_t> sampledSliceFrames(const LightPath& path, const SearchVolume* volume, int count) {
  std::vector<std::size_t> with_slice, out;
  if (!volumeConsistent(volume) || count < 1) return out;
  for (std::size_t i = 0; i < path.frames.size(); ++i)
    if (sliceOf(*volume, path.frames[i].frame) >= 0) with_slice.push_back(i);
  if (with_slice.size() <= static_cast<std::size_t>(count)) return with_slice;
  if (count == 1) return {with_slice.front()};
  for (int k = 0; k < count; ++k) {
    const double t = static_cast<double>(k) / (count - 1);
    out.push_back(with_slice[static_cast<std::size_t>(std::lround(t * (with_slice.size() - 1)))]);
  }
  return out;
}

std::vector<KeyStep> keyLightSteps(const LightPath& path, bool eye_frame) {
  std::vector<KeyStep> steps;
  for (std::size_t i = 1; i < path.frames.size(); ++i) {
    const LightPathFrame &a = path.frames[i - 1], &b = path.frames[i];
    KeyStep s;
    s.frame_mid = 0.5 * (a.frame + b.frame);
    s.step_deg = eye_frame ? angleDeg(eyeVectorFromLonLat(a.key), eyeVectorFromLonLat(b.key))
                           : angleDeg(a.key_world, b.key_world);
    const double dt = path.fps > 0.0 ? (b.frame - a.frame) / path.fps : b.time_s - a.time_s;
    s.speed_deg_s = dt > 0.0 ? s.step_deg / dt : std::numeric_limits<double>::quiet_NaN();
    steps.push_back(s);
  }
  return steps;
}

namespace {

// ---------------------------------------------------------------------------------------
// Drawing.

using Rgb = Colour;
constexpr Rgb kNode = colour255(245, 165, 150);  // the DP's grid node: light
constexpr Rgb kCamera = colour255(85, 85, 95);
constexpr Rgb kNan = kMissing;
constexpr Rgb kWhite = kPaper;
constexpr Rgb kDiscFill = colour255(246, 247, 251);
constexpr Rgb kKey = kKeyColour;  // the planned key light: the key's colour everywhere

const char* const kDegSign = "\xc2\xb0";
const char* const kDot = " \xc2\xb7 ";

// The chart kit under the names this file has always drawn with.
using chart::clipTo;
using chart::dot;
using chart::haloText;
using chart::legend;
using chart::LegendEntry;
using chart::paintPixels;
using chart::panelFrame;
using chart::ring;
using chart::Swatch;
using chart::text;
using chart::tickLabel;
using Ctx = chart::Pen;
using Axes = chart::Axes;
constexpr auto fmt = chart::format;

void colour(const Ctx& c, const Rgb& k, double alpha = 1.0) { setColour(c.cr, k, alpha); }
void rect(const Ctx& c, const PlotRect& r) { chart::addRect(c, r); }
void dash(const Ctx& c, double on, double off) { chart::setDash(c, on, off); }
void polyline(const Ctx& c, const Axes& a, const std::vector<glm::dvec2>& pts) { chart::tracePolyline(c, a, pts); }
void drawAxes(const Ctx& c, const Axes& a, const std::vector<double>& xticks, const std::vector<double>& yticks,
              bool x_labels, const std::string& y_suffix = "") {
  chart::AxesLabels labels;
  labels.x_ticks = x_labels;
  labels.y_suffix = y_suffix;
  chart::drawAxes(c, a, xticks, yticks, labels);
}

struct AxisRange {
  double lo, hi;
  std::vector<double> ticks;
};
// The range covering [lo, hi] and the data, widened outward to whole tick steps.
AxisRange angleRange(double lo, double hi, const std::vector<double>& data, int target) {
  for (double v : data)
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  if (!(hi > lo)) {
    lo -= 1.0;
    hi += 1.0;
  }
  std::vector<double> t = niceTicks(lo, hi, target, true);
  const double step = t.size() >= 2 ? t[1] - t[0] : hi - lo;
  const double l = std::floor(lo / step + 1e-9) * step, h = std::ceil(hi / step - 1e-9) * step;
  return {l, h, niceTicks(l, h, target, true)};
}

// ---------------------------------------------------------------------------------------
// Panel 1: longitude, latitude and speed per frame (eye frame).

// Panel 1's lower plot: the key light's angular speed (in the frame the bound applies
// to), the camera's (world frame) and the bound, against the frame number.
void drawSpeedPlot(const Ctx& c, const LightPathPlotLayout& L, const LightPath& path, double f0, double f1,
                   const std::vector<double>& xt) {
  const auto& F = path.frames;
  const bool eye = path.bound_frame == "eye";
  const std::vector<KeyStep> steps = keyLightSteps(path, eye);
  std::vector<glm::dvec2> key_speed, cam_speed;
  double top = path.max_speed_deg_s > 0.0 ? path.max_speed_deg_s : 0.0;
  for (const KeyStep& s : steps) {
    key_speed.push_back({s.frame_mid, s.speed_deg_s});
    if (std::isfinite(s.speed_deg_s)) top = std::max(top, s.speed_deg_s);
  }
  if (!eye)
    for (std::size_t i = 1; i < F.size(); ++i) {
      const double dt = path.fps > 0.0 ? (F[i].frame - F[i - 1].frame) / path.fps : F[i].time_s - F[i - 1].time_s;
      const double v = dt > 0.0 ? angleDeg(cameraDirection(F[i - 1].camera), cameraDirection(F[i].camera)) / dt
                                : std::numeric_limits<double>::quiet_NaN();
      cam_speed.push_back({0.5 * (F[i].frame + F[i - 1].frame), v});
      if (std::isfinite(v)) top = std::max(top, v);
    }
  if (!(top > 0.0)) top = 1.0;
  std::vector<double> st = niceTicks(0.0, top * 1.1, 3);
  const double st_step = st.size() >= 2 ? st[1] - st[0] : top;
  const double hi = std::max(top * 1.1, st.empty() ? top : st.back() + 0.0 * st_step);
  const Axes sp_a{L.speed_plot, f0, f1, 0.0, hi};
  drawAxes(c, sp_a, xt, st, true);
  cairo_save(c.cr);
  clipTo(c, sp_a.r);
  cairo_set_line_join(c.cr, CAIRO_LINE_JOIN_ROUND);
  if (!cam_speed.empty()) {
    cairo_new_path(c.cr);
    polyline(c, sp_a, cam_speed);
    colour(c, kCamera);
    cairo_set_line_width(c.cr, 1.3 * c.u);
    cairo_stroke(c.cr);
  }
  if (path.max_speed_deg_s > 0.0) {
    cairo_save(c.cr);
    dash(c, 6.0, 4.0);
    cairo_move_to(c.cr, sp_a.r.x, sp_a.py(path.max_speed_deg_s));
    cairo_line_to(c.cr, sp_a.r.x + sp_a.r.w, sp_a.py(path.max_speed_deg_s));
    colour(c, kInk);
    cairo_set_line_width(c.cr, 1.4 * c.u);
    cairo_stroke(c.cr);
    cairo_restore(c.cr);
  }
  cairo_new_path(c.cr);
  polyline(c, sp_a, key_speed);
  colour(c, kKey);
  cairo_set_line_width(c.cr, 2.2 * c.u);
  cairo_stroke(c.cr);
  cairo_restore(c.cr);
  text(c, L.speed_plot.x - 52.0 * c.u, L.speed_plot.y + 0.5 * L.speed_plot.h, std::string("speed ") + kDegSign + "/s",
       12.0, 0.5, 0.5, kInk, false, -0.5 * kPi);
  text(c, L.speed_plot.x + L.speed_plot.w, L.speed_plot.y + L.speed_plot.h + 22.0 * c.u,
       eye ? "speed: key light in the eye frame (the bound's frame)" : "speed: angle per second in the world frame",
       11.0, 1.0, 0.0, kMuted);
  text(c, L.speed_plot.x + 0.5 * L.speed_plot.w, L.speed_plot.y + L.speed_plot.h + 22.0 * c.u, "frame", 12.0, 0.5, 0.0,
       kInk);
}

void drawKeyPerFramePanel(const Ctx& c, const LightPathPlotLayout& L, const LightPath& path) {
  panelFrame(c, L.key_per_frame, "1", "Key light per frame (eye frame of each frame's camera)");
  legend(c, L.key_per_frame.x + 12.0 * c.u, L.key_per_frame.y + 40.0 * c.u,
         L.key_per_frame.x + L.key_per_frame.w - 10.0 * c.u,
         {{Swatch::Line, kKey, "planned path (smoothed)"},
          {Swatch::Dot, kWhite, "per-frame optimum (no bound)"},
          {Swatch::ThinLine, kNode, "DP grid node"},
          {Swatch::ThinLine, kCamera, "camera"},
          {Swatch::Dashed, kInk, "speed bound"}});
  const auto& F = path.frames;
  if (F.empty()) {
    text(c, L.key_per_frame.x + 0.5 * L.key_per_frame.w, L.key_per_frame.y + 0.5 * L.key_per_frame.h, "no frames", 14.0,
         0.5, 0.5, kMuted);
    return;
  }
  double f0 = F.front().frame, f1 = F.front().frame;
  for (const auto& f : F) {
    f0 = std::min<double>(f0, f.frame);
    f1 = std::max<double>(f1, f.frame);
  }
  if (f1 <= f0) {
    f0 -= 1.0;
    f1 += 1.0;
  }
  const std::vector<double> xt = niceTicks(f0, f1, 8);

  const bool have_grid = path.grid.size() > 0;
  std::vector<double> lons, lats;
  for (const auto& f : F) {
    for (const LonLat& d : {f.key, f.optimum}) {
      lons.push_back(d.lon * kDegPerRad);
      lats.push_back(d.lat * kDegPerRad);
    }
    if (f.key_node >= 0) {
      lons.push_back(f.key_node_direction.lon * kDegPerRad);
      lats.push_back(f.key_node_direction.lat * kDegPerRad);
    }
  }
  const double inf = std::numeric_limits<double>::infinity();
  const AxisRange lon_r = angleRange(have_grid ? path.grid.lon_min * kDegPerRad : inf,
                                     have_grid ? path.grid.lon_max * kDegPerRad : -inf, lons, 4);
  const AxisRange lat_r = angleRange(have_grid ? path.grid.lat_min * kDegPerRad : inf,
                                     have_grid ? path.grid.lat_max * kDegPerRad : -inf, lats, 4);

  auto series = [&](const Axes& a, auto value, bool node) {
    cairo_save(c.cr);
    clipTo(c, a.r);
    cairo_set_line_join(c.cr, CAIRO_LINE_JOIN_ROUND);
    cairo_set_line_cap(c.cr, CAIRO_LINE_CAP_ROUND);
    std::vector<glm::dvec2> pts;
    if (node) {
      for (const auto& f : F)
        pts.push_back({static_cast<double>(f.frame),
                       f.key_node >= 0 ? value(f.key_node_direction) : std::numeric_limits<double>::quiet_NaN()});
      cairo_new_path(c.cr);
      polyline(c, a, pts);
      colour(c, kNode);
      cairo_set_line_width(c.cr, 1.3 * c.u);
      cairo_stroke(c.cr);
      pts.clear();
    }
    for (const auto& f : F) pts.push_back({static_cast<double>(f.frame), value(f.key)});
    cairo_new_path(c.cr);
    polyline(c, a, pts);
    colour(c, kKey);
    cairo_set_line_width(c.cr, 2.6 * c.u);
    cairo_stroke(c.cr);
    const double r = F.size() > 150 ? 1.8 : 2.6;
    for (const auto& f : F) {
      const double v = value(f.optimum);
      if (std::isfinite(v)) dot(c, a.px(f.frame), a.py(v), r, kWhite);
    }
    cairo_restore(c.cr);
  };

  const Axes lon_a{L.lon_plot, f0, f1, lon_r.lo, lon_r.hi};
  drawAxes(c, lon_a, xt, lon_r.ticks, false, kDegSign);
  series(
      lon_a, [](LonLat d) { return d.lon * kDegPerRad; }, true);
  text(c, L.lon_plot.x - 52.0 * c.u, L.lon_plot.y + 0.5 * L.lon_plot.h, "longitude", 12.0, 0.5, 0.5, kInk, false,
       -0.5 * kPi);

  const Axes lat_a{L.lat_plot, f0, f1, lat_r.lo, lat_r.hi};
  drawAxes(c, lat_a, xt, lat_r.ticks, false, kDegSign);
  series(
      lat_a, [](LonLat d) { return d.lat * kDegPerRad; }, true);
  text(c, L.lat_plot.x - 52.0 * c.u, L.lat_plot.y + 0.5 * L.lat_plot.h, "latitude", 12.0, 0.5, 0.5, kInk, false,
       -0.5 * kPi);

  drawSpeedPlot(c, L, path, f0, f1, xt);
}

// ---------------------------------------------------------------------------------------
// Panel 2: sampled objective slices.

// Why panel 2 has no slices to show.
std::string missingSlicesText(const LightPath& path, const SearchVolume* volume) {
  if (!volume)
    return "search volume not available" +
           (path.search_volume.empty() ? std::string() : " (" + path.search_volume + ")");
  if (!volumeConsistent(volume)) return "search volume not available: its values do not match its grid and frame count";
  return "search volume not available for these frames: it holds frames " + std::to_string(volume->first_frame) + "-" +
         std::to_string(volume->first_frame + volume->frame_count - 1);
}

void drawSampledSlicesPanel(const Ctx& c, const LightPathPlotLayout& L, const LightPath& path,
                            const SearchVolume* volume, const std::vector<std::size_t>& sampled) {
  panelFrame(c, L.sampled_slices, "2", "Objective slices C_key(longitude, latitude) of sampled frames (eye frame)");
  legend(c, L.sampled_slices.x + 12.0 * c.u, L.sampled_slices.y + 40.0 * c.u,
         L.sampled_slices.x + L.sampled_slices.w - 10.0 * c.u,
         {{Swatch::Disc, kKey, "planned key light"},
          {Swatch::WhiteRing, kWhite, "per-frame optimum"},
          {Swatch::Square, kNan, "forbidden node (NaN)"}});
  if (sampled.empty()) {
    const std::string why = missingSlicesText(path, volume);
    text(c, L.sampled_slices.x + 0.5 * L.sampled_slices.w, L.sampled_slices.y + 0.5 * L.sampled_slices.h, why, 15.0,
         0.5, 0.5, kMuted, false, 0.0, L.sampled_slices.w - 40.0 * c.u);
    return;
  }
  const SphericalGrid& g = volume->grid;
  // One colour scale: the finite range over the sampled slices.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i : sampled) {
    const float* s = volume->slice(sliceOf(*volume, path.frames[i].frame));
    for (int n = 0; n < g.size(); ++n)
      if (std::isfinite(s[n])) {
        lo = std::min<double>(lo, s[n]);
        hi = std::max<double>(hi, s[n]);
      }
  }
  if (!(lo <= hi)) {
    lo = 0.0;
    hi = 1.0;
  }
  if (hi - lo < 1e-12 * std::max(1.0, std::abs(hi))) {
    lo -= 0.5;
    hi += 0.5;
  }
  const SliceAxes ax = sliceAxes(g);
  const std::vector<double> lon_t = niceTicks(ax.lon0, ax.lon1, 4, true);
  const std::vector<double> lat_t = niceTicks(ax.lat0, ax.lat1, 5, true);

  for (std::size_t k = 0; k < sampled.size() && k < L.slice_plots.size(); ++k) {
    const LightPathFrame& f = path.frames[sampled[k]];
    const float* s = volume->slice(sliceOf(*volume, f.frame));
    const PlotRect& r = L.slice_plots[k];
    const double sdeg = g.step * kDegPerRad;
    paintPixels(c, r, [&](int x, int y) {
      const double lon = ax.lon0 + (x + 0.5) / r.w * (ax.lon1 - ax.lon0);
      const double lat = ax.lat1 - (y + 0.5) / r.h * (ax.lat1 - ax.lat0);
      const int i = std::clamp(static_cast<int>(std::floor((lon - ax.lon0) / sdeg)), 0, g.lon_count - 1);
      const int j = std::clamp(static_cast<int>(std::floor((lat - ax.lat0) / sdeg)), 0, g.lat_count - 1);
      const float v = s[j * g.lon_count + i];
      if (std::isnan(v)) return kNan;
      return viridis((v - lo) / (hi - lo));
    });
    const Axes a{r, ax.lon0, ax.lon1, ax.lat0, ax.lat1};
    cairo_save(c.cr);
    rect(c, r);
    colour(c, kMuted);
    cairo_set_line_width(c.cr, 1.0 * c.u);
    cairo_stroke(c.cr);
    const double tl = 4.0 * c.u;
    for (double t : lon_t) {
      cairo_move_to(c.cr, a.px(t), r.y + r.h);
      cairo_line_to(c.cr, a.px(t), r.y + r.h + tl);
    }
    for (double t : lat_t) {
      cairo_move_to(c.cr, r.x, a.py(t));
      cairo_line_to(c.cr, r.x - tl, a.py(t));
    }
    cairo_stroke(c.cr);
    cairo_restore(c.cr);
    for (double t : lon_t)
      text(c, a.px(t), r.y + r.h + tl + 1.0 * c.u, tickLabel(t, lon_t) + kDegSign, 10.5, 0.5, 0.0, kInk);
    for (double t : lat_t) text(c, r.x - tl - 2.0 * c.u, a.py(t), tickLabel(t, lat_t) + kDegSign, 10.5, 1.0, 0.5, kInk);
    std::string head = fmt("frame %d", f.frame);
    if (path.fps > 0.0 || f.time_s != 0.0) head += fmt("  t = %.2f s", f.time_s);
    head += fmt("  key %.3g, optimum %.3g", f.key_value_smoothed, f.optimum_value);
    text(c, r.x, r.y - 4.0 * c.u, head, 11.5, 0.0, 1.0, kInk, false, 0.0, r.w);

    cairo_save(c.cr);
    clipTo(c, r);
    const glm::dvec2 po = slicePixel(r, g, f.optimum);
    if (std::isfinite(po.x) && std::isfinite(po.y)) ring(c, po.x, po.y, 6.5);
    const glm::dvec2 pk = slicePixel(r, g, f.key);
    if (std::isfinite(pk.x) && std::isfinite(pk.y)) dot(c, pk.x, pk.y, 4.5, kKey);
    cairo_restore(c.cr);
  }
  // Axis titles: latitude at the left of each row, longitude under the panel.
  std::vector<double> row_y;
  for (const PlotRect& r : L.slice_plots)
    if (row_y.empty() || std::abs(row_y.back() - (r.y + 0.5 * r.h)) > 1.0) row_y.push_back(r.y + 0.5 * r.h);
  for (double y : row_y)
    text(c, L.sampled_slices.x + 12.0 * c.u, y, "latitude", 12.0, 0.5, 0.5, kInk, false, -0.5 * kPi);
  text(c, L.sampled_slices.x + 0.5 * (L.colour_bar.x - L.sampled_slices.x),
       L.sampled_slices.y + L.sampled_slices.h - 6.0 * c.u,
       "longitude (0" + std::string(kDegSign) + " = light from the image right, 90" + kDegSign + " = from above)", 12.0,
       0.5, 1.0, kInk);

  // Colour bar.
  const PlotRect& cb = L.colour_bar;
  paintPixels(c, cb, [&](int, int y) { return viridis(1.0 - (y + 0.5) / cb.h); });
  cairo_save(c.cr);
  rect(c, cb);
  colour(c, kMuted);
  cairo_set_line_width(c.cr, 1.0 * c.u);
  cairo_stroke(c.cr);
  const std::vector<double> vt = niceTicks(lo, hi, 5);
  for (double t : vt) {
    const double y = cb.y + cb.h - (t - lo) / (hi - lo) * cb.h;
    cairo_move_to(c.cr, cb.x + cb.w, y);
    cairo_line_to(c.cr, cb.x + cb.w + 4.0 * c.u, y);
  }
  cairo_stroke(c.cr);
  cairo_restore(c.cr);
  for (double t : vt)
    text(c, cb.x + cb.w + 6.0 * c.u, cb.y + cb.h - (t - lo) / (hi - lo) * cb.h, tickLabel(t, vt), 10.5, 0.0, 0.5, kInk);
  text(c, cb.x + 0.5 * cb.w, cb.y - 4.0 * c.u, "C_key", 12.0, 0.5, 1.0, kInk, true);
}

// ---------------------------------------------------------------------------------------
// Panel 3: the path on the sphere, world frame.

struct Disc {
  double cx, cy, r;
  glm::dvec2 px(const SpherePoint& p) const { return {cx + r * p.x, cy - r * p.y}; }
};

struct CurveStyle {
  Rgb colour;
  double width;
  double alpha_front, alpha_back;
  bool dotted = false;
};

// Strokes a curve of world directions: front parts solid, back parts dashed and faded;
// split where it crosses the rim. Non-finite points break the curve.
void sphereCurve(const Ctx& c, const Disc& d, const SphereView& view, const std::vector<glm::dvec3>& pts,
                 const CurveStyle& s) {
  struct Run {
    bool front;
    std::vector<glm::dvec2> p;
  };
  std::vector<Run> runs;
  bool have_prev = false;
  glm::dvec3 prev{};
  double prev_depth = 0.0;
  for (const glm::dvec3& raw : pts) {
    if (!finite3(raw) || glm::length(raw) < 1e-12) {
      have_prev = false;
      continue;
    }
    const glm::dvec3 v = glm::normalize(raw);
    const double depth = glm::dot(v, view.toward_viewer);
    const bool front = depth >= 0.0;
    if (!have_prev) {
      runs.push_back({front, {d.px(projectOnSphere(view, v))}});
    } else {
      if (front != (prev_depth >= 0.0)) {
        const double t = prev_depth / (prev_depth - depth);
        const glm::dvec3 cross = prev + t * (v - prev);
        const glm::dvec2 q = d.px(projectOnSphere(view, cross));
        runs.back().p.push_back(q);
        runs.push_back({front, {q}});
      }
      runs.back().p.push_back(d.px(projectOnSphere(view, v)));
    }
    prev = v;
    prev_depth = depth;
    have_prev = true;
  }
  cairo_save(c.cr);
  cairo_set_line_join(c.cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(c.cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_width(c.cr, s.width * c.u);
  for (int pass = 0; pass < 2; ++pass)  // back parts first
    for (const Run& run : runs) {
      if (run.front != (pass == 1) || run.p.empty()) continue;
      if (s.dotted)
        dash(c, 1.2, 3.0);
      else if (!run.front)
        dash(c, 5.0, 3.5);
      else
        cairo_set_dash(c.cr, nullptr, 0, 0.0);
      cairo_new_path(c.cr);
      cairo_move_to(c.cr, run.p[0].x, run.p[0].y);
      for (std::size_t i = 1; i < run.p.size(); ++i) cairo_line_to(c.cr, run.p[i].x, run.p[i].y);
      if (run.p.size() == 1) cairo_line_to(c.cr, run.p[0].x, run.p[0].y);  // a dot (round cap)
      colour(c, s.colour, run.front ? s.alpha_front : s.alpha_back);
      cairo_stroke(c.cr);
    }
  cairo_restore(c.cr);
}

// Points along the great circle from a to b (unit vectors), inclusive.
std::vector<glm::dvec3> arc(const glm::dvec3& a, const glm::dvec3& b, int n) {
  std::vector<glm::dvec3> pts;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    pts.push_back(unitOr(a * (1.0 - t) + b * t, a));  // a and b are never antipodal here
  }
  return pts;
}

// Panel 3's notes: the view, and how far the key light sits from the camera.
void drawSpherePathNotes(const Ctx& c, const LightPathPlotLayout& L, const LightPath& path, const SphereView& view,
                         const std::vector<glm::dvec3>& cams, const glm::dvec3& pole, int tick_step) {
  const auto& F = path.frames;
  double a_min = std::numeric_limits<double>::infinity(), a_max = -a_min, a_sum = 0.0;
  int a_n = 0;
  for (std::size_t i = 0; i < F.size(); ++i)
    if (finite3(F[i].key_world)) {
      const double a = angleDeg(cams[i], F[i].key_world);
      a_min = std::min(a_min, a);
      a_max = std::max(a_max, a);
      a_sum += a;
      ++a_n;
    }
  const glm::dvec3& t = view.toward_viewer;
  const std::string l1 =
      fmt("viewed from (%.2f, %.2f, %.2f)%s; graticule 30", t.x, t.y, t.z, view.automatic ? " (automatic)" : "") +
      std::string(kDegSign) + fmt(" about the scene up (%.2f, %.2f, %.2f)", pole.x, pole.y, pole.z);
  const std::string l2 = a_n > 0 ? fmt("key light to camera: mean %.1f", a_sum / a_n) + kDegSign +
                                       fmt(", %.1f", a_min) + kDegSign + fmt(" to %.1f", a_max) + kDegSign +
                                       fmt("; frame labels every %d frames", tick_step)
                                 : std::string("no finite key-light vectors");
  const double bottom = L.sphere_path.y + L.sphere_path.h;
  text(c, L.sphere_path.x + 0.5 * L.sphere_path.w, bottom - 26.0 * c.u, l1, 11.0, 0.5, 1.0, kMuted, false, 0.0,
       L.sphere_path.w - 20.0 * c.u);
  text(c, L.sphere_path.x + 0.5 * L.sphere_path.w, bottom - 8.0 * c.u, l2, 11.0, 0.5, 1.0, kMuted, false, 0.0,
       L.sphere_path.w - 20.0 * c.u);
}

void drawSpherePathPanel(const Ctx& c, const LightPathPlotLayout& L, const LightPath& path, const SphereView& view) {
  panelFrame(c, L.sphere_path, "3", "Path on the sphere (world frame, orthographic)");
  legend(c, L.sphere_path.x + 12.0 * c.u, L.sphere_path.y + 40.0 * c.u, L.sphere_path.x + L.sphere_path.w - 10.0 * c.u,
         {{Swatch::Line, kKey, "planned key light"},
          {Swatch::Dot, kWhite, "optimum"},
          {Swatch::ThinLine, kCamera, "camera direction"},
          {Swatch::Dashed, kMuted, "behind (far side)"}});
  const Disc d{L.sphere_cx, L.sphere_cy, L.sphere_radius};
  cairo_t* cr = c.cr;
  cairo_save(cr);
  cairo_new_path(cr);
  cairo_arc(cr, d.cx, d.cy, d.r, 0.0, 2.0 * kPi);
  colour(c, kDiscFill);
  cairo_fill_preserve(cr);
  colour(c, kMuted);
  cairo_set_line_width(cr, 1.4 * c.u);
  cairo_stroke(cr);
  cairo_restore(cr);

  // Graticule about the scene's up: parallels every 30 degrees, meridians every 30.
  const glm::dvec3 pole = view.pole;
  glm::dvec3 e1 = glm::cross(pole, glm::dvec3(0.0, 0.0, 1.0));
  if (glm::length(e1) < 0.3) e1 = glm::cross(pole, glm::dvec3(1.0, 0.0, 0.0));
  e1 = glm::normalize(e1);
  const glm::dvec3 e2 = glm::cross(pole, e1);
  const CurveStyle grat{colour255(196, 198, 210), 0.8, 0.9, 0.5};
  const CurveStyle equator{colour255(160, 162, 180), 1.1, 0.9, 0.5};
  for (int lat = -60; lat <= 60; lat += 30) {
    std::vector<glm::dvec3> pts;
    const double la = lat * kRadPerDeg;
    for (int a = 0; a <= 360; a += 3)
      pts.push_back(std::cos(la) * (std::cos(a * kRadPerDeg) * e1 + std::sin(a * kRadPerDeg) * e2) +
                    std::sin(la) * pole);
    sphereCurve(c, d, view, pts, lat == 0 ? equator : grat);
  }
  for (int lon = 0; lon < 360; lon += 30) {
    std::vector<glm::dvec3> pts;
    const glm::dvec3 m = std::cos(lon * kRadPerDeg) * e1 + std::sin(lon * kRadPerDeg) * e2;
    for (int a = -90; a <= 90; a += 3) pts.push_back(std::cos(a * kRadPerDeg) * m + std::sin(a * kRadPerDeg) * pole);
    sphereCurve(c, d, view, pts, grat);
  }
  {
    const bool up_front = glm::dot(pole, view.toward_viewer) >= 0.0;
    const glm::dvec2 p = d.px(projectOnSphere(view, up_front ? pole : -pole));
    dot(c, p.x, p.y, 2.2, kMuted);
    haloText(c, p.x + 5.0 * c.u, p.y - 3.0 * c.u, up_front ? "up" : "down", 11.0, 0.0, 1.0, kMuted);
  }

  const auto& F = path.frames;
  if (F.empty()) {
    text(c, d.cx, d.cy, "no frames", 14.0, 0.5, 0.5, kMuted);
    return;
  }
  std::vector<glm::dvec3> keys, cams;
  for (const auto& f : F) {
    keys.push_back(f.key_world);
    cams.push_back(cameraDirection(f.camera));
  }
  sphereCurve(c, d, view, cams, {kCamera, 1.8, 0.95, 0.5});

  // Frame ticks: every tick_step frames (and the last), a dotted arc camera -> key.
  const double span = F.back().frame - F.front().frame;
  std::vector<double> tick_steps = niceTicks(0.0, std::max(span, 1.0), 6);
  const int tick_step =
      std::max(1, static_cast<int>(std::lround(tick_steps.size() >= 2 ? tick_steps[1] - tick_steps[0] : 1.0)));
  std::vector<std::size_t> ticked;
  for (std::size_t i = 0; i < F.size(); ++i)
    if ((F[i].frame - F.front().frame) % tick_step == 0 || i + 1 == F.size()) ticked.push_back(i);
  for (std::size_t i : ticked)
    if (finite3(F[i].key_world))
      sphereCurve(c, d, view, arc(cams[i], unitOr(F[i].key_world, cams[i]), 24), {kCamera, 1.1, 0.9, 0.4, true});

  sphereCurve(c, d, view, keys, {kKey, 2.6, 1.0, 0.45});
  for (const auto& f : F) {
    if (!finite3(f.optimum_world)) continue;
    const SpherePoint p = projectOnSphere(view, f.optimum_world);
    const glm::dvec2 q = d.px(p);
    dot(c, q.x, q.y, p.front ? 2.2 : 1.6, kWhite, p.front ? 1.0 : 0.45);
  }
  // Start ring, frame labels at the ticks (outward from the disc's centre).
  for (std::size_t i : ticked) {
    if (!finite3(F[i].key_world)) continue;
    const SpherePoint p = projectOnSphere(view, F[i].key_world);
    const glm::dvec2 q = d.px(p);
    const double alpha = p.front ? 1.0 : 0.5;
    if (i == 0) {
      cairo_new_path(cr);
      cairo_arc(cr, q.x, q.y, 6.0 * c.u, 0.0, 2.0 * kPi);
      colour(c, kKey, alpha);
      cairo_set_line_width(cr, 2.0 * c.u);
      cairo_stroke(cr);
    } else {
      dot(c, q.x, q.y, 3.0, kKey, alpha);
    }
    glm::dvec2 out{q.x - d.cx, q.y - d.cy};
    const double len = glm::length(out);
    out = len > 1e-6 ? out / len : glm::dvec2(0.7071, -0.7071);
    const double dist = 12.0 * c.u;
    haloText(c, q.x + out.x * dist, q.y + out.y * dist, (i == 0 ? "frame " : "") + std::to_string(F[i].frame), 10.5,
             0.5 - 0.5 * out.x, 0.5 - 0.5 * out.y, colour255(150, 15, 20), alpha);
  }

  drawSpherePathNotes(c, L, path, view, cams, pole, tick_step);
}

// ---------------------------------------------------------------------------------------

std::string upper(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return s;
}

void drawTitle(const Ctx& c, const LightPathPlotLayout& L, const LightPath& path, const std::string& custom) {
  const auto& F = path.frames;
  std::string scene =
      path.scene.empty() ? std::string("(no scene)") : std::filesystem::path(path.scene).filename().string();
  std::string title = "Key-light path: " + scene + kDot + upper(path.continuity) + kDot;
  title += path.max_speed_deg_s > 0.0
               ? "bound " + fmt("%.3g", path.max_speed_deg_s) + kDegSign + "/s (" + path.bound_frame + ")"
               : std::string("no bound");
  title += kDot + std::to_string(F.size()) + " frames";
  if (!custom.empty()) title = custom;
  const double W = L.title.w;
  text(c, 16.0 * c.u, 12.0 * c.u, title, 22.0, 0.0, 0.0, kInk, true, 0.0, W - 32.0 * c.u);

  std::string a = fmt("%zu frames", F.size());
  if (path.fps > 0.0) {
    a += fmt(" at %.3g fps", path.fps);
    if (F.size() >= 2) a += fmt(" (%.2f s)", (F.back().frame - F.front().frame) / path.fps);
  }
  a += kDot + std::string("max speed bound ") +
       (path.max_speed_deg_s > 0.0
            ? fmt("%.3g", path.max_speed_deg_s) + kDegSign + "/s in the " + path.bound_frame + " frame"
            : std::string("none"));
  if (!path.bound_source.empty()) a += " (" + path.bound_source + ")";
  if (path.slowest_feasible_speed_deg_s > 0.0)
    a += fmt(", slowest feasible %.3g", path.slowest_feasible_speed_deg_s) + kDegSign + "/s";
  if (path.continuity == "c2" && path.max_accel_deg_s2 > 0.0)
    a += fmt(", acceleration bound %.3g", path.max_accel_deg_s2) + kDegSign + "/s" + "\xc2\xb2";
  a += kDot + path.search_mode + " search";

  std::string b;
  auto stepText = [&](bool eye) {
    const std::vector<KeyStep> steps = keyLightSteps(path, eye);
    const KeyStep* best = nullptr;
    for (const KeyStep& s : steps)
      if (std::isfinite(s.step_deg) && (!best || s.step_deg > best->step_deg)) best = &s;
    if (!best) return std::string("max step taken: none (fewer than 2 frames)");
    std::string t = fmt("max step taken %.3g", best->step_deg) + kDegSign + " per frame";
    if (std::isfinite(best->speed_deg_s)) t += fmt(" = %.3g", best->speed_deg_s) + kDegSign + "/s";
    t += fmt(" (%s, frames %d-%d)", eye ? "eye frame" : "world", static_cast<int>(std::floor(best->frame_mid)),
             static_cast<int>(std::ceil(best->frame_mid)));
    return t;
  };
  b = stepText(false);
  if (path.bound_frame == "eye") b += "; " + stepText(true);
  b += kDot +
       fmt("total value %.4g vs independent per-frame optima %.4g", path.total_value, path.independent_total_value);
  if (path.independent_total_value != 0.0 && std::isfinite(path.total_value / path.independent_total_value))
    b += fmt(" (%.1f %%)", 100.0 * path.total_value / path.independent_total_value);
  text(c, 16.0 * c.u, 44.0 * c.u, a, 13.0, 0.0, 0.0, kMuted, false, 0.0, W - 32.0 * c.u);
  text(c, 16.0 * c.u, 63.0 * c.u, b, 13.0, 0.0, 0.0, kMuted, false, 0.0, W - 32.0 * c.u);
}

void drawFigure(cairo_t* cr, const LightPath& path, const SearchVolume* volume, const LightPathPlotOptions& options) {
  const std::vector<std::size_t> sampled = sampledSliceFrames(path, volume, options.slice_count);
  const LightPathPlotLayout L = lightPathPlotLayout(options, static_cast<int>(sampled.size()));
  const SphereView view = lightPathSphereView(path, options);
  const Ctx c{cr, std::min(options.width / 1500.0, options.height / 1100.0)};
  cairo_save(cr);
  cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
  cairo_paint(cr);
  cairo_restore(cr);
  drawTitle(c, L, path, options.title);
  drawKeyPerFramePanel(c, L, path);
  drawSampledSlicesPanel(c, L, path, volume, sampled);
  drawSpherePathPanel(c, L, path, view);
}

void writePng(const std::filesystem::path& file, const LightPath& path, const SearchVolume* volume,
              const LightPathPlotOptions& options) {
  chart::writePng(file, options.width, options.height, [&](cairo_t* cr) { drawFigure(cr, path, volume, options); });
}

void writeSvg(const std::filesystem::path& file, const LightPath& path, const SearchVolume* volume,
              const LightPathPlotOptions& options) {
  chart::writeSvg(file, options.width, options.height, [&](cairo_t* cr) { drawFigure(cr, path, volume, options); });
}

void checkFolder(const std::filesystem::path& file) {
  const std::filesystem::path folder = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec))
    throw std::runtime_error(file.string() + ": cannot write: folder " + folder.string() + " does not exist");
}

}  // namespace
}  // namespace detail

void writeLightPathPlot(const LightPath& path, const SearchVolume* volume, const std::filesystem::path& png,
                        const std::filesystem::path& svg, const LightPathPlotOptions& options) {
  if (options.width < 400 || options.width > 16384 || options.height < 300 || options.height > 16384)
    throw std::invalid_argument("writeLightPathPlot: width must be in 400..16384 and height in 300..16384");
  if (options.slice_count < 1 || options.slice_count > 12)
    throw std::invalid_argument("writeLightPathPlot: slice_count must be in 1..12");
  if (!detail::finite3(options.sphere_view))
    throw std::invalid_argument("writeLightPathPlot: sphere_view must be finite");
  if (!png.empty()) detail::checkFolder(png);
  if (!svg.empty()) detail::checkFolder(svg);
  if (!png.empty()) detail::writePng(png, path, volume, options);
  if (!svg.empty()) {
    try {
      detail::writeSvg(svg, path, volume, options);
    } catch (...) {
      if (!png.empty()) removeQuietly(png);
      throw;
    }
  }
}

}  // namespace keylight
