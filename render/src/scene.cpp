#include <keylight/camera_paths/json_file.h>
#include <keylight/render/image_io.h>
#include <keylight/render/scene.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace keylight {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void fail(const std::string& source, const std::string& problem) {
  throw std::runtime_error(source + ": " + problem);
}

double numberField(const nlohmann::json& j, const char* key, const std::string& source) {
  const auto& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    fail(source, std::string("\"") + key + "\" must be a finite number");
  return v.get<double>();
}

int positiveInt(const nlohmann::json& j, const char* key, const std::string& source) {
  const auto& v = j.at(key);
  if (!v.is_number_integer() || v.get<long long>() <= 0 || v.get<long long>() > 65536)
    fail(source, std::string("\"") + key + "\" must be a positive integer (got " + v.dump() + ")");
  return static_cast<int>(v.get<long long>());
}

fs::path resolvePath(const std::string& raw, const fs::path& base_dir, const nlohmann::json& scene) {
  std::string text = raw;
  const std::string var = "${KEYLIGHT_DATA_DIR}";
  if (auto at = text.find(var); at != std::string::npos) {
    std::string dir;
    if (const char* env = std::getenv("KEYLIGHT_DATA_DIR"); env && *env) {
      dir = env;
    } else if (scene.contains("data_dir") && scene.at("data_dir").is_string()) {
      dir = scene.at("data_dir").get<std::string>();  // relative to base_dir, joined below
    } else {
      dir = "../../shared/data";
    }
    text.replace(at, var.size(), dir);
  }
  fs::path p(text);
  return p.is_absolute() ? p : base_dir / p;
}

}  // namespace

Camera frameVolume(const Volume& volume, double view_angle_deg, double azimuth_deg, double elevation_deg, double fill,
                   const glm::dvec3& view_up) {
  const double deg = std::numbers::pi / 180.0;
  const glm::dvec3 center = volume.center();
  const double radius = 0.5 * glm::length(volume.boundsMax() - volume.boundsMin());
  const double distance = radius / std::sin(0.5 * view_angle_deg * deg * fill);
  const double az = azimuth_deg * deg, el = elevation_deg * deg;
  const glm::dvec3 from(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
  Camera camera;
  camera.focal_point = center;
  camera.position = center + distance * from;
  camera.view_up = view_up;
  camera.view_angle_deg = view_angle_deg;
  return normalizedCamera(camera);  // handles a vertical view
}

Scene sceneFromJson(const nlohmann::json& j, const fs::path& base_dir, const std::string& source) {
  if (!j.is_object()) fail(source, "a scene must be a JSON object");
  Scene scene;
  try {
    if (!j.contains("volume") || !j.at("volume").is_string()) fail(source, "scene needs \"volume\" (a path)");
    scene.volume_path = resolvePath(j.at("volume").get<std::string>(), base_dir, j);

    if (!j.contains("transfer_function")) fail(source, "scene needs \"transfer_function\" (a path or a preset object)");
    const auto& tf = j.at("transfer_function");
    if (tf.is_string()) {
      const fs::path tf_file = resolvePath(tf.get<std::string>(), base_dir, j);
      scene.transfer_function = loadTransferFunction(tf_file);
      scene.files.push_back({tf_file, "the transfer function"});
    } else {
      scene.transfer_function = transferFunctionFromJson(tf, source);
    }

    if (j.contains("camera")) {
      const auto& cam = j.at("camera");
      if (cam.is_object() && cam.contains("auto")) {
        const auto& a = cam.at("auto");
        Scene::AutoCamera ac;
        if (a.contains("azimuth")) ac.azimuth_deg = numberField(a, "azimuth", source);
        if (a.contains("elevation")) ac.elevation_deg = numberField(a, "elevation", source);
        if (a.contains("view_angle")) ac.view_angle_deg = numberField(a, "view_angle", source);
        if (a.contains("view_up")) {
          const auto& up = a.at("view_up");
          if (!up.is_array() || up.size() != 3) fail(source, "camera auto view_up must be [x, y, z]");
          for (int k = 0; k < 3; ++k) {
            if (!up[k].is_number()) fail(source, "camera auto view_up must hold numbers");
            ac.view_up[k] = up[k].get<double>();
          }
          if (glm::length(ac.view_up) == 0.0) fail(source, "camera auto view_up must not be zero");
        }
        if (!(ac.view_angle_deg > 0.0 && ac.view_angle_deg < 180.0))
          fail(source, "camera view_angle must lie in (0, 180)");
        scene.auto_camera = ac;
      } else {
        scene.camera = cameraFromJson(cam, source);
        normalizedCamera(*scene.camera);  // validates
      }
    }
    if (j.contains("camera_path")) {
      const auto& path = j.at("camera_path");
      if (path.is_string()) {
        const fs::path path_file = resolvePath(path.get<std::string>(), base_dir, j);
        scene.camera_path = loadCameraPath(path_file);
        scene.files.push_back({path_file, "the camera path"});
      } else {
        scene.camera_path = cameraPathFromJson(path, source);
      }
    }

    if (j.contains("image")) {
      const auto& img = j.at("image");
      if (img.contains("width")) scene.render.width = positiveInt(img, "width", source);
      if (img.contains("height")) scene.render.height = positiveInt(img, "height", source);
    }
    if (j.contains("sample_step")) {
      scene.render.sample_step = numberField(j, "sample_step", source);
      if (!(scene.render.sample_step > 0.0)) fail(source, "\"sample_step\" must be positive");
    }
    if (j.contains("ambient")) {
      scene.render.ambient = numberField(j, "ambient", source);
      if (scene.render.ambient < 0.0 || scene.render.ambient > 1.0) fail(source, "\"ambient\" must lie in [0, 1]");
    }
    if (j.contains("background")) {
      const auto& bg = j.at("background");
      if (!bg.is_array() || bg.size() != 3) fail(source, "\"background\" must be [r, g, b]");
      for (int k = 0; k < 3; ++k) {
        if (!bg[k].is_number()) fail(source, "\"background\" must hold numbers");
        scene.render.background[k] = bg[k].get<double>();
      }
    }
    if (j.contains("light_volume")) {
      const auto& lv = j.at("light_volume");
      if (lv.contains("resolution")) {
        scene.lighting.light_volume_resolution = positiveInt(lv, "resolution", source);
        if (scene.lighting.light_volume_resolution < 2) fail(source, "light_volume resolution must be at least 2");
      }
      if (lv.contains("lookup_offset_cells")) {
        scene.lighting.lookup_offset_cells = numberField(lv, "lookup_offset_cells", source);
        if (scene.lighting.lookup_offset_cells < 0.0 || scene.lighting.lookup_offset_cells > 8.0)
          fail(source, "light_volume lookup_offset_cells must lie in [0, 8]");
      }
      if (lv.contains("aperture_deg")) {
        const double a = numberField(lv, "aperture_deg", source);
        if (a < 0.0 || a >= 180.0) fail(source, "light_volume aperture_deg must lie in [0, 180)");
        scene.lighting.cone_aperture = a * std::numbers::pi / 180.0;
      }
    }
    if (j.contains("preset")) {
      if (!j.at("preset").is_string()) fail(source, "\"preset\" must be a name");
      scene.lights = lightPreset(j.at("preset").get<std::string>());
    }
    if (j.contains("lights")) scene.lights = lightsFromJson(j.at("lights"), source);
  } catch (const nlohmann::json::exception& e) {
    fail(source, std::string("bad scene: ") + jsonErrorText(e));
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  return scene;
}

nlohmann::json sceneJsonFromParaViewState(const ParaViewState& state, double fps) {
  nlohmann::json j = nlohmann::json::object();
  if (state.volume) {
    const ParaViewVolume& v = *state.volume;
    j["volume"] = fs::absolute(v.file).string();
    j["transfer_function"] = {{"Name", v.name},
                              {"ColorSpace", v.color_space},
                              {"RGBPoints", v.rgb_points},
                              {"Points", v.opacity_points},
                              {"ScalarOpacityUnitDistance", v.scalar_opacity_unit_distance}};
    j["ambient"] = v.ambient;
  }
  j["camera"] = cameraToJson(state.view_camera);
  if (state.animation) j["camera_path"] = cameraPathToJson(state.animation->pathAt(fps));
  if (state.view_width > 0 && state.view_height > 0) {
    j["image"] = {{"width", state.view_width}, {"height", state.view_height}};
  }
  // ParaView shows its background colour as given; Keylight's background is linear and its
  // PNGs are sRGB-encoded: decode, so that the frames' background looks as it did.
  j["background"] = {srgbToLinear(static_cast<float>(state.background.x)),
                     srgbToLinear(static_cast<float>(state.background.y)),
                     srgbToLinear(static_cast<float>(state.background.z))};
  return j;
}

namespace {

// A ParaView state, with each top-level field of the overrides file (if any) replacing the
// state's whole: a replaced "camera_path" or "image" keeps nothing of the state's.
Scene loadParaViewScene(const fs::path& file, const SceneLoadOptions& options) {
  const ParaViewState state = readParaViewState(file);
  nlohmann::json j = sceneJsonFromParaViewState(state, options.fps);
  fs::path base_dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::string source = file.string();
  if (!options.overrides.empty()) {
    const nlohmann::json overrides = readJsonFile(options.overrides, "scene");
    if (!overrides.is_object()) fail(options.overrides.string(), "a scene must be a JSON object");
    for (const auto& [key, value] : overrides.items()) j[key] = value;
    // Relative paths in the overrides are relative to their file; the state's are absolute.
    base_dir = options.overrides.has_parent_path() ? options.overrides.parent_path() : fs::path(".");
    source = options.overrides.string();
  }
  if (!j.contains("volume")) {
    fail(file.string(),
         "the state shows no volume (no visible volume representation in its render view); give one with "
         "--scene (a scene JSON with \"volume\" and \"transfer_function\")");
  }
  Scene scene = sceneFromJson(j, base_dir, source);
  scene.file = file;
  if (!scene.camera_path) scene.camera_path_problem = state.animation_problem;
  if (!options.overrides.empty()) scene.files.push_back({options.overrides, "the scene overrides"});
  return scene;
}

}  // namespace

Scene loadScene(const fs::path& file, const SceneLoadOptions& options) {
  if (isParaViewState(file)) return loadParaViewScene(file, options);
  if (!options.overrides.empty()) {
    fail(options.overrides.string(), "scene overrides apply to a ParaView state (.pvsm), and " + file.string() +
                                         " is a scene file: edit it instead");
  }
  const nlohmann::json j = readJsonFile(file, "scene");
  Scene scene = sceneFromJson(j, file.has_parent_path() ? file.parent_path() : fs::path("."), file.string());
  scene.file = file;
  return scene;
}

Camera sceneCamera(const Scene& scene, const Volume& volume) {
  if (scene.camera) return normalizedCamera(*scene.camera);
  if (scene.camera_path) return scene.camera_path->sample(scene.camera_path->startTime());
  const Scene::AutoCamera ac = scene.auto_camera.value_or(Scene::AutoCamera{});
  return frameVolume(volume, ac.view_angle_deg, ac.azimuth_deg, ac.elevation_deg, 0.9, ac.view_up);
}

}  // namespace keylight
