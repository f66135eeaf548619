#include <keylight/planner/landscape_image.h>
#include <keylight/render/image_io.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

// matplotlib's viridis (van der Walt and Smith, CC0), 256 entries rounded to 8 bits. A
// perceptually uniform map, readable in grey scale and by colour-blind viewers, so that
// the eye reads landscape heights from the picture without a legend.
constexpr std::uint8_t kViridis[256][3] = {
    {68, 1, 84}, {68, 2, 86}, {69, 4, 87}, {69, 5, 89}, {70, 7, 90}, {70, 8, 92},
    {70, 10, 93}, {70, 11, 94}, {71, 13, 96}, {71, 14, 97}, {71, 16, 99}, {71, 17, 100},
    {71, 19, 101}, {72, 20, 103}, {72, 22, 104}, {72, 23, 105}, {72, 24, 106}, {72, 26, 108},
    {72, 27, 109}, {72, 28, 110}, {72, 29, 111}, {72, 31, 112}, {72, 32, 113}, {72, 33, 115},
    {72, 35, 116}, {72, 36, 117}, {72, 37, 118}, {72, 38, 119}, {72, 40, 120}, {72, 41, 121},
    {71, 42, 122}, {71, 44, 122}, {71, 45, 123}, {71, 46, 124}, {71, 47, 125}, {70, 48, 126},
    {70, 50, 126}, {70, 51, 127}, {70, 52, 128}, {69, 53, 129}, {69, 55, 129}, {69, 56, 130},
    {68, 57, 131}, {68, 58, 131}, {68, 59, 132}, {67, 61, 132}, {67, 62, 133}, {66, 63, 133},
    {66, 64, 134}, {66, 65, 134}, {65, 66, 135}, {65, 68, 135}, {64, 69, 136}, {64, 70, 136},
    {63, 71, 136}, {63, 72, 137}, {62, 73, 137}, {62, 74, 137}, {62, 76, 138}, {61, 77, 138},
    {61, 78, 138}, {60, 79, 138}, {60, 80, 139}, {59, 81, 139}, {59, 82, 139}, {58, 83, 139},
    {58, 84, 140}, {57, 85, 140}, {57, 86, 140}, {56, 88, 140}, {56, 89, 140}, {55, 90, 140},
    {55, 91, 141}, {54, 92, 141}, {54, 93, 141}, {53, 94, 141}, {53, 95, 141}, {52, 96, 141},
    {52, 97, 141}, {51, 98, 141}, {51, 99, 141}, {50, 100, 142}, {50, 101, 142}, {49, 102, 142},
    {49, 103, 142}, {49, 104, 142}, {48, 105, 142}, {48, 106, 142}, {47, 107, 142}, {47, 108, 142},
    {46, 109, 142}, {46, 110, 142}, {46, 111, 142}, {45, 112, 142}, {45, 113, 142}, {44, 113, 142},
    {44, 114, 142}, {44, 115, 142}, {43, 116, 142}, {43, 117, 142}, {42, 118, 142}, {42, 119, 142},
    {42, 120, 142}, {41, 121, 142}, {41, 122, 142}, {41, 123, 142}, {40, 124, 142}, {40, 125, 142},
    {39, 126, 142}, {39, 127, 142}, {39, 128, 142}, {38, 129, 142}, {38, 130, 142}, {38, 130, 142},
    {37, 131, 142}, {37, 132, 142}, {37, 133, 142}, {36, 134, 142}, {36, 135, 142}, {35, 136, 142},
    {35, 137, 142}, {35, 138, 141}, {34, 139, 141}, {34, 140, 141}, {34, 141, 141}, {33, 142, 141},
    {33, 143, 141}, {33, 144, 141}, {33, 145, 140}, {32, 146, 140}, {32, 146, 140}, {32, 147, 140},
    {31, 148, 140}, {31, 149, 139}, {31, 150, 139}, {31, 151, 139}, {31, 152, 139}, {31, 153, 138},
    {31, 154, 138}, {30, 155, 138}, {30, 156, 137}, {30, 157, 137}, {31, 158, 137}, {31, 159, 136},
    {31, 160, 136}, {31, 161, 136}, {31, 161, 135}, {31, 162, 135}, {32, 163, 134}, {32, 164, 134},
    {33, 165, 133}, {33, 166, 133}, {34, 167, 133}, {34, 168, 132}, {35, 169, 131}, {36, 170, 131},
    {37, 171, 130}, {37, 172, 130}, {38, 173, 129}, {39, 173, 129}, {40, 174, 128}, {41, 175, 127},
    {42, 176, 127}, {44, 177, 126}, {45, 178, 125}, {46, 179, 124}, {47, 180, 124}, {49, 181, 123},
    {50, 182, 122}, {52, 182, 121}, {53, 183, 121}, {55, 184, 120}, {56, 185, 119}, {58, 186, 118},
    {59, 187, 117}, {61, 188, 116}, {63, 188, 115}, {64, 189, 114}, {66, 190, 113}, {68, 191, 112},
    {70, 192, 111}, {72, 193, 110}, {74, 193, 109}, {76, 194, 108}, {78, 195, 107}, {80, 196, 106},
    {82, 197, 105}, {84, 197, 104}, {86, 198, 103}, {88, 199, 101}, {90, 200, 100}, {92, 200, 99},
    {94, 201, 98}, {96, 202, 96}, {99, 203, 95}, {101, 203, 94}, {103, 204, 92}, {105, 205, 91},
    {108, 205, 90}, {110, 206, 88}, {112, 207, 87}, {115, 208, 86}, {117, 208, 84}, {119, 209, 83},
    {122, 209, 81}, {124, 210, 80}, {127, 211, 78}, {129, 211, 77}, {132, 212, 75}, {134, 213, 73},
    {137, 213, 72}, {139, 214, 70}, {142, 214, 69}, {144, 215, 67}, {147, 215, 65}, {149, 216, 64},
    {152, 216, 62}, {155, 217, 60}, {157, 217, 59}, {160, 218, 57}, {162, 218, 55}, {165, 219, 54},
    {168, 219, 52}, {170, 220, 50}, {173, 220, 48}, {176, 221, 47}, {178, 221, 45}, {181, 222, 43},
    {184, 222, 41}, {186, 222, 40}, {189, 223, 38}, {192, 223, 37}, {194, 223, 35}, {197, 224, 33},
    {200, 224, 32}, {202, 225, 31}, {205, 225, 29}, {208, 225, 28}, {210, 226, 27}, {213, 226, 26},
    {216, 226, 25}, {218, 227, 25}, {221, 227, 24}, {223, 227, 24}, {226, 228, 24}, {229, 228, 25},
    {231, 228, 25}, {234, 229, 26}, {236, 229, 27}, {239, 229, 28}, {241, 229, 29}, {244, 230, 30},
    {246, 230, 32}, {248, 230, 33}, {251, 231, 35}, {253, 231, 37},
};

using Rgb = std::array<std::uint8_t, 3>;
constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kGrey{128, 128, 128};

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

Rgb viridis8(double t) {
  if (std::isnan(t)) t = 0.0;
  const int k = static_cast<int>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0));
  return {kViridis[k][0], kViridis[k][1], kViridis[k][2]};
}

void writeLandscapePng(const std::filesystem::path& file, const SphericalGrid& grid,
                       const std::vector<float>& slice, int optimum_index, int cell_pixels) {
  if (grid.size() <= 0) throw std::invalid_argument("writeLandscapePng: empty grid");
  if (slice.size() != static_cast<std::size_t>(grid.size()))
    throw std::invalid_argument("writeLandscapePng: slice has " + std::to_string(slice.size()) +
                                " values for " + std::to_string(grid.size()) + " nodes");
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
