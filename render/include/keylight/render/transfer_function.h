#pragma once
// ParaView transfer-function presets and the lookup table the ray caster samples.

#include <glm/glm.hpp>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace keylight {

// One ParaView preset: colour nodes (x, r, g, b) and scalar-opacity nodes
// (x, opacity, midpoint, sharpness), positions in data units.
struct TransferFunction {
  enum class ColorSpace { RGB, Lab, HSV };
  struct ColorNode {
    double x;
    glm::dvec3 rgb;
  };
  struct OpacityNode {
    double x;
    double opacity;
    double midpoint = 0.5;
    double sharpness = 0.0;
  };
  std::string name;
  ColorSpace color_space = ColorSpace::RGB;
  std::vector<ColorNode> color;
  std::vector<OpacityNode> opacity;
  // ParaView's "scalar opacity unit distance": the opacity of a node is the opacity of a
  // slab this thick (world units).
  double opacity_unit_distance = 1.0;

  // Evaluations at a scalar value, exactly as VTK evaluates its piecewise functions
  // (vtkPiecewiseFunction midpoint/sharpness Hermite form; clamped outside the nodes).
  glm::dvec3 colorAt(double x) const;
  double opacityAt(double x) const;
};

// Parses a ParaView preset: a single object or an array of objects (the first one, or the
// one whose Name equals `name` if given). Throws std::runtime_error "SOURCE: problem" for
// missing RGBPoints/Points, lengths that are not multiples of 4, NaN/inf, unsorted points,
// opacities outside [0, 1], midpoint outside (0, 1) or sharpness outside [0, 1].
TransferFunction transferFunctionFromJson(const nlohmann::json& json, std::string_view source,
                                          std::string_view name = {});
TransferFunction loadTransferFunction(const std::filesystem::path& file, std::string_view name = {});
nlohmann::json transferFunctionToJson(const TransferFunction& tf);

// Colour and extinction per world unit, tabulated over [x_min, x_max] for the hot loop.
// Extinction tau = -ln(1 - opacity) / opacity_unit_distance, so a step of length s has
// opacity 1 - exp(-tau s): ParaView's opacity correction.
struct TransferTable {
  double x_min = 0.0;
  double x_max = 1.0;
  double inv_bin = 1.0;            // (entries - 1) / (x_max - x_min)
  std::vector<glm::vec4> entries;  // rgb, tau
  // Sparse table of tau maxima: level k holds max over entries [i, i + 2^k), for the
  // empty-space test of a value range in O(1).
  std::vector<std::vector<float>> range_max_tau;
};

TransferTable buildTransferTable(const TransferFunction& tf, double x_min, double x_max, int entries = 4096);

// The largest extinction the table assigns to any value in [lo, hi] (conservative: the
// bins that straddle the ends are included). 0 means the range is invisible.
float maxExtinctionInRange(const TransferTable& table, float lo, float hi);

// Per-sample lookup with linear interpolation between table entries; plain inline so a
// CUDA kernel can use the same code.
// Entry u of a table (fractional: linear between entries, clamped at the ends).
inline glm::vec4 interpolateTable(const std::vector<glm::vec4>& entries, float u) {
  const int last = static_cast<int>(entries.size()) - 1;
  if (!(u > 0.0f)) return entries.front();  // also NaN: never an index from it
  if (u >= static_cast<float>(last)) return entries.back();
  const int i = static_cast<int>(u);
  const float f = u - static_cast<float>(i);
  return entries[i] * (1.0f - f) + entries[i + 1] * f;
}

inline glm::vec4 lookupTransfer(const TransferTable& table, float x) {
  return interpolateTable(table.entries, static_cast<float>((x - table.x_min) * table.inv_bin));
}

// CIELAB (D65) of a linear RGB colour with sRGB primaries, as vtkMath::RGBToLab
// (L in [0, 100], a and b roughly in [-128, 128]).
glm::dvec3 linearRgbToLab(const glm::dvec3& rgb);

// Clamp for the opacity -> extinction map: opacity 1 would be infinite extinction.
inline constexpr double kMaxNodeOpacity = 0.9999;

}  // namespace keylight
