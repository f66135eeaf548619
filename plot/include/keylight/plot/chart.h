#pragma once
// The chart kit every figure of Keylight is drawn with (the light-path plot, the
// benchmarks' charts and figures): a pen that scales with the figure, anchored text,
// markers, legends, axes with grid lines and ticks, polylines, a viridis colour bar, and
// the PNG and SVG writers. Colours come from palette.h, the typeface from canvas.h.

#include <keylight/planner/spherical_grid.h>
#include <keylight/plot/canvas.h>
#include <keylight/plot/palette.h>

#include <glm/vec2.hpp>

#include <cairo.h>

#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace keylight::chart {

// A rectangle in pixels, y down.
struct Rect {
  double x = 0.0, y = 0.0, w = 0.0, h = 0.0;
};

// The context a figure is drawn in: Cairo's, and `u`, the scale of every size in the
// kit (font sizes, line widths, marker radii are given for u = 1 and multiplied by it).
struct Pen {
  cairo_t* cr = nullptr;
  double u = 1.0;
};

// Text anchored at (x, y): ax 0 / 0.5 / 1 = left / centre / right end, ay 0 / 0.5 / 1 =
// top / middle / bottom of the font box; rotated by `angle` (radians; negative turns
// counter-clockwise on screen, as Cairo's y points down). Shrinks to `max_width` when
// given and the text is wider. Returns the drawn width.
double text(const Pen& pen, double x, double y, const std::string& s, double size, double ax, double ay,
            const Colour& colour, bool bold = false, double angle = 0.0, double max_width = 0.0, double alpha = 1.0);
// Text with a light halo, for labels drawn over lines.
void haloText(const Pen& pen, double x, double y, const std::string& s, double size, double ax, double ay,
              const Colour& colour, double alpha = 1.0);
// printf into a std::string.
std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

void setDash(const Pen& pen, double on, double off);  // in u; setDash(pen, 0, 0) clears it
void addRect(const Pen& pen, const Rect& r);          // the rectangle as a path
void clipTo(const Pen& pen, const Rect& r);

// A filled disc with a dark outline (a point, an optimum's dot, the key's disc).
void dot(const Pen& pen, double x, double y, double radius, const Colour& fill, double alpha = 1.0);
// A white ring with a dark outline: a point over a heat map.
void ring(const Pen& pen, double x, double y, double radius);
// A five-pointed star with a dark outline.
void star(const Pen& pen, double x, double y, double radius, const Colour& fill);

// A legend: entries in a row from (x, y) (y = the row's middle), wrapping at x_max. Dot
// and Disc are dot()s of radius 3 and 4.5, Square a filled 12-px square, WhiteRing a
// ring() over a mid viridis patch; each in the entry's colour.
enum class Swatch { Line, ThinLine, Dashed, Dotted, Dot, Disc, WhiteRing, Square };
struct LegendEntry {
  Swatch swatch;
  Colour colour;
  std::string label;
};
void legend(const Pen& pen, double x, double y, double x_max, const std::vector<LegendEntry>& entries);

// A panel's frame with its number (in the key's colour) and heading.
void panelFrame(const Pen& pen, const Rect& r, const std::string& number, const std::string& heading);

// The data-to-pixel mapping of one plot: x0..x1 across r (log10 of x when log_x), y0..y1
// upward (downward when y_down).
struct Axes {
  Rect r;
  double x0 = 0.0, x1 = 1.0, y0 = 0.0, y1 = 1.0;
  bool log_x = false;
  bool y_down = false;
  double px(double x) const;
  double py(double y) const;
};

// About `target` round tick positions within [lo, hi]: steps of 1, 2, 2.5, 5 x 10^k, or
// with `angles` of 1, 2, 5, 10, 15, 30, 45, 90, 180 (degrees). Empty for an empty range.
std::vector<double> niceTicks(double lo, double hi, int target, bool angles = false);
// Ticks at 1, 2, 5 x 10^k inside [lo, hi] (lo > 0), for a log axis.
std::vector<double> logTicks(double lo, double hi);
// A tick's label with as many decimals as the ticks' step needs.
std::string tickLabel(double v, const std::vector<double>& ticks);

struct AxesLabels {
  std::string x, y;                             // axis titles; empty: none
  bool x_ticks = true;                          // label the x ticks (off for stacked plots sharing an x axis)
  std::string y_suffix;                         // appended to each y tick label (a unit, a degree sign)
  double font = 11.0;                           // tick labels; titles are 1.15 x
  std::function<std::string(double)> x_format;  // default tickLabel
  std::function<std::string(double)> y_format;
};
// White background, grid lines at the ticks, the frame, tick marks, tick labels, titles.
void drawAxes(const Pen& pen, const Axes& a, const std::vector<double>& xticks, const std::vector<double>& yticks,
              const AxesLabels& labels = {});

// Adds a polyline through the finite points to the path (it breaks at non-finite ones).
void tracePolyline(const Pen& pen, const Axes& a, const std::vector<glm::dvec2>& points);
// Strokes it, clipped to the axes' rectangle.
void strokePolyline(const Pen& pen, const Axes& a, const std::vector<glm::dvec2>& points, const Colour& colour,
                    double width, double alpha = 1.0);

// A vertical viridis bar from vmin (bottom) to vmax (top) with five labelled ticks.
void colourBar(const Pen& pen, const Rect& r, double vmin, double vmax, const std::string& label, double font = 12.0);

// Paints a whole-pixel image over r: pixel (x, y) of the r.w x r.h image gets rgb(x, y)
// (no smoothing when the surface scales it).
void paintPixels(const Pen& pen, const Rect& r, const std::function<Colour(int, int)>& rgb);

// A light-direction slice as a heat map: each grid node a cell centred on its direction
// (axes in degrees of longitude and latitude), viridis from vmin to vmax, NaN grey.
void heatMap(const Pen& pen, const Axes& a, const SphericalGrid& grid, std::span<const float> values, double vmin,
             double vmax);

// A raster figure drawn step by step: white paper of width x height, then writePng.
class Figure {
 public:
  Figure(int width, int height, double u = 1.0);
  ~Figure();
  Figure(const Figure&) = delete;
  Figure& operator=(const Figure&) = delete;
  cairo_t* cr() const { return pen_.cr; }
  const Pen& pen() const { return pen_; }
  // Atomically; creates the folder. Throws std::runtime_error "FILE: cannot write the PNG".
  void writePng(const std::filesystem::path& file) const;

 private:
  cairo_surface_t* surface_ = nullptr;
  Pen pen_;
};

// Draws a w x h figure with `draw` and writes it as PNG (or SVG, in px units), atomically:
// a failure leaves no file. Throws std::runtime_error "FILE: cannot write the PNG: why".
using Drawing = std::function<void(cairo_t*)>;
void writePng(const std::filesystem::path& file, int width, int height, const Drawing& draw);
void writeSvg(const std::filesystem::path& file, int width, int height, const Drawing& draw);

}  // namespace keylight::chart
