#include <keylight/camera_paths/json_file.h>
#include <keylight/render/transfer_function.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace keylight {
namespace {

[[noreturn]] void fail(std::string_view source, const std::string& problem) {
  throw std::runtime_error(std::string(source) + ": " + problem);
}

// vtkPiecewiseFunction's interpolation between node values y1 and y2 at normalised
// position t in [0, 1], with the left node's midpoint and sharpness
// (vtkPiecewiseFunction::GetTable, VTK 9).
double vtkPiecewiseInterpolate(double y1, double y2, double t, double midpoint, double sharpness) {
  t = (t < midpoint) ? 0.5 * t / midpoint : 0.5 + 0.5 * (t - midpoint) / (1.0 - midpoint);
  if (sharpness > 0.99) return t < 0.5 ? y1 : y2;
  if (sharpness < 0.01) return (1.0 - t) * y1 + t * y2;
  // Sharper curves are compressed toward a step, then a Hermite curve with one slope
  // (scaled by 1 - sharpness) at both ends.
  if (t < 0.5) {
    t = 0.5 * std::pow(t * 2.0, 1.0 + 10.0 * sharpness);
  } else if (t > 0.5) {
    t = 1.0 - 0.5 * std::pow((1.0 - t) * 2.0, 1.0 + 10.0 * sharpness);
  }
  const double ss = t * t, sss = ss * t;
  const double h1 = 2.0 * sss - 3.0 * ss + 1.0;
  const double h2 = -2.0 * sss + 3.0 * ss;
  const double h3 = sss - 2.0 * ss + t;
  const double h4 = sss - ss;
  const double slope = (1.0 - sharpness) * (y2 - y1);
  const double y = h1 * y1 + h2 * y2 + h3 * slope + h4 * slope;
  return std::clamp(y, std::min(y1, y2), std::max(y1, y2));
}

// sRGB-primaries linear RGB <-> CIELAB (D65), as vtkMath::RGBToLab does (no gamma).
glm::dvec3 rgbToLab(glm::dvec3 c) { return linearRgbToLab(c); }

}  // namespace

glm::dvec3 linearRgbToLab(const glm::dvec3& c) {
  const double x = (0.4124 * c.r + 0.3576 * c.g + 0.1805 * c.b) / 0.9505;
  const double y = (0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b) / 1.0;
  const double z = (0.0193 * c.r + 0.1192 * c.g + 0.9505 * c.b) / 1.089;
  auto f = [](double v) { return v > 0.008856 ? std::cbrt(v) : 7.787 * v + 16.0 / 116.0; };
  const double fx = f(x), fy = f(y), fz = f(z);
  return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

namespace {

glm::dvec3 labToRgb(glm::dvec3 lab) {
  const double fy = (lab.x + 16.0) / 116.0;
  const double fx = fy + lab.y / 500.0;
  const double fz = fy - lab.z / 200.0;
  auto finv = [](double f) { return f * f * f > 0.008856 ? f * f * f : (f - 16.0 / 116.0) / 7.787; };
  const double x = 0.9505 * finv(fx), y = finv(fy), z = 1.089 * finv(fz);
  return glm::clamp(glm::dvec3(3.2406 * x - 1.5372 * y - 0.4986 * z, -0.9689 * x + 1.8758 * y + 0.0415 * z,
                               0.0557 * x - 0.2040 * y + 1.0570 * z),
                    0.0, 1.0);
}

glm::dvec3 rgbToHsv(glm::dvec3 c) {
  const double mx = std::max({c.r, c.g, c.b}), mn = std::min({c.r, c.g, c.b});
  const double d = mx - mn;
  double h = 0.0;
  if (d > 0.0) {
    if (mx == c.r)
      h = std::fmod((c.g - c.b) / d + 6.0, 6.0);
    else if (mx == c.g)
      h = (c.b - c.r) / d + 2.0;
    else
      h = (c.r - c.g) / d + 4.0;
    h /= 6.0;
  }
  return {h, mx > 0.0 ? d / mx : 0.0, mx};
}

glm::dvec3 hsvToRgb(glm::dvec3 hsv) {
  const double h = std::fmod(hsv.x + 1.0, 1.0) * 6.0, s = hsv.y, v = hsv.z;
  const int i = static_cast<int>(std::floor(h)) % 6;
  const double f = h - std::floor(h);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0:
      return {v, t, p};
    case 1:
      return {q, v, p};
    case 2:
      return {p, v, t};
    case 3:
      return {p, q, v};
    case 4:
      return {t, p, v};
    default:
      return {v, p, q};
  }
}

std::vector<double> numberArray(const nlohmann::json& object, const char* key, std::string_view source) {
  if (!object.contains(key)) fail(source, std::string("transfer function has no \"") + key + "\"");
  const auto& array = object.at(key);
  if (!array.is_array()) fail(source, std::string("\"") + key + "\" is not an array");
  if (array.empty() || array.size() % 4 != 0) {
    fail(source,
         std::string("\"") + key + "\" must hold groups of 4 numbers (has " + std::to_string(array.size()) + ")");
  }
  std::vector<double> out;
  out.reserve(array.size());
  for (const auto& v : array) {
    if (!v.is_number()) fail(source, std::string("\"") + key + "\" holds a value that is not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(source, std::string("\"") + key + "\" holds NaN or infinity");
    out.push_back(d);
  }
  for (std::size_t i = 4; i < out.size(); i += 4) {
    if (out[i] < out[i - 4]) {
      fail(source, std::string("\"") + key + "\" points are not sorted by position (" + std::to_string(out[i - 4]) +
                       " before " + std::to_string(out[i]) + ")");
    }
  }
  return out;
}

template <class Node>
std::size_t segmentIndex(const std::vector<Node>& nodes, double x) {
  // Index i of the segment [nodes[i].x, nodes[i+1].x] holding x (nodes.size() >= 2).
  auto it = std::upper_bound(nodes.begin(), nodes.end(), x, [](double v, const Node& n) { return v < n.x; });
  std::size_t i = static_cast<std::size_t>(it - nodes.begin());
  return std::clamp<std::size_t>(i == 0 ? 0 : i - 1, 0, nodes.size() - 2);
}

}  // namespace

glm::dvec3 TransferFunction::colorAt(double x) const {
  if (color.empty()) return glm::dvec3(1.0);
  if (x <= color.front().x || color.size() == 1) return color.front().rgb;
  if (x >= color.back().x) return color.back().rgb;
  const std::size_t i = segmentIndex(color, x);
  const double span = color[i + 1].x - color[i].x;
  const double t = span > 0.0 ? (x - color[i].x) / span : 1.0;
  const glm::dvec3 a = color[i].rgb, b = color[i + 1].rgb;
  switch (color_space) {
    case ColorSpace::Lab:
      return labToRgb(glm::mix(rgbToLab(a), rgbToLab(b), t));
    case ColorSpace::HSV: {
      glm::dvec3 ha = rgbToHsv(a), hb = rgbToHsv(b);
      // VTK's HSVWrap: go the short way round the hue circle.
      if (hb.x - ha.x > 0.5)
        ha.x += 1.0;
      else if (ha.x - hb.x > 0.5)
        hb.x += 1.0;
      return hsvToRgb(glm::mix(ha, hb, t));
    }
    case ColorSpace::RGB:
      break;
  }
  return glm::mix(a, b, t);
}

double TransferFunction::opacityAt(double x) const {
  if (opacity.empty()) return 0.0;
  if (x <= opacity.front().x || opacity.size() == 1) return opacity.front().opacity;
  if (x >= opacity.back().x) return opacity.back().opacity;
  const std::size_t i = segmentIndex(opacity, x);
  const double span = opacity[i + 1].x - opacity[i].x;
  if (span <= 0.0) return opacity[i + 1].opacity;
  return vtkPiecewiseInterpolate(opacity[i].opacity, opacity[i + 1].opacity, (x - opacity[i].x) / span,
                                 opacity[i].midpoint, opacity[i].sharpness);
}

namespace {
TransferFunction presetFromJson(const nlohmann::json& json, std::string_view source, std::string_view name) {
  const nlohmann::json* object = &json;
  if (json.is_array()) {
    if (json.empty()) fail(source, "transfer function preset array is empty");
    object = nullptr;
    for (const auto& candidate : json) {
      if (!candidate.is_object()) fail(source, "transfer function preset array holds a non-object");
      if (name.empty() || candidate.value("Name", std::string()) == name) {
        object = &candidate;
        break;
      }
    }
    if (!object) fail(source, "no transfer function named \"" + std::string(name) + "\"");
  }
  if (!object->is_object()) fail(source, "transfer function preset is not a JSON object");

  TransferFunction tf;
  tf.name = object->value("Name", std::string());
  const std::string space = object->value("ColorSpace", std::string("RGB"));
  if (space == "RGB")
    tf.color_space = TransferFunction::ColorSpace::RGB;
  else if (space == "Lab" || space == "CIELAB" || space == "Diverging" || space == "Lab/CIEDE2000")
    tf.color_space = TransferFunction::ColorSpace::Lab;  // Diverging approximated by Lab: docs
  else if (space == "HSV")
    tf.color_space = TransferFunction::ColorSpace::HSV;
  else
    fail(source, "unknown ColorSpace \"" + space + "\" (RGB, Lab, HSV, Diverging)");

  const auto rgb = numberArray(*object, "RGBPoints", source);
  for (std::size_t i = 0; i < rgb.size(); i += 4) {
    const glm::dvec3 c(rgb[i + 1], rgb[i + 2], rgb[i + 3]);
    if (glm::any(glm::lessThan(c, glm::dvec3(0.0))) || glm::any(glm::greaterThan(c, glm::dvec3(1.0))))
      fail(source, "RGBPoints colour outside [0, 1] at x = " + std::to_string(rgb[i]));
    tf.color.push_back({rgb[i], c});
  }
  const auto points = numberArray(*object, "Points", source);
  for (std::size_t i = 0; i < points.size(); i += 4) {
    TransferFunction::OpacityNode node{points[i], points[i + 1], points[i + 2], points[i + 3]};
    if (node.opacity < 0.0 || node.opacity > 1.0)
      fail(source, "opacity outside [0, 1] at x = " + std::to_string(node.x));
    if (node.midpoint <= 0.0 || node.midpoint >= 1.0)
      fail(source, "midpoint outside (0, 1) at x = " + std::to_string(node.x));
    if (node.sharpness < 0.0 || node.sharpness > 1.0)
      fail(source, "sharpness outside [0, 1] at x = " + std::to_string(node.x));
    tf.opacity.push_back(node);
  }
  if (object->contains("ScalarOpacityUnitDistance")) {
    const auto& d = object->at("ScalarOpacityUnitDistance");
    // Outside this range the extinction per world unit leaves the float range (or
    // vanishes) for any real voxel spacing.
    if (!d.is_number() || !(d.get<double>() >= 1e-6 && d.get<double>() <= 1e6))
      fail(source, "ScalarOpacityUnitDistance must lie in [1e-6, 1e6] (world units)");
    tf.opacity_unit_distance = d.get<double>();
  }
  return tf;
}
}  // namespace

TransferFunction transferFunctionFromJson(const nlohmann::json& json, std::string_view source, std::string_view name) {
  try {
    return presetFromJson(json, source, name);
  } catch (const nlohmann::json::exception& e) {  // a field of the wrong type ("Name": [...])
    fail(source, "bad transfer function: " + jsonErrorText(e));
  }
}

TransferFunction loadTransferFunction(const std::filesystem::path& file, std::string_view name) {
  const nlohmann::json json = readJsonFile(file, "transfer function");
  return transferFunctionFromJson(json, file.string(), name);
}

nlohmann::json transferFunctionToJson(const TransferFunction& tf) {
  nlohmann::json rgb = nlohmann::json::array(), points = nlohmann::json::array();
  for (const auto& n : tf.color) {
    for (double v : {n.x, n.rgb.r, n.rgb.g, n.rgb.b}) rgb.push_back(v);
  }
  for (const auto& n : tf.opacity) {
    for (double v : {n.x, n.opacity, n.midpoint, n.sharpness}) points.push_back(v);
  }
  const char* space = tf.color_space == TransferFunction::ColorSpace::Lab   ? "Lab"
                      : tf.color_space == TransferFunction::ColorSpace::HSV ? "HSV"
                                                                            : "RGB";
  return {{"Name", tf.name},
          {"ColorSpace", space},
          {"RGBPoints", rgb},
          {"Points", points},
          {"ScalarOpacityUnitDistance", tf.opacity_unit_distance}};
}

TransferTable buildTransferTable(const TransferFunction& tf, double x_min, double x_max, int entries) {
  if (entries < 2) throw std::invalid_argument("buildTransferTable: need at least 2 entries");
  if (!(x_max > x_min)) x_max = x_min + 1.0;  // constant volume: any non-empty range works
  TransferTable table;
  table.x_min = x_min;
  table.x_max = x_max;
  table.inv_bin = (entries - 1) / (x_max - x_min);
  table.entries.resize(entries);
  for (int i = 0; i < entries; ++i) {
    const double x = x_min + (x_max - x_min) * i / (entries - 1);
    const glm::dvec3 c = tf.colorAt(x);
    const double a = std::min(tf.opacityAt(x), kMaxNodeOpacity);
    const double tau = -std::log1p(-a) / tf.opacity_unit_distance;
    table.entries[i] = glm::vec4(glm::vec3(c), static_cast<float>(tau));
  }
  // Sparse table for range maxima.
  table.range_max_tau.emplace_back(entries);
  for (int i = 0; i < entries; ++i) table.range_max_tau[0][i] = table.entries[i].w;
  for (int k = 1; (1 << k) <= entries; ++k) {
    const auto& prev = table.range_max_tau[k - 1];
    std::vector<float> level(entries - (1 << k) + 1);
    for (std::size_t i = 0; i < level.size(); ++i) level[i] = std::max(prev[i], prev[i + (1 << (k - 1))]);
    table.range_max_tau.push_back(std::move(level));
  }
  return table;
}

float maxExtinctionInRange(const TransferTable& table, float lo, float hi) {
  const int last = static_cast<int>(table.entries.size()) - 1;
  auto bin = [&](float x) {
    return std::clamp(static_cast<double>((x - table.x_min) * table.inv_bin), 0.0, static_cast<double>(last));
  };
  const int a = static_cast<int>(std::floor(bin(std::min(lo, hi))));
  const int b = std::min(last, static_cast<int>(std::ceil(bin(std::max(lo, hi)))));
  const int k = std::bit_width(static_cast<unsigned>(b - a + 1)) - 1;
  return std::max(table.range_max_tau[k][a], table.range_max_tau[k][b - (1 << k) + 1]);
}

}  // namespace keylight
