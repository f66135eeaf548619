#pragma once
// The outputs of an animation plan (paper section 4.4; docs/animation.md) as plain
// values: the key-light search volume (the per-frame objective slices stacked, frames x
// latitude x longitude) and the light path (per frame the camera, the key light on the
// planned path, the unconstrained optimum and the accessory lights). File formats:
// docs/file-formats.md "Search volume" and "Light path".

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/render/lights.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace keylight {

// value[(frame * lat_count + lat_index) * lon_count + lon_index] = C_key of that node in
// that frame's eye frame; first_frame is the animation frame number of slice 0.
struct SearchVolume {
  SphericalGrid grid;
  int first_frame = 0;
  int frame_count = 0;
  std::vector<float> value;

  const float* slice(int k) const { return value.data() + static_cast<std::size_t>(k) * grid.size(); }
};

// Writes PREFIX.raw (little-endian float32) and PREFIX.json (the header), each atomically.
void writeSearchVolume(const std::filesystem::path& prefix, const SearchVolume& volume);
// Reads the header file PREFIX.json (or any header path) and its data file; throws
// std::runtime_error "FILE: problem" for a missing, truncated or inconsistent pair.
SearchVolume readSearchVolume(const std::filesystem::path& header_file);

struct PlannedLight {
  Light light;                  // eye frame of its frame, radians
  double strength = 0.0;        // S_fill or S_detail (Eqs. 12, 15); 0 for the key light
  double perceptibility = 0.0;  // P_fill or P_detail (Eqs. 13, 16)
};

struct LightPathFrame {
  int frame = 0;        // animation frame number
  double time_s = 0.0;  // camera path time
  Camera camera;
  // The key light on the planned (smoothed) path: eye-frame direction and world vector.
  LonLat key{};
  glm::dvec3 key_world{0.0, 0.0, 1.0};
  // The DP's grid node before smoothing, and C_key there (the path's value).
  int key_node = -1;
  LonLat key_node_direction{};
  double key_value = 0.0;
  // C_key interpolated at the smoothed direction (the objective the rendered light has).
  double key_value_smoothed = 0.0;
  // The per-frame optimum without any bound (the paper's independent per-frame choice).
  int optimum_node = -1;
  LonLat optimum{};
  glm::dvec3 optimum_world{0.0, 0.0, 1.0};
  double optimum_value = 0.0;
  std::vector<PlannedLight> fills, details;
  // Whether this frame's slice was computed (true) or interpolated between keyframes
  // (AnimationSettings::slice_spacing_deg).
  bool slice_exact = true;
  std::string image;  // frame image relative to the light-path file ("" when not rendered)
};

// What one frame of a light path costs in memory, an upper bound for the budget check: the
// record, a few accessory lights, and its text while the JSON file is written (about 1.5 KB).
inline constexpr std::size_t kLightPathFrameBytes = 4096;

struct LightPath {
  std::string scene;            // the scene file (or ParaView state) as given
  std::string scene_overrides;  // the scene JSON laid over a ParaView state ("" for none)
  double fps = 30.0;
  std::string continuity = "c1";      // "c1" or "c2"
  std::string bound_frame = "world";  // "world" or "eye": where the bounds apply
  double max_speed_deg_s = 0.0;       // the speed bound used (deg/s)
  double max_accel_deg_s2 = 0.0;      // C2 only (0 otherwise)
  std::string bound_source;           // "user", "default" or "relaxed" (see docs/animation.md)
  double slowest_feasible_speed_deg_s = 0.0;
  std::string search_mode = "simplified";  // "simplified" or "accurate"
  double slice_spacing_deg = 0.0;          // keyframe spacing of the exact slices (0: every frame)
  SphericalGrid grid;                      // the key-light grid of every slice
  std::string search_volume;               // header file of the search volume, relative
  double total_value = 0.0;                // DP objective: sum of key_value over frames
  double independent_total_value = 0.0;    // sum of optimum_value
  std::vector<LightPathFrame> frames;
};

nlohmann::json lightPathToJson(const LightPath& path);
LightPath lightPathFromJson(const nlohmann::json& json, const std::string& source);
void writeLightPath(const std::filesystem::path& file, const LightPath& path);  // atomic
LightPath readLightPath(const std::filesystem::path& file);                     // throws "FILE: problem"

}  // namespace keylight
