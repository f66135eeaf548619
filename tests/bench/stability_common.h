#pragma once
// Shared by the two stability benches (docs/stability.md): loading a shared volume and
// preparing one view for the simplified key-light planner, slice helpers (grid local
// maxima, discrete basins), and the figures' drawing calls on plot's chart kit (a landscape
// heat map with axes and colour bar, line plots).

#include "bench_support.h"

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/plot/chart.h>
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

using keylight::kInk;
using keylight::kPaper;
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
  return keylight::bench::sharedVolume(data_dir.string(), name);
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
// Drawing: plot's chart kit (keylight/plot/chart.h), with colours given as r, g, b.

using keylight::chart::Axes;
using keylight::chart::Figure;
using keylight::chart::Rect;

inline keylight::Colour rgb(double r, double g, double b) { return {r, g, b}; }

inline std::string fmt(const char* f, double v) { return keylight::chart::format(f, v); }

// Labels: ay 0 / 0.5 / 1 = top / middle / bottom of the text at y.
inline void label(const Figure& fig, double x, double y, const std::string& s, double size, double ax = 0.0,
                  double ay = 0.5, bool bold = false) {
  keylight::chart::text(fig.pen(), x, y, s, size, ax, ay, kInk, bold);
}

inline void drawAxes(const Figure& fig, const Axes& a, const std::vector<double>& xt, const std::vector<double>& yt,
                     const std::string& xlabel, const std::string& ylabel, const char* xf = "%g", const char* yf = "%g",
                     double font = 13.0) {
  keylight::chart::AxesLabels labels;
  labels.x = xlabel;
  labels.y = ylabel;
  labels.font = font;
  labels.x_format = [xf](double v) { return fmt(xf, v); };
  labels.y_format = [yf](double v) { return fmt(yf, v); };
  keylight::chart::drawAxes(fig.pen(), a, xt, yt, labels);
}

// Heat map of a key-light slice: longitude to the right, latitude downward (as the
// project's landscape PNGs). Returns the axes (degrees) for overlays.
inline Axes drawLandscape(const Figure& fig, const Rect& r, const keylight::SphericalGrid& grid,
                          const std::vector<float>& v, double vmin, double vmax, const std::string& title,
                          double font = 13.0) {
  const double h = grid.step * kDeg;
  Axes a{r, grid.lon_min * kDeg - h / 2, (grid.lon_min + (grid.lon_count - 1) * grid.step) * kDeg + h / 2,
         grid.lat_min * kDeg - h / 2, (grid.lat_min + (grid.lat_count - 1) * grid.step) * kDeg + h / 2};
  a.y_down = true;
  std::vector<double> xt, yt;
  for (double x = 0; x <= 180.0 + 1e-9; x += 30) xt.push_back(x);
  for (double y = 0; y <= 60.0 + 1e-9; y += 15)
    if (y <= a.y1) yt.push_back(y);
  drawAxes(fig, a, xt, yt, "longitude (deg)", "latitude (deg)", "%g", "%g", font);
  keylight::chart::heatMap(fig.pen(), a, grid, v, vmin, vmax);
  if (!title.empty()) label(fig, r.x, r.y - 0.5 * font, title, font * 1.05, 0.0, 1.0, true);
  return a;
}

inline void drawColourBar(const Figure& fig, const Rect& r, double vmin, double vmax, const std::string& label,
                          double font = 12.0) {
  keylight::chart::colourBar(fig.pen(), r, vmin, vmax, label, font);
}

// A disc, outlined (chart::dot) or plain.
inline void marker(const Figure& fig, double x, double y, double radius, double r, double g, double b,
                   bool outline = true) {
  if (outline) {
    keylight::chart::dot(fig.pen(), x, y, radius, rgb(r, g, b));
    return;
  }
  cairo_new_path(fig.cr());
  cairo_arc(fig.cr(), x, y, radius, 0, 2 * kPi);
  setColour(fig.cr(), rgb(r, g, b));
  cairo_fill(fig.cr());
}

inline void star(const Figure& fig, double x, double y, double radius, double r, double g, double b) {
  keylight::chart::star(fig.pen(), x, y, radius, rgb(r, g, b));
}

inline void polyline(const Figure& fig, const Axes& a, const std::vector<double>& xs, const std::vector<double>& ys,
                     double r, double g, double b, double width, double alpha = 1.0) {
  std::vector<glm::dvec2> points;
  for (std::size_t i = 0; i < xs.size() && i < ys.size(); ++i) points.push_back({xs[i], ys[i]});
  keylight::chart::strokePolyline(fig.pen(), a, points, rgb(r, g, b), width, alpha);
}

}  // namespace stability
