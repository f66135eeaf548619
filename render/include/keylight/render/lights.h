#pragma once
// Directional lights with the paper's roles, and the baseline rigs.

#include <keylight/camera_paths/camera.h>

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace keylight {

// Section 3 (docs/rendering.md, "Shading and light roles"; docs/objectives.md, "Shading
// model and light roles"): the key light gives global (Ill) and local
// (ratio) effects, a fill light only global, a detail light only local.
enum class LightRole { Key, Fill, Detail };

std::string lightRoleName(LightRole role);
LightRole lightRoleFromName(std::string_view name);  // throws std::invalid_argument

struct Light {
  LonLat direction;  // eye frame, radians
  double intensity = 1.0;
  LightRole role = LightRole::Key;
};

// Baseline rigs (docs/rendering.md, "Baseline rigs (presets)", cites each): "headlight",
// "lightkit" (vtkLightKit's defaults), "four" (four consistent lights of equal
// intensity), "butterfly" (key high above the view axis). Throws std::invalid_argument for an unknown name.
std::vector<Light> lightPreset(std::string_view name);
std::vector<std::string> lightPresetNames();

// Parses "lon,lat,intensity,role" (degrees), the CLI's --light.
Light parseLightSpec(std::string_view spec);

// Intensities above this saturate every lit sample many times over; far above it, their
// products leave the float range and the image turns NaN.
inline constexpr double kMaxLightIntensity = 1000.0;
// What is wrong with one light ("" when nothing): a longitude outside [-360, 360] deg, a
// latitude outside [-90, 90] deg, an intensity outside [0, kMaxLightIntensity] or NaN.
std::string lightProblem(const Light& light);
// Throws std::runtime_error "SOURCE: a light rig needs a key light ..." unless one light is
// a key of positive intensity (the renderer's rule, checked where the rig is read).
void checkRig(const std::vector<Light>& lights, std::string_view source);

// JSON: {"longitude": deg, "latitude": deg, "intensity": I, "role": "key"}; a rig file is
// {"lights": [...]} (docs/file-formats.md).
Light lightFromJson(const nlohmann::json& json, std::string_view source);
nlohmann::json lightToJson(const Light& light);
std::vector<Light> lightsFromJson(const nlohmann::json& array, std::string_view source);
nlohmann::json rigToJson(const std::vector<Light>& lights);
std::vector<Light> loadRig(const std::string& file);

}  // namespace keylight
