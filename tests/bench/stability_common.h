#pragma once
// Shared by the two stability benches (docs/stability.md): loading a shared volume and
// preparing one view for the simplified key-light planner, slice helpers (grid local
// maxima, discrete basins), and a few Cairo drawing helpers for the figures (a landscape
// heat map with axes and colour bar, line plots).

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/plot/canvas.h>
#include <keylight/plot/landscape_image.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace stability {

using keylight::kFontFamily;
using keylight::kInk;
using keylight::kPaper;
using keylight::selectFont;
using keylight::setColour;

namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = 180.0 / std::numbers::pi;

// KEYLIGHT_DATA_DIR if set, else ../shared/data beside the source tree (the compile
// definition KEYLIGHT_DEFAULT_DATA_DIR, set in tests/bench/CMakeLists.txt).
inline std::string defaultDataDir() {
  if (const char* env = std::getenv("KEYLIGHT_DATA_DIR"); env && *env) return env;
#ifdef KEYLIGHT_DEFAULT_DATA_DIR
  return KEYLIGHT_DEFAULT_DATA_DIR;
#else
  return "../shared/data";
#endif
}

inline fs::path volumeFile(const fs::path& data_dir, const std::string& name) {
  for (const auto& e : fs::directory_iterator(data_dir))
    if (e.path().extension() == ".nrrd" && e.path().filename().string().rfind(name + "_", 0) == 0) return e.path();
  throw std::runtime_error("no volume " + name + " in " + data_dir.string());
}

// Great-circle angle between two eye-frame directions (radians).
inline double angleBetween(keylight::LonLat a, keylight::LonLat b) {
  const glm::dvec3 u = keylight::eyeVectorFromLonLat(a), v = keylight::eyeVectorFromLonLat(b);
  return std::atan2(glm::length(glm::cross(u, v)), glm::dot(u, v));
}

// Grid-slice helpers. The pole row (latitude 0) is one direction: it is treated as one
// node, represented by index 0, whose neighbours are the whole first latitude row.
struct SliceGraph {
  const keylight::SphericalGrid* grid = nullptr;
  bool pole = false;  // lat_min == 0
  int rep(int i) const { return pole && grid->latIndex(i) == 0 ? 0 : i; }
  // Neighbours of a representative node (8-neighbourhood in index space, no wrap).
  std::vector<int> neighbours(int i) const {
    std::vector<int> out;
    const int I = grid->lonIndex(i), J = grid->latIndex(i);
    if (pole && J == 0) {
      for (int a = 0; a < grid->lon_count; ++a) out.push_back(grid->index(a, 1));
      return out;
    }
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (!di && !dj) continue;
        const int a = I + di, b = J + dj;
        if (a < 0 || b < 0 || a >= grid->lon_count || b >= grid->lat_count) continue;
        const int r = rep(grid->index(a, b));
        if (std::find(out.begin(), out.end(), r) == out.end()) out.push_back(r);
      }
    return out;
  }
  std::vector<int> nodes() const {
    std::vector<int> out;
    for (int i = 0; i < grid->size(); ++i)
      if (rep(i) == i) out.push_back(i);
    return out;
  }
  // Solid angle a node stands for (sr): sin(lat) step^2, the pole a cap of radius step/2
  // over the longitude range; nodes on the domain's edges count half per edge.
  double area(int i) const {
    const double h = grid->step;
    const int I = grid->lonIndex(i), J = grid->latIndex(i);
    if (pole && J == 0) return (grid->lon_max - grid->lon_min) * (1.0 - std::cos(h / 2.0));
    double a = std::sin(grid->node(i).lat) * h * h;
    if (I == 0 || I == grid->lon_count - 1) a *= 0.5;
    if (J == grid->lat_count - 1) a *= 0.5;
    return a;
  }
};

// Strictly higher, ties broken toward the lower index (as argmax breaks them).
inline bool above(const std::vector<float>& v, int a, int b) { return v[a] > v[b] || (v[a] == v[b] && a < b); }

// Grid local maxima: representative nodes above all their neighbours, best first.
inline std::vector<int> localMaxima(const SliceGraph& g, const std::vector<float>& v) {
  std::vector<int> out;
  for (int i : g.nodes()) {
    bool top = true;
    for (int j : g.neighbours(i))
      if (!above(v, i, j)) {
        top = false;
        break;
      }
    if (top) out.push_back(i);
  }
  std::sort(out.begin(), out.end(), [&](int a, int b) { return above(v, a, b); });
  return out;
}

// Discrete steepest ascent from every node to a local maximum: basin[i] = the maximum
// (representative index) that node i's climb ends on.
inline std::vector<int> discreteBasins(const SliceGraph& g, const std::vector<float>& v) {
  const int n = g.grid->size();
  std::vector<int> next(n, -1), basin(n, -1);
  for (int i : g.nodes()) {
    int best = i;
    for (int j : g.neighbours(i))
      if (above(v, j, best)) best = j;
    next[i] = best;
  }
  for (int i = 0; i < n; ++i) {
    int r = g.rep(i);
    while (next[r] != r) r = next[r];
    basin[i] = r;
  }
  return basin;
}

// One prepared view of a shared volume for the simplified planner, as the other benches
// (bench_planner, objective_landscapes) set it up: camera frameVolume(volume, 30, 30, 20),
// planner image 128^2 at sample step 0.5, 128^3 light volumes, cone pi/3, offset 2 cells.
struct PreparedView {
  keylight::ClassifiedVolume classified;
  keylight::ExtinctionGrid extinction;
  keylight::Camera camera;
  keylight::ViewContext view;
  keylight::LightingModel model;
  keylight::BasisIlluminance basis;
};

inline void prepareView(PreparedView& p, const keylight::Volume& volume, const keylight::TransferFunction& tf,
                        const keylight::Camera& camera, int view_size) {
  p.classified = keylight::classifyVolume(volume, tf);
  p.extinction = keylight::buildExtinctionGrid(p.classified, 128);
  p.camera = camera;
  p.view =
      keylight::makeViewContext(p.classified, camera, keylight::ViewContextSettings{view_size, view_size, 0.5, 1.5});
  p.model = keylight::LightingModel{&p.extinction, keylight::kDefaultConeAperture, keylight::kDefaultLookupOffsetCells};
  p.basis = keylight::basisIlluminance(p.view, p.model);
}

// ---------------------------------------------------------------------------------
// Drawing (Cairo, PNG).

struct Rect {
  double x = 0, y = 0, w = 0, h = 0;
};

struct Figure {
  cairo_surface_t* surface = nullptr;
  cairo_t* cr = nullptr;
  Figure(int w, int h) {
    surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    cr = cairo_create(surface);
    setColour(cr, kPaper);
    cairo_paint(cr);
    cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  }
  ~Figure() {
    cairo_destroy(cr);
    cairo_surface_destroy(surface);
  }
  Figure(const Figure&) = delete;
  Figure& operator=(const Figure&) = delete;
  void write(const fs::path& file) {
    fs::create_directories(file.parent_path().empty() ? fs::path(".") : file.parent_path());
    cairo_surface_flush(surface);
    if (cairo_surface_write_to_png(surface, file.string().c_str()) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(file.string() + ": cannot write PNG");
  }
};

// align: 0 left, 0.5 centre, 1 right; vertical: baseline at y + size * valign_shift.
inline void text(cairo_t* cr, double x, double y, const std::string& s, double size, double align = 0.0,
                 double valign = 0.0, bool bold = false, double rotate = 0.0) {
  cairo_save(cr);
  selectFont(cr, size, bold);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, rotate);
  cairo_move_to(cr, -align * e.x_advance, valign * size);
  setColour(cr, kInk);
  cairo_show_text(cr, s.c_str());
  cairo_restore(cr);
}

inline std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// An axis box mapping data (x0..x1, y0..y1) into r; y_down puts y0 at the top.
struct Axes {
  Rect r;
  double x0, x1, y0, y1;
  bool y_down = false;
  double px(double x) const { return r.x + (x - x0) / (x1 - x0) * r.w; }
  double py(double y) const {
    const double t = (y - y0) / (y1 - y0);
    return y_down ? r.y + t * r.h : r.y + r.h - t * r.h;
  }
};

inline void drawAxes(cairo_t* cr, const Axes& a, const std::vector<double>& xt, const std::vector<double>& yt,
                     const std::string& xlabel, const std::string& ylabel, const char* xf = "%g", const char* yf = "%g",
                     double font = 13.0) {
  cairo_save(cr);
  setColour(cr, kInk);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, a.r.x, a.r.y, a.r.w, a.r.h);
  cairo_stroke(cr);
  for (double x : xt) {
    cairo_move_to(cr, a.px(x), a.r.y + a.r.h);
    cairo_line_to(cr, a.px(x), a.r.y + a.r.h + 5);
    cairo_stroke(cr);
    text(cr, a.px(x), a.r.y + a.r.h + 8, fmt(xf, x), font, 0.5, 1.0);
  }
  for (double y : yt) {
    cairo_move_to(cr, a.r.x, a.py(y));
    cairo_line_to(cr, a.r.x - 5, a.py(y));
    cairo_stroke(cr);
    text(cr, a.r.x - 8, a.py(y), fmt(yf, y), font, 1.0, 0.35);
  }
  if (!xlabel.empty()) text(cr, a.r.x + a.r.w / 2, a.r.y + a.r.h + 12 + 1.6 * font, xlabel, font, 0.5, 0.5);
  if (!ylabel.empty()) text(cr, a.r.x - 4.2 * font, a.r.y + a.r.h / 2, ylabel, font, 0.5, 0.0, false, -kPi / 2);
  cairo_restore(cr);
}

inline void setViridis(cairo_t* cr, double t) {
  const auto c = keylight::viridis8(t);
  cairo_set_source_rgb(cr, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
}

// Heat map of a key-light slice: longitude to the right, latitude downward (as the
// project's landscape PNGs), each node a cell centred on its direction. Returns the axes
// (degrees) for overlays.
inline Axes drawLandscape(cairo_t* cr, const Rect& r, const keylight::SphericalGrid& grid, const std::vector<float>& v,
                          double vmin, double vmax, const std::string& title, double font = 13.0) {
  const double h = grid.step * kDeg;
  Axes a{r,
         grid.lon_min * kDeg - h / 2,
         (grid.lon_min + (grid.lon_count - 1) * grid.step) * kDeg + h / 2,
         grid.lat_min * kDeg - h / 2,
         (grid.lat_min + (grid.lat_count - 1) * grid.step) * kDeg + h / 2,
         true};
  for (int i = 0; i < grid.size(); ++i) {
    const keylight::LonLat d = grid.node(i);
    const double t = vmax > vmin ? (v[i] - vmin) / (vmax - vmin) : 0.5;
    setViridis(cr, t);
    const double xa = a.px(d.lon * kDeg - h / 2), xb = a.px(d.lon * kDeg + h / 2);
    const double ya = a.py(d.lat * kDeg - h / 2), yb = a.py(d.lat * kDeg + h / 2);
    cairo_rectangle(cr, std::floor(xa), std::floor(ya), std::ceil(xb) - std::floor(xa), std::ceil(yb) - std::floor(ya));
    cairo_fill(cr);
  }
  std::vector<double> xt, yt;
  for (double x = 0; x <= 180.0 + 1e-9; x += 30) xt.push_back(x);
  for (double y = 0; y <= 60.0 + 1e-9; y += 15)
    if (y <= a.y1) yt.push_back(y);
  drawAxes(cr, a, xt, yt, "longitude (deg)", "latitude (deg)", "%g", "%g", font);
  if (!title.empty()) text(cr, r.x, r.y - 0.6 * font, title, font * 1.05, 0.0, 0.0, true);
  return a;
}

inline void drawColourBar(cairo_t* cr, const Rect& rin, double vmin, double vmax, const std::string& label,
                          double font = 12.0) {
  // Whole pixels, so that the 1-pixel bands do not blend with the background.
  const Rect r{std::round(rin.x), std::round(rin.y), std::round(rin.w), std::round(rin.h)};
  for (int k = 0; k < static_cast<int>(r.h); ++k) {
    setViridis(cr, 1.0 - k / std::max(1.0, r.h - 1));
    cairo_rectangle(cr, r.x, r.y + k, r.w, 1.0);
    cairo_fill(cr);
  }
  setColour(cr, kInk);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, r.x, r.y, r.w, r.h);
  cairo_stroke(cr);
  const char* f = std::abs(vmax) >= 100 ? "%.0f" : (std::abs(vmax) >= 10 ? "%.1f" : "%.3g");
  for (int k = 0; k <= 4; ++k) {
    const double v = vmin + (vmax - vmin) * k / 4.0;
    const double y = r.y + r.h - r.h * k / 4.0;
    cairo_move_to(cr, r.x + r.w, y);
    cairo_line_to(cr, r.x + r.w + 4, y);
    cairo_stroke(cr);
    text(cr, r.x + r.w + 7, y, fmt(f, v), font, 0.0, 0.35);
  }
  if (!label.empty()) text(cr, r.x + r.w / 2, r.y - 0.7 * font, label, font, 0.5);
}

inline void marker(cairo_t* cr, double x, double y, double radius, double r, double g, double b, bool outline = true) {
  cairo_new_path(cr);
  cairo_arc(cr, x, y, radius, 0, 2 * kPi);
  cairo_set_source_rgb(cr, r, g, b);
  if (outline) {
    cairo_fill_preserve(cr);
    setColour(cr, kInk);
    cairo_set_line_width(cr, 1.0);
    cairo_stroke(cr);
  } else {
    cairo_fill(cr);
  }
}

inline void star(cairo_t* cr, double x, double y, double radius, double r, double g, double b) {
  cairo_new_path(cr);
  for (int k = 0; k < 10; ++k) {
    const double rr = k % 2 ? radius * 0.45 : radius;
    const double t = -kPi / 2 + k * kPi / 5;
    if (k == 0)
      cairo_move_to(cr, x + rr * std::cos(t), y + rr * std::sin(t));
    else
      cairo_line_to(cr, x + rr * std::cos(t), y + rr * std::sin(t));
  }
  cairo_close_path(cr);
  cairo_set_source_rgb(cr, r, g, b);
  cairo_fill_preserve(cr);
  setColour(cr, kInk);
  cairo_set_line_width(cr, 1.2);
  cairo_stroke(cr);
}

inline void polyline(cairo_t* cr, const Axes& a, const std::vector<double>& xs, const std::vector<double>& ys, double r,
                     double g, double b, double width, double alpha = 1.0) {
  if (xs.empty()) return;
  cairo_save(cr);
  cairo_rectangle(cr, a.r.x, a.r.y, a.r.w, a.r.h);
  cairo_clip(cr);
  cairo_new_path(cr);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (i == 0)
      cairo_move_to(cr, a.px(xs[i]), a.py(ys[i]));
    else
      cairo_line_to(cr, a.px(xs[i]), a.py(ys[i]));
  }
  cairo_set_source_rgba(cr, r, g, b, alpha);
  cairo_set_line_width(cr, width);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke(cr);
  cairo_restore(cr);
}

}  // namespace stability
