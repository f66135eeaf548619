#include <keylight/camera_paths/json_file.h>
#include <keylight/render/lights.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace keylight {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// vtkLight::SetDirectionAngle(elevation, azimuth) for a camera light: the light sits at
// (cos el sin az, sin el, cos el cos az) in camera coordinates (x right, y up, z toward
// the viewer), looking at the focal point.
Light cameraLight(double elevation_deg, double azimuth_deg, double intensity) {
  const double el = elevation_deg * kDeg, az = azimuth_deg * kDeg;
  const glm::dvec3 v(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  return Light{lonLatFromEyeVector(v), intensity, LightRole::Key};
}

double number(const nlohmann::json& j, const char* key, std::string_view source) {
  if (!j.contains(key)) throw std::runtime_error(std::string(source) + ": light has no \"" + key + "\"");
  if (!j.at(key).is_number()) throw std::runtime_error(std::string(source) + ": light \"" + key + "\" is not a number");
  const double v = j.at(key).get<double>();
  if (!std::isfinite(v)) throw std::runtime_error(std::string(source) + ": light \"" + key + "\" is not finite");
  return v;
}

}  // namespace

std::string lightRoleName(LightRole role) {
  switch (role) {
    case LightRole::Key:
      return "key";
    case LightRole::Fill:
      return "fill";
    case LightRole::Detail:
      return "detail";
  }
  return "key";
}

LightRole lightRoleFromName(std::string_view name) {
  if (name == "key") return LightRole::Key;
  if (name == "fill") return LightRole::Fill;
  if (name == "detail") return LightRole::Detail;
  throw std::invalid_argument("unknown light role \"" + std::string(name) + "\" (key, fill, detail)");
}

std::vector<std::string> lightPresetNames() { return {"headlight", "lightkit", "four", "butterfly"}; }

std::vector<Light> lightPreset(std::string_view name) {
  if (name == "headlight") return {Light{{0.0, 0.0}, 1.0, LightRole::Key}};
  if (name == "lightkit") {
    // vtkLightKit defaults: key intensity 0.75 at (elevation 50, azimuth 10); fill at
    // (-75, -10) with key:fill 3; two back lights at (0, +-110) with key:back 3.5; a
    // headlight with key:head 3. All are ordinary lights (both effects).
    const double key = 0.75;
    return {cameraLight(50, 10, key), cameraLight(-75, -10, key / 3.0), cameraLight(0, 110, key / 3.5),
            cameraLight(0, -110, key / 3.5), cameraLight(0, 0, key / 3.0)};
  }
  if (name == "four") {
    // Four consistent lights of equal intensity (the paper's Fig. 1d): the corners of
    // the view, 45 degrees off the view axis.
    std::vector<Light> rig;
    for (double lon : {45.0, 135.0, -135.0, -45.0})
      rig.push_back(Light{{lon * kDeg, 45.0 * kDeg}, 0.25, LightRole::Key});
    return rig;
  }
  if (name == "butterfly") {
    // Butterfly (paramount) lighting: one key high above the camera on the view axis's
    // vertical plane, casting the nose's butterfly-shaped shadow straight down.
    return {Light{{90.0 * kDeg, 45.0 * kDeg}, 1.0, LightRole::Key}};
  }
  throw std::invalid_argument("unknown light preset \"" + std::string(name) +
                              "\" (headlight, lightkit, four, butterfly)");
}

std::string lightProblem(const Light& light) {
  const double lon = light.direction.lon / kDeg, lat = light.direction.lat / kDeg;
  if (!(std::abs(lon) <= 360.0)) return "light longitude must lie in [-360, 360] degrees";
  if (!(std::abs(lat) <= 90.0)) return "light latitude must lie in [-90, 90] degrees";
  if (!(light.intensity >= 0.0 && light.intensity <= kMaxLightIntensity))
    return "light intensity must lie in [0, " + std::to_string(static_cast<int>(kMaxLightIntensity)) + "]";
  return {};
}

void checkRig(const std::vector<Light>& lights, std::string_view source) {
  for (const Light& light : lights)
    if (light.role == LightRole::Key && light.intensity > 0.0) return;
  throw std::runtime_error(std::string(source) +
                           ": a light rig needs a key light of positive intensity (a light with \"role\": \"key\")");
}

Light parseLightSpec(std::string_view spec) {
  std::stringstream in{std::string(spec)};
  std::string part;
  std::vector<std::string> parts;
  while (std::getline(in, part, ',')) parts.push_back(part);
  if (parts.size() < 3 || parts.size() > 4)
    throw std::invalid_argument("--light wants lon,lat,intensity[,role] in degrees, got \"" + std::string(spec) + "\"");
  auto num = [&](const std::string& s) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size() || !std::isfinite(v))
      throw std::invalid_argument("--light: \"" + s + "\" is not a number in \"" + std::string(spec) + "\"");
    return v;
  };
  Light light{{num(parts[0]) * kDeg, num(parts[1]) * kDeg}, num(parts[2]), LightRole::Key};
  if (const std::string problem = lightProblem(light); !problem.empty())
    throw std::invalid_argument("--light \"" + std::string(spec) + "\": " + problem);
  if (parts.size() == 4) {
    try {
      light.role = lightRoleFromName(parts[3]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--light \"" + std::string(spec) + "\": " + e.what());
    }
  }
  return light;
}

Light lightFromJson(const nlohmann::json& j, std::string_view source) {
  if (!j.is_object()) throw std::runtime_error(std::string(source) + ": a light must be a JSON object");
  Light light;
  light.direction = {number(j, "longitude", source) * kDeg, number(j, "latitude", source) * kDeg};
  light.intensity = j.contains("intensity") ? number(j, "intensity", source) : 1.0;
  if (const std::string problem = lightProblem(light); !problem.empty())
    throw std::runtime_error(std::string(source) + ": " + problem);
  if (j.contains("role")) {
    if (!j.at("role").is_string()) throw std::runtime_error(std::string(source) + ": light role must be a string");
    try {
      light.role = lightRoleFromName(j.at("role").get<std::string>());
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string(source) + ": " + e.what());
    }
  }
  return light;
}

nlohmann::json lightToJson(const Light& light) {
  return {{"longitude", light.direction.lon / kDeg},
          {"latitude", light.direction.lat / kDeg},
          {"intensity", light.intensity},
          {"role", lightRoleName(light.role)}};
}

std::vector<Light> lightsFromJson(const nlohmann::json& array, std::string_view source) {
  if (!array.is_array()) throw std::runtime_error(std::string(source) + ": \"lights\" must be an array");
  std::vector<Light> lights;
  for (const auto& j : array) lights.push_back(lightFromJson(j, source));
  checkRig(lights, source);
  return lights;
}

nlohmann::json rigToJson(const std::vector<Light>& lights) {
  nlohmann::json array = nlohmann::json::array();
  for (const auto& l : lights) array.push_back(lightToJson(l));
  return {{"lights", array}};
}

std::vector<Light> loadRig(const std::string& file) {
  const nlohmann::json j = readJsonFile(file, "light rig");
  if (!j.is_object() || !j.contains("lights")) throw std::runtime_error(file + ": a rig file needs a \"lights\" array");
  return lightsFromJson(j.at("lights"), file);
}

}  // namespace keylight
