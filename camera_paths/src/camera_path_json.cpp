#include <keylight/camera_paths/camera_path.h>
#include <keylight/camera_paths/json_file.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "validation.h"

namespace keylight {
namespace {

using detail::formatNumber;
using nlohmann::json;

// Every error is one line "SOURCE: where: problem", where = the field's JSON path
// (e.g. keyframes[2].Position) so the user can find it in the file.
[[noreturn]] void fail(std::string_view source, const std::string& problem) {
  throw std::runtime_error(std::string(source) + ": " + problem);
}

[[noreturn]] void failAt(std::string_view source, const std::string& where, const std::string& problem) {
  fail(source, where.empty() ? problem : where + ": " + problem);
}

double readNumber(const json& value, std::string_view source, const std::string& where) {
  if (!value.is_number()) {
    failAt(source, where, std::string("expected a number, got ") + value.type_name());
  }
  const double number = value.get<double>();
  if (!std::isfinite(number)) failAt(source, where, "number is not finite");
  return number;
}

glm::dvec3 readVec3(const json& value, std::string_view source, const std::string& where) {
  if (!value.is_array()) {
    failAt(source, where, std::string("expected an array of 3 numbers, got ") + value.type_name());
  }
  if (value.size() != 3) {
    failAt(source, where, "expected an array of 3 numbers, got " + std::to_string(value.size()) + " elements");
  }
  glm::dvec3 v;
  for (int k = 0; k < 3; ++k) v[k] = readNumber(value[k], source, where + "[" + std::to_string(k) + "]");
  return v;
}

// The member `key` of object at path `prefix`; absent: the default, or an error if none.
const json* member(const json& object, const char* key, std::string_view source, const std::string& prefix,
                   bool required) {
  const auto it = object.find(key);
  if (it != object.end()) return &*it;
  if (required) {
    failAt(source, prefix, std::string("missing required field \"") + key + "\"");
  }
  return nullptr;
}

std::string join(const std::string& prefix, const char* key) { return prefix.empty() ? key : prefix + "." + key; }

double numberField(const json& object, const char* key, std::string_view source, const std::string& prefix,
                   std::optional<double> fallback = std::nullopt) {
  const json* value = member(object, key, source, prefix, !fallback);
  return value ? readNumber(*value, source, join(prefix, key)) : *fallback;
}

glm::dvec3 vec3Field(const json& object, const char* key, std::string_view source, const std::string& prefix,
                     std::optional<glm::dvec3> fallback = std::nullopt) {
  const json* value = member(object, key, source, prefix, !fallback);
  return value ? readVec3(*value, source, join(prefix, key)) : *fallback;
}

void requireObject(const json& value, std::string_view source, const std::string& where) {
  if (!value.is_object()) {
    failAt(source, where, std::string("expected a JSON object, got ") + value.type_name());
  }
}

constexpr double kDefaultViewAngle = 30.0;
constexpr glm::dvec3 kDefaultViewUp{0.0, 0.0, 1.0};

Camera readCamera(const json& object, std::string_view source, const std::string& prefix) {
  requireObject(object, source, prefix);
  Camera camera;
  camera.position = vec3Field(object, "Position", source, prefix);
  camera.focal_point = vec3Field(object, "FocalPoint", source, prefix);
  camera.view_up = vec3Field(object, "ViewUp", source, prefix, kDefaultViewUp);
  camera.view_angle_deg = numberField(object, "ViewAngle", source, prefix, kDefaultViewAngle);
  return camera;
}

// Keyframes at `where`. With a duration (ParaView's convention) each KeyTime is a fraction
// of the animation in [0, 1] and becomes fraction * duration seconds; without, KeyTime is
// in seconds.
CameraPath readKeyframes(const json& list, std::string_view source, const std::string& where,
                         std::optional<double> duration_s, KeyframeInterpolation interpolation) {
  if (!list.is_array()) {
    failAt(source, where, std::string("expected an array of keyframes, got ") + list.type_name());
  }
  std::vector<CameraKeyframe> keyframes;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string prefix = where + "[" + std::to_string(i) + "]";
    requireObject(list[i], source, prefix);
    CameraKeyframe key;
    key.time = numberField(list[i], "KeyTime", source, prefix);
    if (duration_s) {
      if (!(key.time >= 0.0 && key.time <= 1.0)) {
        failAt(source, join(prefix, "KeyTime"),
               "with a \"Duration\" a key time is a fraction of it, in [0, 1]; got " + formatNumber(key.time));
      }
      key.time *= *duration_s;
    }
    key.camera = readCamera(list[i], source, prefix);
    keyframes.push_back(key);
  }
  try {
    return CameraPath::fromKeyframes(std::move(keyframes), interpolation, duration_s);
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
}

// A keyframe path object: "keyframes", and optionally "Duration" (s) and "Interpolation".
// Key times given as fractions of a duration are ParaView's, so such a path moves as
// ParaView's default spline does unless it names another interpolation.
CameraPath readKeyframePath(const json& object, std::string_view source) {
  std::optional<double> duration_s;
  if (object.contains("Duration")) {
    duration_s = numberField(object, "Duration", source, "");
    if (!(*duration_s > 0.0)) failAt(source, "Duration", "must be positive, got " + formatNumber(*duration_s));
  }
  KeyframeInterpolation interpolation = duration_s ? KeyframeInterpolation::Spline : KeyframeInterpolation::CatmullRom;
  if (const auto it = object.find("Interpolation"); it != object.end()) {
    if (!it->is_string()) failAt(source, "Interpolation", std::string("expected a string, got ") + it->type_name());
    try {
      interpolation = parseKeyframeInterpolation(it->get_ref<const std::string&>());
    } catch (const std::invalid_argument& e) {
      failAt(source, "Interpolation", e.what());
    }
  }
  return readKeyframes(*member(object, "keyframes", source, "", true), source, "keyframes", duration_s, interpolation);
}

CameraPath readOrbit(const json& object, std::string_view source) {
  const OrbitSpec defaults;
  OrbitSpec spec;
  spec.focal_point = vec3Field(object, "FocalPoint", source, "");
  spec.axis = vec3Field(object, "Axis", source, "", defaults.axis);
  spec.front = vec3Field(object, "Front", source, "", defaults.front);
  spec.distance = numberField(object, "Distance", source, "");
  spec.elevation_deg = numberField(object, "Elevation", source, "", defaults.elevation_deg);
  spec.azimuth_start_deg = numberField(object, "AzimuthStart", source, "", defaults.azimuth_start_deg);
  spec.azimuth_sweep_deg = numberField(object, "AzimuthSweep", source, "", defaults.azimuth_sweep_deg);
  spec.duration_s = numberField(object, "Duration", source, "");
  spec.view_angle_deg = numberField(object, "ViewAngle", source, "", kDefaultViewAngle);
  try {
    return CameraPath::orbit(spec);
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
}

json toJson(const glm::dvec3& v) { return json::array({v.x, v.y, v.z}); }

}  // namespace

CameraPath cameraPathFromJson(const json& document, std::string_view source_name) {
  // ParaView's own spelling: a bare list of CameraKeyFrame objects.
  if (document.is_array())
    return readKeyframes(document, source_name, "", std::nullopt, KeyframeInterpolation::CatmullRom);
  requireObject(document, source_name, "");
  const auto type = document.find("type");
  if (type == document.end()) {
    // Also ParaView-like: {"keyframes": [...]} without a type.
    if (document.contains("keyframes")) return readKeyframePath(document, source_name);
    fail(source_name, "missing required field \"type\" (\"keyframes\" or \"orbit\")");
  }
  if (!type->is_string()) {
    failAt(source_name, "type", std::string("expected a string, got ") + type->type_name());
  }
  const std::string& kind = type->get_ref<const std::string&>();
  if (kind == "keyframes") return readKeyframePath(document, source_name);
  if (kind == "orbit") return readOrbit(document, source_name);
  fail(source_name, "unknown camera path type \"" + kind + "\" (expected \"keyframes\" or \"orbit\")");
}

nlohmann::json cameraPathToJson(const CameraPath& path) {
  if (path.isOrbit()) {
    const OrbitSpec& spec = path.orbitSpec();
    return {{"type", "orbit"},
            {"FocalPoint", toJson(spec.focal_point)},
            {"Axis", toJson(spec.axis)},
            {"Front", toJson(spec.front)},
            {"Distance", spec.distance},
            {"Elevation", spec.elevation_deg},
            {"AzimuthStart", spec.azimuth_start_deg},
            {"AzimuthSweep", spec.azimuth_sweep_deg},
            {"Duration", spec.duration_s},
            {"ViewAngle", spec.view_angle_deg}};
  }
  const std::optional<double> duration_s = path.animationDuration();
  nlohmann::json keyframes = nlohmann::json::array();
  for (const CameraKeyframe& key : path.keyframes()) {
    nlohmann::json entry = cameraToJson(key.camera);
    entry["KeyTime"] = duration_s ? key.time / *duration_s : key.time;
    keyframes.push_back(std::move(entry));
  }
  nlohmann::json out = {{"type", "keyframes"},
                        {"Interpolation", keyframeInterpolationName(path.interpolation())},
                        {"keyframes", std::move(keyframes)}};
  if (duration_s) out["Duration"] = *duration_s;
  return out;
}

Camera cameraFromJson(const nlohmann::json& json, std::string_view source_name) {
  const Camera camera = readCamera(json, source_name, "");
  try {
    normalizedCamera(camera);  // reject a camera that cannot be used, with the file's name
  } catch (const std::invalid_argument& e) {
    fail(source_name, e.what());
  }
  return camera;
}

nlohmann::json cameraToJson(const Camera& camera) {
  return {{"Position", toJson(camera.position)},
          {"FocalPoint", toJson(camera.focal_point)},
          {"ViewUp", toJson(camera.view_up)},
          {"ViewAngle", camera.view_angle_deg}};
}

CameraPath loadCameraPath(const std::filesystem::path& file) {
  const std::string name = file.string();
  return cameraPathFromJson(readJsonFile(file, "camera path"), name);
}

}  // namespace keylight
