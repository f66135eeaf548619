// Is the planner's level of a large volume inside the noise of the plan it replaces?
// (docs/speed-accuracy.md, "The level of a 512-class volume, against the plan's own
// noise".)
//
// `keylight plan` reads a level of the volume with no axis longer than twice its view
// (plannerVolumeLevel). On a volume larger than that, the level's key light differs from
// the key planned on the volume itself. This program sets that difference beside the
// plan's own noise: how far the full-resolution plan's key moves under changes that carry
// no information about the lighting, the camera moved sideways by half a pixel of the
// 128^2 view (right, up, both) and the view buffer 8 pixels smaller or larger
// (docs/stability.md, section 4, measures the same on the 256-class volumes).
//
// For each scene file and each camera azimuth (the scene's camera with its azimuth
// replaced), `keylight plan`'s key search (planView with its defaults, no accessories) is
// run on the volume itself (the reference), on its planner level, and on the volume itself
// under each perturbation. Each key is measured against the reference key by
//   - the great-circle angle;
//   - the regret of the volume's own accurate objective at the reference camera and view
//     (1 - C_key(key) / C_key(reference key); the scene's light-volume resolution);
//   - the SSIM (bench_support.h) of the key light alone rendered at 512^2 on the volume
//     itself (128^3 light volumes, the scene's cone) against the reference key's rendering.
// One JSON line per (scene, azimuth, setting) on stdout. On stderr: per error, the medians
// over the views, the level against each perturbation view by view (sign test), and
// whether the level is inside the noise (the rule is at the end of main).
//
//   build/tests/bench/keylight_bench_plan_level_noise --scenes bench-out/large/engine_512x512x440_uint8.json,...
//       [--azimuths 0,45,...] [--level halve|cap] [--plan-voxels N] [--threads T]

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_phases.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>
#include <keylight/render/volume_level.h>

#include "bench_support.h"

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

using namespace keylight;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

// One way of planning the view: which volume the planner reads and what changes.
struct Setting {
  std::string name;
  bool level = false;      // the planner's level (plannerVolumeLevel) instead of the volume itself
  int view_size = 128;     // the planner's view buffer
  glm::dvec2 pan_px{0.0};  // the camera moved sideways by this many pixels of the 128^2 view
  bool perturbation() const { return !level && (view_size != 128 || pan_px != glm::dvec2(0.0)); }
};

struct Errors {
  double angle_deg = 0.0, regret = 0.0, one_minus_ssim = 0.0;
};

// The one-sided sign test's p-value: the chance of `worse` or more of `worse + better`
// fair coin flips landing on "worse".
double signTestP(int worse, int better) {
  const int n = worse + better;
  double p = 0.0;
  for (int k = worse; k <= n; ++k)
    p += std::exp(std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0));
  return p * std::pow(0.5, n);
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Keylight: the planner's volume level against the full-resolution plan's own noise"};
  std::vector<std::string> scene_files;
  std::vector<double> azimuths = {30.0, 120.0, 210.0, 300.0};
  int threads = 2;
  std::string level_rule = "halve";
  int plan_voxels = 0;
  app.add_option("--plan-voxels", plan_voxels,
                 "the level's cap per axis, as `keylight plan --plan-voxels` (default: twice the 128^2 view)");
  app.add_option("--level", level_rule,
                 "halve: the planner's level as `keylight plan` builds it (levelDims); cap: each axis longer than "
                 "the cap resampled to exactly the cap")
      ->check(CLI::IsMember({"halve", "cap"}));
  app.add_option("--scenes", scene_files, "scene files of large volumes (tests/bench/make_large_volumes.py)")
      ->required()
      ->delimiter(',');
  app.add_option("--azimuths", azimuths, "camera azimuths (deg), one view each")->delimiter(',');
  app.add_option("--threads", threads);
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  std::vector<Setting> settings = {{"full"}, {"level", true}};
  for (const glm::dvec2 pan : {glm::dvec2(0.5, 0.0), glm::dvec2(0.0, 0.5), glm::dvec2(0.5, 0.5)}) {
    char label[32];
    std::snprintf(label, sizeof label, "pan %.1f, %.1f px", pan.x, pan.y);
    settings.push_back({label, false, 128, pan});
  }
  for (const int size : {120, 136}) settings.push_back({"view " + std::to_string(size), false, size});

  // Per view: the level's errors and every perturbation's.
  std::vector<Errors> level_errors;
  std::vector<std::vector<Errors>> noise_errors;
  std::vector<double> level_seconds, full_seconds;
  for (const std::string& file : scene_files) {
    Scene scene = loadScene(file);
    if (!scene.auto_camera) {
      std::fprintf(stderr, "%s: needs an automatic camera (\"camera\": {\"auto\": ...})\n", file.c_str());
      return 1;
    }
    const Volume volume = readVolume(scene.volume_path);
    const int cap = plannerVolumeMaxVoxels(128, plan_voxels);
    const Volume level = level_rule == "halve" ? plannerVolumeLevel(volume, 128, plan_voxels)
                                               : resampleVolume(volume, glm::min(volume.dims, glm::ivec3(cap)));
    const ClassifiedVolume full_cv = classifyVolume(volume, scene.transfer_function);
    const ClassifiedVolume level_cv = classifyVolume(level, scene.transfer_function);
    const PlannerScene full_planner(scene, full_cv), level_planner(scene, level_cv);
    const ExtinctionGrid& objective_grid = full_planner.extinction(scene.lighting.light_volume_resolution);
    const LightingModel objective_model{&objective_grid, scene.lighting.cone_aperture,
                                        scene.lighting.lookup_offset_cells};
    const ExtinctionGrid& render_grid = full_planner.extinction(128);
    const std::string name = std::filesystem::path(file).stem().string();
    std::fprintf(stderr, "%s: %d x %d x %d, level %d x %d x %d\n", name.c_str(), volume.dims.x, volume.dims.y,
                 volume.dims.z, level.dims.x, level.dims.y, level.dims.z);

    for (const double azimuth : azimuths) {
      scene.auto_camera->azimuth_deg = azimuth;
      const Camera camera = sceneCamera(scene, volume);
      const PlanSettings defaults = PlanSettings::defaults();
      const KeyObjectiveOptions options = defaults.objectiveOptions();
      const ViewContext view =
          makeViewContext(full_cv, camera, ViewContextSettings{128, 128, scene.render.sample_step, 1.5});
      auto accurateKey = [&](LonLat d) {
        const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(d));
        return evaluateKeyLight(view, accurateIlluminance(view, objective_model, l), l, options).key;
      };
      auto luma = [&](LonLat d) {
        RayCastSettings rs = scene.render;
        rs.width = rs.height = 512;
        return bench::luma8(bench::pictureOf(
            renderFrame(full_cv, render_grid, camera, {Light{d, 1.0, LightRole::Key}}, rs, scene.lighting)));
      };
      LonLat reference{};
      double reference_value = 0.0;
      std::vector<double> reference_luma;
      Errors level_error;
      std::vector<Errors> noise;
      for (const Setting& s : settings) {
        PlanSettings plan_settings = defaults;
        plan_settings.view_size = s.view_size;
        plan_settings.accessories = false;
        const ViewPlan plan =
            planView(s.level ? level_planner : full_planner, pannedCamera(camera, s.pan_px, 128), plan_settings);
        const LonLat key = plan.key.direction;
        if (s.name == "full") {
          reference = key, reference_value = accurateKey(key), reference_luma = luma(key);
          full_seconds.push_back(plan.key_seconds);
        }
        if (s.level) level_seconds.push_back(plan.key_seconds);
        Errors e;
        e.angle_deg = bench::angleDeg(key, reference);
        e.regret = reference_value != 0.0 ? 1.0 - accurateKey(key) / reference_value : 0.0;
        e.one_minus_ssim = 1.0 - bench::ssim(luma(key), reference_luma, 512, 512);
        if (s.level) level_error = e;
        if (s.perturbation()) noise.push_back(e);
        std::cout << nlohmann::json{{"scene", name},
                                    {"azimuth_deg", azimuth},
                                    {"setting", s.name},
                                    {"key", {{"lon_deg", key.lon * kDeg}, {"lat_deg", key.lat * kDeg}}},
                                    {"key_seconds", plan.key_seconds},
                                    {"angle_deg", e.angle_deg},
                                    {"regret", e.regret},
                                    {"one_minus_ssim", e.one_minus_ssim}}
                         .dump()
                  << std::endl;
        std::fprintf(stderr,
                     "  azimuth %5.1f %-18s key (%6.1f, %5.1f) %5.1f deg, regret %6.2f %%, 1 - SSIM %.4f, %.3f s\n",
                     azimuth, s.name.c_str(), key.lon * kDeg, key.lat * kDeg, e.angle_deg, 100.0 * e.regret,
                     e.one_minus_ssim, plan.key_seconds);
      }
      level_errors.push_back(level_error);
      noise_errors.push_back(noise);
    }
  }

  // Per error and setting: the median over the views and, for each perturbation, how
  // many views the level is worse / better on (beyond a tie) with the one-sided sign test
  // for "the level is worse". The level is inside the noise in an error when some
  // perturbation's median is at least the level's and no sign test finds the level worse
  // at p < 0.05: the rule by which docs/speed-accuracy.md's chart calls one setting worse
  // than another, applied against changes that carry no information.
  struct Metric {
    const char* name;
    double Errors::*field;
    double tie;
  };
  const Metric metrics[] = {{"key angle (deg)", &Errors::angle_deg, 0.01},
                            {"regret", &Errors::regret, 1e-4},
                            {"1 - SSIM", &Errors::one_minus_ssim, 1e-4}};
  const std::size_t views = level_errors.size();
  std::fprintf(stderr, "\n%zu views; key search: level %.3f s, full %.3f s (medians)\n", views,
               bench::median(level_seconds), bench::median(full_seconds));
  for (const Metric& m : metrics) {
    std::vector<double> level;
    for (const Errors& e : level_errors) level.push_back(e.*m.field);
    const double level_median = bench::median(level);
    std::fprintf(stderr, "%s: level median %.4f\n", m.name, level_median);
    double largest_median = 0.0, smallest_p = 1.0;
    int column = 0;
    for (const Setting& s : settings) {
      if (!s.perturbation()) continue;
      std::vector<double> values;
      int worse = 0, better = 0;
      for (std::size_t v = 0; v < views; ++v) {
        const double n = noise_errors[v][column].*m.field;
        values.push_back(n);
        worse += level[v] > n + m.tie, better += level[v] < n - m.tie;
      }
      ++column;
      const double p = signTestP(worse, better);
      largest_median = std::max(largest_median, bench::median(values));
      smallest_p = std::min(smallest_p, p);
      std::fprintf(stderr, "  %-18s median %.4f; level worse / better on %d / %d views, sign test p = %.3f\n",
                   s.name.c_str(), bench::median(values), worse, better, p);
    }
    std::fprintf(stderr, "  %s\n",
                 level_median <= largest_median && smallest_p >= 0.05
                     ? "inside the noise"
                     : "outside the noise (above every perturbation's median, or a sign test at p < 0.05)");
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
