#include <keylight/plot/landscape_image.h>
#include <keylight/plot/palette.h>
#include <keylight/render/image_io.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

// 8-bit sRGB pixels of the palette's colours.
using Rgb = std::array<std::uint8_t, 3>;
constexpr Rgb pixelOf(const Colour& c) {
  return {static_cast<std::uint8_t>(c.r * 255.0 + 0.5), static_cast<std::uint8_t>(c.g * 255.0 + 0.5),
          static_cast<std::uint8_t>(c.b * 255.0 + 0.5)};
}
constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kWhite = pixelOf(kPaper);
constexpr Rgb kGrey = pixelOf(kMissing);

class Canvas {
 public:
  Canvas(int width, int height)
      : width_(width), height_(height), pixels_(static_cast<std::size_t>(width) * height * 3, 0) {}
  void set(int x, int y, Rgb c) {
    const std::size_t k = (static_cast<std::size_t>(y) * width_ + x) * 3;
    pixels_[k] = c[0];
    pixels_[k + 1] = c[1];
    pixels_[k + 2] = c[2];
  }
  void fill(int x0, int y0, int w, int h, Rgb c) {
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) set(x, y, c);
  }
  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<std::uint8_t>& pixels() const { return pixels_; }

 private:
  int width_, height_;
  std::vector<std::uint8_t> pixels_;
};

}  // namespace

void writeLandscapePng(const std::filesystem::path& file, const SphericalGrid& grid, const std::vector<float>& slice,
                       int optimum_index, int cell_pixels) {
  if (grid.size() <= 0) throw std::invalid_argument("writeLandscapePng: empty grid");
  if (slice.size() != static_cast<std::size_t>(grid.size()))
    throw std::invalid_argument("writeLandscapePng: slice has " + std::to_string(slice.size()) + " values for " +
                                std::to_string(grid.size()) + " nodes");
  if (optimum_index < -1 || optimum_index >= grid.size())
    throw std::invalid_argument("writeLandscapePng: optimum index " + std::to_string(optimum_index) +
                                " outside the grid");
  if (cell_pixels < 1 || cell_pixels > 64)
    throw std::invalid_argument("writeLandscapePng: cell_pixels must be in [1, 64]");

  const int c = cell_pixels;
  Canvas canvas((grid.lon_count + 5) * c, (grid.lat_count + 2) * c);  // black: the border

  float lo = std::numeric_limits<float>::infinity(), hi = -std::numeric_limits<float>::infinity();
  for (const float v : slice)
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  const double range = static_cast<double>(hi) - static_cast<double>(lo);
  auto colour = [&](float v) -> Rgb {
    if (std::isnan(v)) return kGrey;
    if (!(range > 0.0) || !std::isfinite(range)) {
      // Flat (or only infinite) slices: +-inf go to the ends, finite values to the middle.
      if (std::isinf(v)) return viridis8(v > 0 ? 1.0 : 0.0);
      return viridis8(0.5);
    }
    return viridis8((static_cast<double>(v) - lo) / range);
  };

  // Latitude index j is the row, so latitude 0 (the headlight pole) is the top row.
  const int map_x = c, map_y = c, map_w = grid.lon_count * c, map_h = grid.lat_count * c;
  for (int j = 0; j < grid.lat_count; ++j)
    for (int i = 0; i < grid.lon_count; ++i)
      canvas.fill(map_x + i * c, map_y + j * c, c, c, colour(slice[static_cast<std::size_t>(grid.index(i, j))]));

  // Colour bar: maximum at the top, like the map's brightest cells.
  const int bar_x = (grid.lon_count + 2) * c, bar_w = 2 * c;
  for (int k = 0; k < map_h; ++k) {
    const double t = map_h > 1 ? 1.0 - static_cast<double>(k) / (map_h - 1) : 1.0;
    canvas.fill(bar_x, map_y + k, bar_w, 1, viridis8(t));
  }

  if (optimum_index >= 0) {
    const int cx = map_x + grid.lonIndex(optimum_index) * c + c / 2;
    const int cy = map_y + grid.latIndex(optimum_index) * c + c / 2;
    const int arm = std::max(3, 2 * c), half = c / 4;  // white arm length, half thickness
    auto in_cross = [&](int dx, int dy, int grow) {
      return (std::abs(dx) <= arm + grow && std::abs(dy) <= half + grow) ||
             (std::abs(dy) <= arm + grow && std::abs(dx) <= half + grow);
    };
    // Clipped to the map: the cross marks a cell, and drawing into the border or the bar
    // would make them read as data.
    for (int y = std::max(map_y, cy - arm - 1); y <= std::min(map_y + map_h - 1, cy + arm + 1); ++y)
      for (int x = std::max(map_x, cx - arm - 1); x <= std::min(map_x + map_w - 1, cx + arm + 1); ++x) {
        if (in_cross(x - cx, y - cy, 0))
          canvas.set(x, y, kWhite);
        else if (in_cross(x - cx, y - cy, 1))
          canvas.set(x, y, kBlack);  // outline: visible on the bright end of viridis too
      }
  }

  writeImage8(file, canvas.width(), canvas.height(), 3, canvas.pixels());
}

}  // namespace keylight
