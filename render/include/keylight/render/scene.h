#pragma once
// The scene file (docs/file-formats.md "Scene"): volume, transfer function, camera or
// camera path, image and sampling settings, light volumes, background and lights.

#include <keylight/camera_paths/camera_path.h>
#include <keylight/camera_paths/paraview_state.h>
#include <keylight/render/lights.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace keylight {

// Camera looking at the volume's centre from `azimuth_deg`/`elevation_deg` (azimuth 0 =
// from -y, elevation from the x-y plane toward +z), with the given view-up (re-
// orthogonalised; a vertical view falls back as normalizedCamera does), far enough that
// the bounding sphere spans `fill` of the view angle.
Camera frameVolume(const Volume& volume, double view_angle_deg = 30.0, double azimuth_deg = 0.0,
                   double elevation_deg = 0.0, double fill = 0.9,
                   const glm::dvec3& view_up = glm::dvec3(0.0, 0.0, 1.0));

struct Scene {
  std::filesystem::path file;  // the scene file itself ("" for scenes built in code)
  std::filesystem::path volume_path;
  TransferFunction transfer_function;
  std::optional<Camera> camera;  // absent: frameVolume(volume) (or the path's start)
  struct AutoCamera {
    double azimuth_deg = 0.0, elevation_deg = 0.0, view_angle_deg = 30.0;
    glm::dvec3 view_up{0.0, 0.0, 1.0};
  };
  std::optional<AutoCamera> auto_camera;
  std::optional<CameraPath> camera_path;
  // Why a ParaView state's camera cue gave no camera path ("" when it did, or had none).
  std::string camera_path_problem;
  RayCastSettings render;
  LightingSettings lighting;
  std::vector<Light> lights;  // empty: the headlight
  // The other files the scene was read from (its transfer function, its camera path), each
  // with what it is to the user: a command never writes over them (command_files.h).
  struct SourceFile {
    std::filesystem::path file;
    std::string role;
  };
  std::vector<SourceFile> files;
};

// Reads and validates a scene; paths inside are relative to the scene file, and
// "${KEYLIGHT_DATA_DIR}" in a path is replaced by that environment variable, or by the
// scene's "data_dir" (relative to the scene file) when it is unset. Throws
// std::runtime_error "FILE: problem".
//
// A file ending in .pvsm is a ParaView state (docs/file-formats.md "ParaView state"): its
// volume, transfer function, view and camera animation become the scene, and the JSON
// object in `options.overrides` (a scene file, optional) replaces the fields it sets.
struct SceneLoadOptions {
  std::filesystem::path overrides;  // a scene JSON laid over a ParaView state ("" for none)
  // Frames per second at which a ParaView state's animation is played: a state in
  // ParaView's Sequence mode holds a frame count, not a duration.
  double fps = 30.0;
};
Scene loadScene(const std::filesystem::path& file, const SceneLoadOptions& options = {});
Scene sceneFromJson(const nlohmann::json& json, const std::filesystem::path& base_dir, const std::string& source);

// The scene a ParaView state describes, as a scene JSON object: the volume file (absolute),
// its transfer function inline as a preset, the view's camera and size, its background,
// the volume's ambient share, and the camera animation played at fps as a "camera_path"
// with ParaView's key times ("Duration" and fractions). Fields the state does not hold are
// left out (the scene's defaults apply).
nlohmann::json sceneJsonFromParaViewState(const ParaViewState& state, double fps);

// The camera the scene asks for, given its volume.
Camera sceneCamera(const Scene& scene, const Volume& volume);

}  // namespace keylight
