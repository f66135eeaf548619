#include <keylight/plot/chart.h>

#include <keylight/render/atomic_file.h>

#include <cairo-svg.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <stdexcept>

namespace keylight::chart {

namespace {
constexpr double kPi = std::numbers::pi;
}  // namespace

std::string format(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  return buf;
}

double text(const Pen& pen, double x, double y, const std::string& s, double size, double ax, double ay,
            const Colour& colour, bool bold, double angle, double max_width, double alpha) {
  selectFont(pen.cr, size * pen.u, bold);
  double w = textAdvance(pen.cr, s);
  if (max_width > 0.0 && w > max_width) {
    selectFont(pen.cr, size * pen.u * max_width / w, bold);
    w = textAdvance(pen.cr, s);
  }
  cairo_font_extents_t fe;
  cairo_font_extents(pen.cr, &fe);
  cairo_save(pen.cr);
  cairo_translate(pen.cr, x, y);
  cairo_rotate(pen.cr, angle);
  cairo_move_to(pen.cr, -ax * w, fe.ascent - ay * (fe.ascent + fe.descent));
  setColour(pen.cr, colour, alpha);
  cairo_show_text(pen.cr, s.c_str());
  cairo_restore(pen.cr);
  return w;
}

void haloText(const Pen& pen, double x, double y, const std::string& s, double size, double ax, double ay,
              const Colour& colour, double alpha) {
  selectFont(pen.cr, size * pen.u, false);
  const double w = textAdvance(pen.cr, s);
  cairo_font_extents_t fe;
  cairo_font_extents(pen.cr, &fe);
  cairo_save(pen.cr);
  cairo_move_to(pen.cr, x - ax * w, y + fe.ascent - ay * (fe.ascent + fe.descent));
  cairo_text_path(pen.cr, s.c_str());
  cairo_set_line_join(pen.cr, CAIRO_LINE_JOIN_ROUND);
  setColour(pen.cr, kPaper, 0.85 * alpha);
  cairo_set_line_width(pen.cr, 3.0 * pen.u);
  cairo_stroke_preserve(pen.cr);
  setColour(pen.cr, colour, alpha);
  cairo_fill(pen.cr);
  cairo_restore(pen.cr);
}

void setDash(const Pen& pen, double on, double off) {
  if (on <= 0.0 && off <= 0.0) {
    cairo_set_dash(pen.cr, nullptr, 0, 0.0);
    return;
  }
  const double d[] = {on * pen.u, off * pen.u};
  cairo_set_dash(pen.cr, d, 2, 0.0);
}

void addRect(const Pen& pen, const Rect& r) { cairo_rectangle(pen.cr, r.x, r.y, r.w, r.h); }

void clipTo(const Pen& pen, const Rect& r) {
  addRect(pen, r);
  cairo_clip(pen.cr);
}

void dot(const Pen& pen, double x, double y, double radius, const Colour& fill, double alpha) {
  cairo_new_path(pen.cr);
  cairo_arc(pen.cr, x, y, radius * pen.u, 0.0, 2.0 * kPi);
  setColour(pen.cr, fill, alpha);
  cairo_fill_preserve(pen.cr);
  setColour(pen.cr, kInk, 0.85 * alpha);
  cairo_set_line_width(pen.cr, 0.9 * pen.u);
  cairo_stroke(pen.cr);
}

void ring(const Pen& pen, double x, double y, double radius) {
  cairo_new_path(pen.cr);
  cairo_arc(pen.cr, x, y, radius * pen.u, 0.0, 2.0 * kPi);
  setColour(pen.cr, kInk, 0.9);
  cairo_set_line_width(pen.cr, 3.8 * pen.u);
  cairo_stroke_preserve(pen.cr);
  setColour(pen.cr, kPaper);
  cairo_set_line_width(pen.cr, 2.0 * pen.u);
  cairo_stroke(pen.cr);
}

void star(const Pen& pen, double x, double y, double radius, const Colour& fill) {
  cairo_new_path(pen.cr);
  for (int k = 0; k < 10; ++k) {
    const double r = (k % 2 ? 0.45 : 1.0) * radius * pen.u;
    const double t = -kPi / 2 + k * kPi / 5;
    if (k == 0)
      cairo_move_to(pen.cr, x + r * std::cos(t), y + r * std::sin(t));
    else
      cairo_line_to(pen.cr, x + r * std::cos(t), y + r * std::sin(t));
  }
  cairo_close_path(pen.cr);
  setColour(pen.cr, fill);
  cairo_fill_preserve(pen.cr);
  setColour(pen.cr, kInk);
  cairo_set_line_width(pen.cr, 1.2 * pen.u);
  cairo_stroke(pen.cr);
}

namespace {
void drawSwatch(const Pen& pen, const LegendEntry& e, double x, double y, double width) {
  cairo_t* cr = pen.cr;
  cairo_save(cr);
  cairo_new_path(cr);
  switch (e.swatch) {
    case Swatch::Line:
    case Swatch::ThinLine:
    case Swatch::Dashed:
    case Swatch::Dotted:
      if (e.swatch == Swatch::Dashed) setDash(pen, 6.0, 4.0);
      if (e.swatch == Swatch::Dotted) setDash(pen, 1.5, 3.0);
      cairo_move_to(cr, x, y);
      cairo_line_to(cr, x + width, y);
      setColour(cr, e.colour);
      cairo_set_line_width(cr, (e.swatch == Swatch::Line ? 2.6 : e.swatch == Swatch::Dashed ? 1.6 : 1.4) * pen.u);
      cairo_stroke(cr);
      break;
    case Swatch::Dot:
      dot(pen, x + 0.5 * width, y, 3.0, e.colour);
      break;
    case Swatch::Disc:
      dot(pen, x + 0.5 * width, y, 4.5, e.colour);
      break;
    case Swatch::WhiteRing:
      cairo_rectangle(cr, x, y - 8.0 * pen.u, width, 16.0 * pen.u);
      setColour(cr, colour255(59, 82, 139));  // a mid viridis colour behind the ring
      cairo_fill(cr);
      ring(pen, x + 0.5 * width, y, 5.0);
      break;
    case Swatch::Square:
      cairo_rectangle(cr, x + 0.5 * width - 6.0 * pen.u, y - 6.0 * pen.u, 12.0 * pen.u, 12.0 * pen.u);
      setColour(cr, e.colour);
      cairo_fill(cr);
      break;
  }
  cairo_restore(cr);
}
}  // namespace

void legend(const Pen& pen, double x, double y, double x_max, const std::vector<LegendEntry>& entries) {
  const double sw = 26.0 * pen.u, gap = 6.0 * pen.u, sep = 18.0 * pen.u, size = 12.0;
  double cx = x, cy = y;
  for (const LegendEntry& e : entries) {
    selectFont(pen.cr, size * pen.u, false);
    const double w = sw + gap + textAdvance(pen.cr, e.label);
    if (cx > x && cx + w > x_max) {
      cx = x;
      cy += 17.0 * pen.u;
    }
    drawSwatch(pen, e, cx, cy, sw);
    text(pen, cx + sw + gap, cy, e.label, size, 0.0, 0.5, kInk);
    cx += w + sep;
  }
}

void panelFrame(const Pen& pen, const Rect& r, const std::string& number, const std::string& heading) {
  cairo_save(pen.cr);
  addRect(pen, r);
  setColour(pen.cr, kFrameLine);
  cairo_set_line_width(pen.cr, 1.0 * pen.u);
  cairo_stroke(pen.cr);
  cairo_restore(pen.cr);
  const double u = pen.u;
  const double w = text(pen, r.x + 10.0 * u, r.y + 9.0 * u, number, 15.0, 0.0, 0.0, kKeyColour, true);
  text(pen, r.x + 10.0 * u + w + 8.0 * u, r.y + 9.0 * u, heading, 15.0, 0.0, 0.0, kInk, true, 0.0, r.w - w - 30.0 * u);
}

double Axes::px(double x) const {
  const double t = log_x ? (std::log10(x) - x0) / (x1 - x0) : (x - x0) / (x1 - x0);
  return r.x + t * r.w;
}

double Axes::py(double y) const {
  const double t = (y - y0) / (y1 - y0);
  return y_down ? r.y + t * r.h : r.y + r.h - t * r.h;
}

std::vector<double> niceTicks(double lo, double hi, int target, bool angles) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi <= lo || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  double step = 0.0;
  if (angles) {
    for (double s : {1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 45.0, 90.0, 180.0})
      if (s >= raw * 0.999) {
        step = s;
        break;
      }
  }
  if (step == 0.0) {
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
      if (m * mag >= raw * 0.999) {
        step = m * mag;
        break;
      }
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int i = 0; i < 1000; ++i) {
    const double t = first + i * step;
    if (t > hi + 1e-9 * step) break;
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

std::vector<double> logTicks(double lo, double hi) {
  std::vector<double> ticks;
  if (!(lo > 0.0) || !std::isfinite(hi) || hi <= lo) return ticks;
  for (int k = static_cast<int>(std::floor(std::log10(lo))); k <= static_cast<int>(std::ceil(std::log10(hi))); ++k)
    for (double m : {1.0, 2.0, 5.0}) {
      const double t = m * std::pow(10.0, k);
      if (t >= lo * (1.0 - 1e-12) && t <= hi * (1.0 + 1e-12)) ticks.push_back(t);
    }
  return ticks;
}

std::string tickLabel(double v, const std::vector<double>& ticks) {
  const double step = ticks.size() >= 2 ? ticks[1] - ticks[0] : std::max(std::abs(v), 1.0);
  int decimals = 0;
  while (decimals < 6 && std::abs(step * std::pow(10.0, decimals) - std::round(step * std::pow(10.0, decimals))) > 1e-6)
    ++decimals;
  return format("%.*f", decimals, v);
}

void drawAxes(const Pen& pen, const Axes& a, const std::vector<double>& xticks, const std::vector<double>& yticks,
              const AxesLabels& labels) {
  cairo_t* cr = pen.cr;
  const double u = pen.u;
  cairo_save(cr);
  addRect(pen, a.r);
  setColour(cr, kPaper);
  cairo_fill(cr);
  cairo_set_line_width(cr, 1.0 * u);
  setColour(cr, kGridLine);
  for (double t : xticks) {
    cairo_move_to(cr, a.px(t), a.r.y);
    cairo_line_to(cr, a.px(t), a.r.y + a.r.h);
  }
  for (double t : yticks) {
    cairo_move_to(cr, a.r.x, a.py(t));
    cairo_line_to(cr, a.r.x + a.r.w, a.py(t));
  }
  cairo_stroke(cr);
  addRect(pen, a.r);
  setColour(cr, kMuted);
  cairo_stroke(cr);
  const double tl = 4.0 * u;
  for (double t : xticks) {
    cairo_move_to(cr, a.px(t), a.r.y + a.r.h);
    cairo_line_to(cr, a.px(t), a.r.y + a.r.h + tl);
  }
  for (double t : yticks) {
    cairo_move_to(cr, a.r.x, a.py(t));
    cairo_line_to(cr, a.r.x - tl, a.py(t));
  }
  cairo_stroke(cr);
  cairo_restore(cr);
  const double f = labels.font;
  double widest_y = 0.0;
  if (labels.x_ticks)
    for (double t : xticks)
      text(pen, a.px(t), a.r.y + a.r.h + tl + 2.0 * u, labels.x_format ? labels.x_format(t) : tickLabel(t, xticks), f,
           0.5, 0.0, kInk);
  for (double t : yticks) {
    const std::string s = (labels.y_format ? labels.y_format(t) : tickLabel(t, yticks)) + labels.y_suffix;
    widest_y = std::max(widest_y, text(pen, a.r.x - tl - 3.0 * u, a.py(t), s, f, 1.0, 0.5, kInk));
  }
  if (!labels.x.empty())
    text(pen, a.r.x + a.r.w / 2, a.r.y + a.r.h + tl + 2.0 * u + 1.5 * f * u, labels.x, 1.15 * f, 0.5, 0.0, kInk);
  if (!labels.y.empty())
    text(pen, a.r.x - tl - 6.0 * u - widest_y - 0.4 * f * u, a.r.y + a.r.h / 2, labels.y, 1.15 * f, 0.5, 1.0, kInk,
         false, -kPi / 2);
}

void tracePolyline(const Pen& pen, const Axes& a, const std::vector<glm::dvec2>& points) {
  bool pen_down = false;
  for (const glm::dvec2& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      pen_down = false;
      continue;
    }
    if (pen_down)
      cairo_line_to(pen.cr, a.px(p.x), a.py(p.y));
    else
      cairo_move_to(pen.cr, a.px(p.x), a.py(p.y));
    pen_down = true;
  }
}

void strokePolyline(const Pen& pen, const Axes& a, const std::vector<glm::dvec2>& points, const Colour& colour,
                    double width, double alpha) {
  cairo_save(pen.cr);
  clipTo(pen, a.r);
  cairo_new_path(pen.cr);
  tracePolyline(pen, a, points);
  setColour(pen.cr, colour, alpha);
  cairo_set_line_width(pen.cr, width * pen.u);
  cairo_set_line_join(pen.cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke(pen.cr);
  cairo_restore(pen.cr);
}

void colourBar(const Pen& pen, const Rect& rin, double vmin, double vmax, const std::string& label, double font) {
  cairo_t* cr = pen.cr;
  // Whole pixels, so that the 1-pixel bands do not blend with the background.
  const Rect r{std::round(rin.x), std::round(rin.y), std::round(rin.w), std::round(rin.h)};
  for (int k = 0; k < static_cast<int>(r.h); ++k) {
    setColour(cr, viridis(1.0 - k / std::max(1.0, r.h - 1)));
    cairo_rectangle(cr, r.x, r.y + k, r.w, 1.0);
    cairo_fill(cr);
  }
  setColour(cr, kInk);
  cairo_set_line_width(cr, 1.0 * pen.u);
  addRect(pen, r);
  cairo_stroke(cr);
  const char* f = std::abs(vmax) >= 100 ? "%.0f" : (std::abs(vmax) >= 10 ? "%.1f" : "%.3g");
  for (int k = 0; k <= 4; ++k) {
    const double y = r.y + r.h - r.h * k / 4.0;
    cairo_move_to(cr, r.x + r.w, y);
    cairo_line_to(cr, r.x + r.w + 4.0 * pen.u, y);
    cairo_stroke(cr);
    text(pen, r.x + r.w + 7.0 * pen.u, y, format(f, vmin + (vmax - vmin) * k / 4.0), font, 0.0, 0.5, kInk);
  }
  if (!label.empty()) text(pen, r.x + r.w / 2, r.y - 0.5 * font * pen.u, label, font, 0.5, 1.0, kInk);
}

void paintPixels(const Pen& pen, const Rect& r, const std::function<Colour(int, int)>& rgb) {
  const int w = static_cast<int>(r.w), h = static_cast<int>(r.h);
  if (w <= 0 || h <= 0) return;
  cairo_surface_t* img = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  if (cairo_surface_status(img) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(img);
    return;
  }
  cairo_surface_flush(img);
  unsigned char* data = cairo_image_surface_get_data(img);
  const int stride = cairo_image_surface_get_stride(img);
  auto byte = [](double v) { return static_cast<std::uint32_t>(std::clamp(std::lround(v * 255.0), 0L, 255L)); };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Colour k = rgb(x, y);
      const std::uint32_t word = (byte(k.r) << 16) | (byte(k.g) << 8) | byte(k.b);
      std::memcpy(data + static_cast<std::size_t>(y) * stride + 4 * x, &word, 4);
    }
  cairo_surface_mark_dirty(img);
  cairo_save(pen.cr);
  cairo_set_source_surface(pen.cr, img, r.x, r.y);
  cairo_pattern_set_filter(cairo_get_source(pen.cr), CAIRO_FILTER_NEAREST);
  addRect(pen, r);
  cairo_fill(pen.cr);
  cairo_restore(pen.cr);
  cairo_surface_destroy(img);
}

void heatMap(const Pen& pen, const Axes& a, const SphericalGrid& grid, std::span<const float> values, double vmin,
             double vmax) {
  constexpr double kDeg = 180.0 / kPi;
  const double h = grid.step * kDeg;
  const int n = std::min<int>(grid.size(), static_cast<int>(values.size()));
  for (int i = 0; i < n; ++i) {
    const LonLat d = grid.node(i);
    const double v = values[static_cast<std::size_t>(i)];
    setColour(pen.cr, std::isfinite(v) ? viridis(vmax > vmin ? (v - vmin) / (vmax - vmin) : 0.5) : kMissing);
    const double xa = a.px(d.lon * kDeg - h / 2), xb = a.px(d.lon * kDeg + h / 2);
    const double ya = a.py(d.lat * kDeg - h / 2), yb = a.py(d.lat * kDeg + h / 2);
    const double top = std::min(ya, yb), bottom = std::max(ya, yb);
    cairo_rectangle(pen.cr, std::floor(xa), std::floor(top), std::ceil(xb) - std::floor(xa),
                    std::ceil(bottom) - std::floor(top));
    cairo_fill(pen.cr);
  }
}

Figure::Figure(int width, int height, double u) {
  surface_ = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  pen_ = {cairo_create(surface_), u};
  cairo_set_antialias(pen_.cr, CAIRO_ANTIALIAS_BEST);
  setColour(pen_.cr, kPaper);
  cairo_paint(pen_.cr);
}

Figure::~Figure() {
  cairo_destroy(pen_.cr);
  cairo_surface_destroy(surface_);
}

namespace {
void check(cairo_status_t status, const std::filesystem::path& file, const char* what) {
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(file.string() + ": cannot write the " + what + ": " + cairo_status_to_string(status));
}
}  // namespace

void writePng(const std::filesystem::path& file, int width, int height, const Drawing& draw) {
  writeFileAtomically(file, [&](const std::filesystem::path& tmp) {
    std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
        cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height), &cairo_surface_destroy);
    check(cairo_surface_status(surface.get()), file, "PNG");
    {
      std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surface.get()), &cairo_destroy);
      cairo_set_antialias(cr.get(), CAIRO_ANTIALIAS_BEST);
      draw(cr.get());
      check(cairo_status(cr.get()), file, "PNG");
    }
    cairo_surface_flush(surface.get());
    check(cairo_surface_write_to_png(surface.get(), tmp.c_str()), file, "PNG");
  });
}

void Figure::writePng(const std::filesystem::path& file) const {
  check(cairo_status(pen_.cr), file, "PNG");
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  cairo_surface_flush(surface_);
  writeFileAtomically(file, [&](const std::filesystem::path& tmp) {
    check(cairo_surface_write_to_png(surface_, tmp.c_str()), file, "PNG");
  });
}

void writeSvg(const std::filesystem::path& file, int width, int height, const Drawing& draw) {
  writeFileAtomically(file, [&](const std::filesystem::path& tmp) {
    std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
        cairo_svg_surface_create(tmp.c_str(), width, height), &cairo_surface_destroy);
    check(cairo_surface_status(surface.get()), file, "SVG");
    cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_PX);
    {
      std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surface.get()), &cairo_destroy);
      draw(cr.get());
      check(cairo_status(cr.get()), file, "SVG");
    }
    cairo_surface_finish(surface.get());  // writes the file
    check(cairo_surface_status(surface.get()), file, "SVG");
  });
}

}  // namespace keylight::chart
