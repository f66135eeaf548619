// Parts of one accurate key-light evaluation (the accurate check's and the accurate
// planner's unit of work): the light volume, the per-sample lookup, and each term of
// Eq. 3. Medians of --repeats runs per part, one direction at a time on --threads.
// docs/benchmarks.md ("Planning speed", the accurate check).
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/objectives.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>

namespace fs = std::filesystem;
using namespace keylight;
using Clock = std::chrono::steady_clock;

namespace {
using bench::median;

template <class F>
double timeMs(int repeats, F&& f) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return median(t);
}
}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Keylight: the parts of one accurate key-light evaluation"};
  std::string data_dir = bench::dataDir();
  std::vector<std::string> names = {"engine",        "aneurism", "boston_teapot", "cthead",
                                    "chest_ct_lidc", "mrbrain",  "neghip",        "mri_head_ch2"};
  int repeats = 7, threads = 2, resolution = 128, view_size = 128;
  double lon_deg = 60.0, lat_deg = 35.0;
  app.add_option("--data", data_dir);
  app.add_option("--volumes", names)->delimiter(',');
  app.add_option("--repeats", repeats);
  app.add_option("--threads", threads);
  app.add_option("--light-volume", resolution, "light-volume resolution");
  app.add_option("--view-size", view_size);
  app.add_option("--lon", lon_deg, "key direction in the eye frame, degrees");
  app.add_option("--lat", lat_deg);
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  for (const auto& name : names) {
    const fs::path file = bench::findSharedVolume(data_dir, name);
    if (file.empty()) {
      std::cerr << "no volume " << name << " in " << data_dir << "\n";
      return 1;
    }
    const Volume volume = readVolume(file);
    const ClassifiedVolume cv =
        classifyVolume(volume, loadTransferFunction(fs::path(data_dir) / "tf" / (name + ".json")));
    const Camera camera = frameVolume(volume, 30.0, 30.0, 20.0);
    const ExtinctionGrid grid = buildExtinctionGrid(cv, resolution);
    const LightingModel model{&grid, kDefaultConeAperture, kDefaultLookupOffsetCells};
    const ViewContext view = makeViewContext(cv, camera, ViewContextSettings{view_size, view_size, 0.5, 1.5});
    const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
    const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(LonLat{lon_deg * std::numbers::pi / 180.0,
                                                                             lat_deg * std::numbers::pi / 180.0}));
    LightVolume lv;
    std::vector<float> ill;
    CandidateImage image;
    KeyLightTerms terms;
    const double t_volume = timeMs(repeats, [&] { lv = buildLightVolume(grid, l, model.cone_aperture); });
    const double t_lookup =
        timeMs(repeats, [&] { ill = sampleIlluminance(view.samples, lv, model.lookup_offset_cells); });
    std::vector<float> swept;
    const double t_swept = timeMs(repeats, [&] {
      swept = sweepShadingIlluminance(grid, l, model.cone_aperture, model.lookup_offset_cells, view.samples.samples);
    });
    if (swept != ill) {
      std::cerr << name << ": sweepShadingIlluminance differs from the stored light volume's lookup\n";
      return 1;
    }
    double local = 0.0, shadow = 0.0, aerial = 0.0;
    const double t_local = timeMs(repeats, [&] {
      local = localShapePerception(view.samples, ill, l, view.camera.position, options.jnd, options.local);
    });
    const double t_image = timeMs(repeats, [&] { image = candidateImage(view, ill, l); });
    const double t_shadow = timeMs(repeats, [&] { shadow = shadowPerception(view, image, l, options); });
    const double t_aerial = timeMs(repeats, [&] { aerial = aerialPerception(view, ill, l, options); });
    const double t_all =
        timeMs(repeats, [&] { terms = evaluateKeyLight(view, accurateIlluminance(view, model, l), l, options); });
    // The simplified side for comparison: its basis (13 light volumes on the planner's
    // grid, as keylight plan), the evaluator's preparation and one node.
    const int planner_resolution = plannerLightVolumeResolution(cv, camera, view_size, resolution);
    const ExtinctionGrid planner_grid = buildExtinctionGrid(cv, planner_resolution);
    LightingModel planner_model{&planner_grid, kDefaultConeAperture, kDefaultLookupOffsetCells};
    BasisIlluminance basis;
    const double t_basis = timeMs(repeats, [&] { basis = basisIlluminance(view, planner_model, kDefaultBasisLayout); });
    std::unique_ptr<SimplifiedEvaluator> evaluator;
    const double t_prepare =
        timeMs(repeats, [&] { evaluator = std::make_unique<SimplifiedEvaluator>(view, basis, options); });
    const LonLat node{lon_deg * std::numbers::pi / 180.0, lat_deg * std::numbers::pi / 180.0};
    const double t_node = timeMs(repeats, [&] { (void)evaluator->evaluate(node); });
    nlohmann::json j = {{"volume", name},
                        {"samples", view.samples.samples.size()},
                        {"light_volume", resolution},
                        {"threads", threads},
                        {"repeats", repeats},
                        {"ms",
                         {{"light_volume", t_volume},
                          {"lookup", t_lookup},
                          {"light_volume_and_lookup_in_one_sweep", t_swept},
                          {"local", t_local},
                          {"candidate_image", t_image},
                          {"shadow", t_shadow},
                          {"aerial", t_aerial},
                          {"evaluation", t_all},
                          {"simplified_basis", t_basis},
                          {"simplified_prepare", t_prepare},
                          {"simplified_node", t_node}}},
                        {"planner_light_volume", planner_resolution},
                        {"terms", {{"key", terms.key}, {"local", local}, {"shadow", shadow}, {"aerial", aerial}}}};
    std::cout << j.dump() << std::endl;
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
