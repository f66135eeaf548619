// The animation's per-frame model against the one it replaced: each frame's key landscape
// from planView with `keylight plan`'s defaults (coarse-to-fine search, the accurate
// check folded into the landscape, basis light volumes from the scene's footprint) against
// section 5's exhaustive simplified slice with no check on the scene's own light volumes.
// Per orbit and model: the path's summed accurate C_key (the accurate objective of the
// accurate planner, on the scene's light volumes, at each frame's smoothed key), the
// slices' cost per frame, the largest key step.
//
//   keylight_bench_animation_model [--scene scenes/engine-orbit.json] [--fps 3]
//       [--volumes aneurism,...] [--out bench-out/animation-model] [--json results.json]
//
// Orbits: the bundled scene's, and for each shared volume an orbit like it (its reference
// transfer function, elevation 25 deg, a full turn from azimuth 30 in 8 s, the distance of
// the scene's automatic camera, 384^2, 128^3 light volumes). Accessory lights off: the
// key is what changed.

#include <keylight/planner/animation.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <CLI/CLI.hpp>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.h"

using namespace keylight;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

struct ModelRun {
  double accurate_sum = 0.0;
  double slices_s_per_frame = 0.0;
  double max_step_deg = 0.0;
  std::vector<LonLat> keys;
};

// A scene like the bundled orbit's for one shared volume.
fs::path writeOrbitScene(const fs::path& dir, const std::string& name, const fs::path& volume,
                         const std::string& data) {
  Scene probe;
  {
    const fs::path still = dir / (name + "-still.json");
    std::ofstream(still) << nlohmann::json{{"volume", volume.string()},
                                           {"transfer_function", data + "/tf/" + name + ".json"},
                                           {"camera",
                                            {{"auto", {{"azimuth", 30}, {"elevation", 25}, {"view_angle", 30}}}}}}
                                .dump();
    probe = loadScene(still);
  }
  const Volume header = readVolume(probe.volume_path);
  const Camera camera = sceneCamera(probe, header);
  const glm::dvec3 lo = header.origin, hi = header.origin + header.spacing * glm::dvec3(header.dims - 1);
  const glm::dvec3 centre = 0.5 * (lo + hi);
  nlohmann::json scene = {{"volume", volume.string()},
                          {"transfer_function", data + "/tf/" + name + ".json"},
                          {"camera_path",
                           {{"type", "orbit"},
                            {"FocalPoint", {centre.x, centre.y, centre.z}},
                            {"Axis", {0, 0, 1}},
                            {"Front", {0, -1, 0}},
                            {"Distance", glm::length(camera.position - camera.focal_point)},
                            {"Elevation", 25},
                            {"AzimuthStart", 30},
                            {"AzimuthSweep", 360},
                            {"Duration", 8},
                            {"ViewAngle", 30}}},
                          {"image", {{"width", 384}, {"height", 384}}},
                          {"sample_step", 0.5},
                          {"light_volume", {{"resolution", 128}, {"aperture_deg", 60}}}};
  const fs::path file = dir / (name + "-orbit.json");
  std::ofstream(file) << scene.dump(1);
  return file;
}

ModelRun runModel(const SceneData& data, const std::vector<AnimationFrame>& frames, const PlanSettings& plan,
                  double fps) {
  AnimationSettings s;
  s.fps = fps;
  s.plan = plan;
  s.plan.accessories = false;
  AnimationRunStats stats;
  const LightPath path = planAnimation(data, frames, s, {}, {}, nullptr, &stats);
  ModelRun run;
  run.slices_s_per_frame = stats.slices_s / static_cast<double>(frames.size());
  // The accurate objective the accurate planner maximizes: the scene's light volumes.
  const PlannerScene planner = data.planner();
  const LightingModel accurate{&planner.extinction(data.scene.lighting.light_volume_resolution),
                               data.scene.lighting.cone_aperture, data.scene.lighting.lookup_offset_cells,
                               plan.basis_aperture};
  const ViewContextSettings view_settings{plan.view_size, plan.view_size, data.scene.render.sample_step, 1.5};
  for (std::size_t k = 0; k < path.frames.size(); ++k) {
    const LightPathFrame& f = path.frames[k];
    const ViewContext view = makeViewContext(data.plannerVolume(), f.camera, view_settings);
    const KeyLightTerms terms = evaluateAccurateKeyLight(std::span<const ViewContext>(&view, 1), accurate, f.key_world,
                                                         plan.objectiveOptions());
    run.accurate_sum += terms.key;
    run.keys.push_back(f.key);
    if (k > 0) {
      const glm::dvec3 a = path.frames[k - 1].key_world, b = f.key_world;
      run.max_step_deg = std::max(run.max_step_deg, std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)) * kDeg);
    }
  }
  return run;
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"the animation's per-frame model: plan's defaults against section 5's unchecked slice"};
  std::string bundled = "scenes/engine-orbit.json", volumes_csv, out_dir = "bench-out/animation-model", json_out;
  double fps = 3.0;
  app.add_option("--scene", bundled, "the bundled orbit scene ('' to skip)");
  app.add_option("--fps", fps, "frames per second of the 8 s orbits");
  app.add_option("--volumes", volumes_csv, "shared volumes, comma-separated (default: all eight)");
  app.add_option("--out", out_dir, "folder for the generated scenes");
  app.add_option("--json", json_out, "results as JSON lines");
  CLI11_PARSE(app, argc, argv);

  const std::string data = fs::absolute(bench::dataDir()).string();
  fs::create_directories(out_dir);
  std::vector<std::pair<std::string, fs::path>> scenes;
  if (!bundled.empty()) scenes.emplace_back("bundled (engine)", bundled);
  std::vector<std::string> names = {"aneurism", "boston_teapot", "chest_ct_lidc", "cthead",
                                    "engine",   "mrbrain",       "mri_head_ch2",  "neghip"};
  if (!volumes_csv.empty()) {
    names.clear();
    std::stringstream ss(volumes_csv);
    for (std::string n; std::getline(ss, n, ',');) names.push_back(n);
  }
  for (const std::string& n : names) {
    const fs::path v = bench::findSharedVolume(data, n);
    if (v.empty()) {
      std::fprintf(stderr, "no shared volume %s in %s\n", n.c_str(), data.c_str());
      return 1;
    }
    scenes.emplace_back(n, writeOrbitScene(out_dir, n, v, data));
  }

  PlanSettings unchecked = PlanSettings::defaults();
  unchecked.coarse_n = 0;
  unchecked.accurate_check = 0;
  std::ofstream json;
  if (!json_out.empty()) json.open(json_out);
  std::printf(
      "| orbit | frames | summed accurate C_key: plan's model / unchecked | ratio | slices per frame (s): plan's / "
      "unchecked | largest key step (deg): plan's / unchecked | key angle, median over frames (deg) |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& [label, file] : scenes) {
    const SceneData scene = loadSceneData(file, PlanSettings::defaults().view_size, false);
    const std::vector<AnimationFrame> frames = animationFrames(*scene.scene.camera_path, fps, 0, -1);
    unchecked.light_volume = scene.scene.lighting.light_volume_resolution;
    const ModelRun planned = runModel(scene, frames, PlanSettings::defaults(), fps);
    const ModelRun old = runModel(scene, frames, unchecked, fps);
    std::vector<double> angles;
    for (std::size_t k = 0; k < frames.size(); ++k) angles.push_back(bench::angleDeg(planned.keys[k], old.keys[k]));
    std::printf("| %s | %zu | %.4f / %.4f | %.4f | %.3f / %.3f | %.2f / %.2f | %.1f |\n", label.c_str(), frames.size(),
                planned.accurate_sum, old.accurate_sum, planned.accurate_sum / old.accurate_sum,
                planned.slices_s_per_frame, old.slices_s_per_frame, planned.max_step_deg, old.max_step_deg,
                bench::median(angles));
    std::fflush(stdout);
    if (json.is_open())
      json << nlohmann::json{{"orbit", label},
                             {"frames", frames.size()},
                             {"fps", fps},
                             {"accurate_sum_plan_model", planned.accurate_sum},
                             {"accurate_sum_unchecked", old.accurate_sum},
                             {"slices_s_per_frame_plan_model", planned.slices_s_per_frame},
                             {"slices_s_per_frame_unchecked", old.slices_s_per_frame},
                             {"max_step_deg_plan_model", planned.max_step_deg},
                             {"max_step_deg_unchecked", old.max_step_deg},
                             {"key_angle_median_deg", bench::median(angles)}}
                  .dump()
           << "\n";
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
