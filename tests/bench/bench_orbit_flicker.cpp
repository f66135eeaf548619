// Orbit stability study (docs/stability.md "Orbit"): the DP key-light path of an animate
// run against the independent per-frame optimum, on the light path it wrote.
//
// Per path: the largest frame-to-frame step of the key light (world frame, degrees) and a
// flicker figure that isolates the light's motion from the camera's: for each frame k >= 1,
// the image at camera k lit by the key light of frame k against the same camera lit by
// the key light of frame k - 1; flicker = mean |delta luminance| over the pixels covered in
// either image, averaged over frames (luminance Y of linear Rec. 709, in [0, 1]). A light
// that holds still in the world gives 0 whatever the camera does.
//
//   keylight_bench_orbit_flicker SCENE.json OUT/lightpath.json [--size 160] [--json results.json]

#include <keylight/planner/light_path.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <CLI/CLI.hpp>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <vector>

using namespace keylight;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

struct Image {
  std::vector<float> luminance, alpha;
};

Image renderKey(const ClassifiedVolume& volume, const ExtinctionGrid& extinction, const Camera& camera,
                const LonLat& key, const RayCastSettings& settings, const LightingSettings& lighting) {
  const RenderResult r = renderFrame(volume, extinction, camera, {Light{key, 1.0, LightRole::Key}}, settings, lighting);
  Image image;
  image.luminance.resize(r.rgba.size());
  image.alpha.resize(r.rgba.size());
  for (std::size_t i = 0; i < r.rgba.size(); ++i) {
    const glm::vec4 c = r.rgba[i];
    image.luminance[i] = 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b;
    image.alpha[i] = c.a;
  }
  return image;
}

double meanAbsDifference(const Image& a, const Image& b) {
  double sum = 0.0;
  long count = 0;
  for (std::size_t i = 0; i < a.luminance.size(); ++i) {
    if (a.alpha[i] < 0.05f && b.alpha[i] < 0.05f) continue;
    sum += std::abs(a.luminance[i] - b.luminance[i]);
    ++count;
  }
  return count ? sum / static_cast<double>(count) : 0.0;
}

double angleDeg(const glm::dvec3& a, const glm::dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)) * kDeg;
}

struct PathFigures {
  double max_step_deg = 0.0, mean_step_deg = 0.0, flicker = 0.0, max_flicker = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DP key-light path against the per-frame optimum: steps and flicker"};
  std::string scene_file, path_file, json_out;
  int size = 160;
  app.add_option("scene", scene_file)->required();
  app.add_option("lightpath", path_file)->required();
  app.add_option("--size", size, "render size (pixels per side)");
  app.add_option("--json", json_out, "write the figures as JSON");
  CLI11_PARSE(app, argc, argv);

  const auto t0 = std::chrono::steady_clock::now();
  Scene scene = loadScene(scene_file);
  const LightPath path = readLightPath(path_file);
  const Volume volume = readVolume(scene.volume_path);
  const ClassifiedVolume classified = classifyVolume(volume, scene.transfer_function);
  const ExtinctionGrid extinction = buildExtinctionGrid(classified, scene.lighting.light_volume_resolution);
  RayCastSettings settings = scene.render;
  settings.width = settings.height = size;

  const int n = static_cast<int>(path.frames.size());
  PathFigures dp, independent;
  std::vector<double> dp_flicker(n, 0.0), ind_flicker(n, 0.0);
  for (int k = 1; k < n; ++k) {
    const LightPathFrame& prev = path.frames[k - 1];
    const LightPathFrame& cur = path.frames[k];
    const auto study = [&](PathFigures& fig, std::vector<double>& per_frame, LonLat light_prev_eye_k, LonLat light_k,
                           const glm::dvec3& w_prev, const glm::dvec3& w_cur) {
      const double step = angleDeg(w_prev, w_cur);
      fig.max_step_deg = std::max(fig.max_step_deg, step);
      fig.mean_step_deg += step / (n - 1);
      const Image a = renderKey(classified, extinction, cur.camera, light_k, settings, scene.lighting);
      const Image b = renderKey(classified, extinction, cur.camera, light_prev_eye_k, settings, scene.lighting);
      per_frame[k] = meanAbsDifference(a, b);
      fig.flicker += per_frame[k] / (n - 1);
      fig.max_flicker = std::max(fig.max_flicker, per_frame[k]);
    };
    // The previous frame's light, held still in the world, seen from this frame's camera.
    const EyeFrame eye = eyeFrame(cur.camera);
    const LonLat dp_prev = lonLatFromEyeVector(eyeFromWorld(eye, prev.key_world));
    const LonLat ind_prev = lonLatFromEyeVector(eyeFromWorld(eye, prev.optimum_world));
    study(dp, dp_flicker, dp_prev, cur.key, prev.key_world, cur.key_world);
    study(independent, ind_flicker, ind_prev, cur.optimum, prev.optimum_world, cur.optimum_world);
    std::fprintf(stderr, "\rframe %d/%d", k + 1, n);
  }
  std::fprintf(stderr, "\n");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::printf("%s: %d frames at %.4g fps, %s path, bound %.3g deg/s (%.3g deg per frame) in the %s frame\n",
              path_file.c_str(), n, path.fps, path.continuity.c_str(), path.max_speed_deg_s,
              path.max_speed_deg_s / path.fps, path.bound_frame.c_str());
  std::printf("%-22s %12s %12s %12s %12s\n", "path", "max step", "mean step", "flicker", "max flicker");
  std::printf("%-22s %12.3f %12.3f %12.5f %12.5f\n", "DP (smoothed)", dp.max_step_deg, dp.mean_step_deg, dp.flicker,
              dp.max_flicker);
  std::printf("%-22s %12.3f %12.3f %12.5f %12.5f\n", "per-frame optimum", independent.max_step_deg,
              independent.mean_step_deg, independent.flicker, independent.max_flicker);
  std::printf(
      "flicker ratio (per-frame / DP): %.2f; objective kept by the DP: %.2f%% of the per-frame optima; %.0f s\n",
      dp.flicker > 0 ? independent.flicker / dp.flicker : INFINITY,
      100.0 * path.total_value / path.independent_total_value, seconds);
  if (!json_out.empty()) {
    nlohmann::json j = {{"lightpath", path_file},
                        {"frames", n},
                        {"fps", path.fps},
                        {"bound_deg_s", path.max_speed_deg_s},
                        {"render_size", size},
                        {"dp",
                         {{"max_step_deg", dp.max_step_deg},
                          {"mean_step_deg", dp.mean_step_deg},
                          {"flicker", dp.flicker},
                          {"max_flicker", dp.max_flicker},
                          {"per_frame", dp_flicker}}},
                        {"independent",
                         {{"max_step_deg", independent.max_step_deg},
                          {"mean_step_deg", independent.mean_step_deg},
                          {"flicker", independent.flicker},
                          {"max_flicker", independent.max_flicker},
                          {"per_frame", ind_flicker}}},
                        {"objective_ratio", path.total_value / path.independent_total_value}};
    std::ofstream(json_out) << j.dump(1) << "\n";
  }
  return 0;
}
