#include <keylight/plot/canvas.h>
#include <keylight/plot/overlay.h>

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
// A light this close to the view axis (either way) has no meaningful arrow: it is drawn
// as a disc at the centre, as the paper draws lights pointing along the view direction.
constexpr double kAxisTolerance = 3.0 * kDeg;

using Rgb = Colour;
constexpr Rgb kKeyGrid = colour255(0, 0, 0);            // Fig. 1a: the key grid in black ...
constexpr Rgb kAccessoryGrid = colour255(30, 80, 235);  // ... the accessory grid in blue

std::string intensityText(double intensity) {
  char buf[32];
  if (intensity < 9.995)
    std::snprintf(buf, sizeof buf, "%.2f", intensity);
  else
    std::snprintf(buf, sizeof buf, "%.3g", intensity);
  return buf;
}

struct Box {
  double x0, y0, x1, y1;
  bool overlaps(const Box& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

// The gizmo's geometry, all in image pixels (y down).
struct Gizmo {
  double cx = 0, cy = 0;  // centre: the view axis
  double radius = 0;      // the rim: directions perpendicular to the view axis
  double unit = 1;        // line-width unit (1 at the default size of a 512-pixel image)
  // Orthographic projection of an eye-frame unit vector (x right, y up) into the image.
  double px(const glm::dvec3& v) const { return cx + radius * v.x; }
  double py(const glm::dvec3& v) const { return cy - radius * v.y; }
};

// Lines of constant latitude and longitude of a search space, projected like the lights.
// Latitudes and longitudes every `step`, plus the space's boundary.
void drawGrid(cairo_t* cr, const Gizmo& g, double lon_min, double lon_max, double lat_max, double step,
              const Rgb& colour) {
  const bool full_circle = lon_max - lon_min >= 2.0 * kPi - 1e-9;
  cairo_save(cr);
  setColour(cr, colour, 0.85);
  cairo_set_line_width(cr, std::max(0.6, 0.9 * g.unit));
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  // Constant latitude: circles (arcs) of radius R sin(lat). Cairo's angle a puts a point
  // at (cos a, sin a) with y down, so longitude lon is at a = -lon.
  std::vector<double> lats;
  for (double lat = step; lat < lat_max - 1e-9; lat += step) lats.push_back(lat);
  lats.push_back(lat_max);
  for (double lat : lats) {
    const double r = g.radius * std::sin(lat);
    cairo_new_sub_path(cr);
    if (full_circle)
      cairo_arc(cr, g.cx, g.cy, r, 0.0, 2.0 * kPi);
    else
      cairo_arc_negative(cr, g.cx, g.cy, r, -lon_min, -lon_max);
    cairo_stroke(cr);
  }
  // Constant longitude: radial segments from the view axis to the boundary latitude.
  const double r_max = g.radius * std::sin(lat_max);
  const int n = static_cast<int>(std::lround((lon_max - lon_min) / step));
  for (int i = 0; i <= n; ++i) {
    if (full_circle && i == n) break;  // -pi and pi are the same line
    const double lon = lon_min + i * step;
    cairo_move_to(cr, g.cx, g.cy);
    cairo_line_to(cr, g.cx + r_max * std::cos(lon), g.cy - r_max * std::sin(lon));
    cairo_stroke(cr);
  }
  cairo_restore(cr);
}

// Strokes the current path twice: a wider dark outline, then the colour.
void strokeOutlined(cairo_t* cr, const Rgb& colour, double width, double outline) {
  setColour(cr, kOutline, 0.9);
  cairo_set_line_width(cr, width + 2.0 * outline);
  cairo_stroke_preserve(cr);
  setColour(cr, colour);
  cairo_set_line_width(cr, width);
  cairo_stroke(cr);
}

struct Mark {
  const Light* light;
  glm::dvec3 v;  // unit vector toward the light, eye frame
  double x, y;   // projected tip
  double dot;    // disc radius
  bool behind;   // z < 0
  bool on_axis;  // within kAxisTolerance of the view axis
};

void drawMark(cairo_t* cr, const Gizmo& g, const Mark& m) {
  const Rgb colour = roleColour(m.light->role);
  const double lw = std::max(1.2, 2.4 * g.unit), outline = std::max(0.8, 1.0 * g.unit);
  const double head_len = std::max(4.0, 8.0 * g.unit), head_half = 0.45 * head_len;
  cairo_save(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);

  const double dx = m.x - g.cx, dy = m.y - g.cy, len = std::hypot(dx, dy);
  if (!m.on_axis && len - m.dot > 1.5 * head_len) {
    const double ux = dx / len, uy = dy / len;
    // The arrow ends where it touches the disc.
    const double tip_x = m.x - ux * m.dot, tip_y = m.y - uy * m.dot;
    const double base_x = tip_x - ux * head_len, base_y = tip_y - uy * head_len;
    if (m.behind) {
      const double dash[] = {std::max(3.0, 5.0 * g.unit), std::max(2.0, 3.5 * g.unit)};
      cairo_set_dash(cr, dash, 2, 0.0);
    }
    cairo_move_to(cr, g.cx, g.cy);
    cairo_line_to(cr, base_x + ux * 0.5, base_y + uy * 0.5);
    strokeOutlined(cr, colour, lw, outline);
    cairo_set_dash(cr, nullptr, 0, 0.0);
    cairo_move_to(cr, tip_x, tip_y);
    cairo_line_to(cr, base_x - uy * head_half, base_y + ux * head_half);
    cairo_line_to(cr, base_x + uy * head_half, base_y - ux * head_half);
    cairo_close_path(cr);
    setColour(cr, colour);
    cairo_fill_preserve(cr);
    setColour(cr, kOutline, 0.9);
    cairo_set_line_width(cr, outline);
    cairo_stroke(cr);
  }
  cairo_new_path(cr);
  cairo_arc(cr, m.x, m.y, m.dot, 0.0, 2.0 * kPi);
  if (m.behind) {
    // A ring: the light is behind the object (the projection alone cannot tell).
    strokeOutlined(cr, colour, lw, outline);
  } else {
    setColour(cr, colour);
    cairo_fill_preserve(cr);
    setColour(cr, kOutline, 0.9);
    cairo_set_line_width(cr, outline);
    cairo_stroke(cr);
  }
  cairo_restore(cr);
}

// Places the intensity beside the tip, outward from the centre (upper right for a light
// on the view axis), clear of the disc, of earlier labels and of the image border.
// `placed` holds every disc (this mark's at `own`) and the labels placed so far.
void drawLabel(cairo_t* cr, const Gizmo& g, const Mark& m, double width, double height, std::vector<Box>& placed,
               std::size_t own) {
  const std::string text = intensityText(m.light->intensity);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  const double hw = 0.5 * ext.width, hh = 0.5 * ext.height, pad = std::max(2.0, 3.0 * g.unit);
  double ux = m.x - g.cx, uy = m.y - g.cy;
  const double len = std::hypot(ux, uy);
  if (m.on_axis || len < m.dot + 1.0) {
    ux = std::sqrt(0.5);
    uy = -std::sqrt(0.5);
  } else {
    ux /= len;
    uy /= len;
  }
  // Candidate places, best first: straight outward, then turned ever further from it,
  // then farther out. The first that clears the discs and earlier labels wins; if none
  // does, the outward one. Each stays inside the image.
  const double turns[] = {0.0, 35.0, -35.0, 70.0, -70.0, 110.0, -110.0, 180.0};
  auto place = [&](double turn_deg, double extra) {
    const double c = std::cos(turn_deg * kDeg), s = std::sin(turn_deg * kDeg);
    const double dx = c * ux - s * uy, dy = s * ux + c * uy;
    // From the tip to the label's centre: the disc, a gap, and the box's extent along
    // the direction (its support function).
    const double dist = m.dot + pad + std::abs(dx) * hw + std::abs(dy) * hh + extra;
    const double lx = std::clamp(m.x + dx * dist, hw + 1.0, width - hw - 1.0);
    const double ly = std::clamp(m.y + dy * dist, hh + 1.0, height - hh - 1.0);
    return Box{lx - hw - 1.0, ly - hh - 1.0, lx + hw + 1.0, ly + hh + 1.0};
  };
  Box box = place(0.0, 0.0);
  bool found = false;
  for (double extra : {0.0, 2.0 * hh + pad}) {
    for (double turn : turns) {
      const Box b = place(turn, extra);
      bool clear = true;
      for (std::size_t i = 0; i < placed.size() && clear; ++i) clear = i == own || !placed[i].overlaps(b);
      if (clear) {
        box = b;
        found = true;
        break;
      }
    }
    if (found) break;
  }
  const double lx = 0.5 * (box.x0 + box.x1), ly = 0.5 * (box.y0 + box.y1);
  placed.push_back(box);

  cairo_save(cr);
  cairo_move_to(cr, lx - hw - ext.x_bearing, ly - hh - ext.y_bearing);
  cairo_text_path(cr, text.c_str());
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  setColour(cr, kOutline, 0.95);
  cairo_set_line_width(cr, std::max(2.0, 3.0 * g.unit));
  cairo_stroke_preserve(cr);
  setColour(cr, roleColour(m.light->role));
  cairo_fill(cr);
  cairo_restore(cr);
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

// Label text size for a gizmo of this radius: 13 px at the default size on a 512-pixel
// image, never below 8 px.
double fontSize(double radius) { return std::max(8.0, 13.0 * radius / 76.8); }

}  // namespace

GizmoLayout lightGizmoLayout(int width, int height, const OverlayOptions& options) {
  // Radius 15 % of the smaller side (times scale, at most 40 %), in the bottom-left
  // corner with a margin wide enough for a label left of or below the rim: the largest
  // disc, a gap and "0.00" (about 2.5 em in DejaVu Sans Bold).
  const double side = std::min(width, height);
  GizmoLayout layout;
  layout.radius = std::min(0.15 * side * std::max(options.scale, 0.0), 0.40 * side);
  const double unit = layout.radius / 76.8;
  const double label =
      std::max(2.5, 0.09 * layout.radius) + std::max(2.0, 3.0 * unit) + 2.6 * fontSize(layout.radius) + 3.0;
  const double margin = std::max(0.0, std::min(label, 0.5 * side - layout.radius));
  layout.cx = margin + layout.radius;
  layout.cy = height - margin - layout.radius;
  return layout;
}

void drawLightOverlay(std::vector<std::uint8_t>& rgb, int width, int height, const std::vector<Light>& lights,
                      const OverlayOptions& options) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("drawLightOverlay: image size must be positive");
  if (rgb.size() != static_cast<std::size_t>(width) * height * 3)
    throw std::invalid_argument("drawLightOverlay: pixel count does not match the size");
  if (!std::isfinite(options.scale) || options.scale <= 0.0)
    throw std::invalid_argument("drawLightOverlay: scale must be finite and positive");
  if (lights.empty()) return;

  // Packed RGB -> Cairo's RGB24 (one native-endian 32-bit word per pixel, 0x00RRGGBB)
  // and back: lossless, so pixels Cairo does not touch come back unchanged.
  const int stride = cairo_format_stride_for_width(CAIRO_FORMAT_RGB24, width);
  if (stride <= 0) throw std::invalid_argument("drawLightOverlay: image too wide for Cairo");
  std::vector<unsigned char> data(static_cast<std::size_t>(stride) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * width + x) * 3];
      const std::uint32_t word = (std::uint32_t{p[0]} << 16) | (std::uint32_t{p[1]} << 8) | p[2];
      std::memcpy(&data[static_cast<std::size_t>(y) * stride + 4 * x], &word, 4);
    }
  {
    std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface(
        cairo_image_surface_create_for_data(data.data(), CAIRO_FORMAT_RGB24, width, height, stride));
    if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(std::string("drawLightOverlay: ") +
                               cairo_status_to_string(cairo_surface_status(surface.get())));
    std::unique_ptr<cairo_t, ContextDeleter> context(cairo_create(surface.get()));
    cairo_t* cr = context.get();
    cairo_set_antialias(cr, CAIRO_ANTIALIAS_BEST);

    const GizmoLayout layout = lightGizmoLayout(width, height, options);
    Gizmo g;
    g.cx = layout.cx;
    g.cy = layout.cy;
    g.radius = layout.radius;
    g.unit = layout.radius / 76.8;
    const double dot_max = std::max(2.5, 0.09 * g.radius);
    cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, fontSize(g.radius));

    // The view hemisphere: a translucent light disc so that the grids and the dark
    // outlines read on any image, and its rim.
    cairo_arc(cr, g.cx, g.cy, g.radius, 0.0, 2.0 * kPi);
    cairo_set_source_rgba(cr, 1.0, 1.0, 1.0, 0.35);
    cairo_fill_preserve(cr);
    setColour(cr, kOutline, 0.8);
    cairo_set_line_width(cr, std::max(1.0, 1.5 * g.unit));
    cairo_stroke(cr);

    const double step = kPi / 8.0;  // coarser than any search grid, so the lines stay readable
    if (options.show_accessory_grid) drawGrid(cr, g, -kPi, kPi, kPi / 2.0, step, kAccessoryGrid);
    if (options.show_key_grid) drawGrid(cr, g, 0.0, kPi, kPi / 3.0, step, kKeyGrid);

    // The view axis: a small cross at the centre.
    const double cross = std::max(2.0, 4.0 * g.unit);
    cairo_move_to(cr, g.cx - cross, g.cy);
    cairo_line_to(cr, g.cx + cross, g.cy);
    cairo_move_to(cr, g.cx, g.cy - cross);
    cairo_line_to(cr, g.cx, g.cy + cross);
    setColour(cr, kOutline, 0.8);
    cairo_set_line_width(cr, std::max(0.8, 1.0 * g.unit));
    cairo_stroke(cr);

    // Intensity is shown twice: as a number, and by the disc at the arrow's tip, whose
    // AREA is proportional to intensity / (the rig's largest intensity), with a floor so
    // that a faint light stays visible. The arrow itself has its true projected length,
    // so its tip sits on the grids at the light's direction; scaling the length by
    // intensity instead would confuse a weak light with one near the view axis.
    double max_intensity = 0.0;
    for (const Light& l : lights)
      if (std::isfinite(l.intensity)) max_intensity = std::max(max_intensity, l.intensity);
    std::vector<Mark> marks;
    for (const Light& l : lights) {
      Mark m{};
      m.light = &l;
      m.v = eyeVectorFromLonLat(l.direction);
      const double axis_angle = std::acos(std::clamp(std::abs(m.v.z), 0.0, 1.0));
      m.on_axis = axis_angle < kAxisTolerance;
      m.behind = m.v.z < 0.0;
      m.x = m.on_axis ? g.cx : g.px(m.v);
      m.y = m.on_axis ? g.cy : g.py(m.v);
      const double frac =
          max_intensity > 0.0 && std::isfinite(l.intensity) ? std::max(0.0, l.intensity) / max_intensity : 0.0;
      m.dot = std::max(0.3 * dot_max, dot_max * std::sqrt(frac));
      marks.push_back(m);
    }
    // Lights behind first, so the lights in front are drawn over them, and the discs on
    // the view axis over the arrows' common start; labels last.
    auto layer = [](const Mark& m) { return m.on_axis ? 2 : m.behind ? 0 : 1; };
    std::stable_sort(marks.begin(), marks.end(), [&](const Mark& a, const Mark& b) { return layer(a) < layer(b); });
    for (const Mark& m : marks) drawMark(cr, g, m);
    std::vector<Box> placed;  // the discs, then each label placed
    for (const Mark& m : marks) placed.push_back({m.x - m.dot, m.y - m.dot, m.x + m.dot, m.y + m.dot});
    for (std::size_t i = 0; i < marks.size(); ++i) drawLabel(cr, g, marks[i], width, height, placed, i);

    if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(std::string("drawLightOverlay: ") + cairo_status_to_string(cairo_status(cr)));
    cairo_surface_flush(surface.get());
  }
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      std::uint32_t word;
      std::memcpy(&word, &data[static_cast<std::size_t>(y) * stride + 4 * x], 4);
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * width + x) * 3];
      p[0] = static_cast<std::uint8_t>((word >> 16) & 0xFF);
      p[1] = static_cast<std::uint8_t>((word >> 8) & 0xFF);
      p[2] = static_cast<std::uint8_t>(word & 0xFF);
    }
}

}  // namespace keylight
