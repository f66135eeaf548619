// The slice engine's backends side by side (docs/benchmarks.md, "The slice engine"): for
// each shared volume, the planner's view and basis as `keylight plan` builds them, then
// the whole simplified key slice (every node of the key grid) on the CPU backend and on an
// OpenCL device, the two alternating round by round; the per-round ratio and the largest
// relative difference of C_key between them; and the planner's light sweeps on both (the 13
// basis light volumes, one accurate-check light volume) with their largest difference.
// It prints the devices it ran on, so that it runs unchanged on a machine with a GPU.
// --march-targets also times the CPU slice with its shadow path (contour pass and march)
// in the vector lanes of every instruction set this machine runs (Highway's targets) and
// ray by ray, round by round, as a machine with only that instruction set would run it.
//
//   keylight_bench_slice_engine [--volumes a,b] [--repeats R] [--threads T] [--device opencl[:N]]
//                               [--march-census] [--march-targets]

#include <keylight/planner/global_effects.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"
#include "reference_planner.h"

#include <hwy/targets.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>

using namespace keylight;
using Clock = std::chrono::steady_clock;

using bench::median;

namespace {
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Keylight slice engine: the whole key slice on the CPU and on OpenCL"};
  std::string data_dir = keylight::bench::dataDir();
  std::vector<std::string> names = {"engine",        "aneurism", "boston_teapot", "cthead",
                                    "chest_ct_lidc", "mrbrain",  "neghip",        "mri_head_ch2"};
  int repeats = 3, threads = 2, key_n = PlanSettings::defaults().key_n, view_size = PlanSettings::defaults().view_size;
  std::string device = "opencl";
  bool census = false, march_targets = false;
  app.add_option("--data", data_dir);
  app.add_option("--volumes", names)->delimiter(',');
  app.add_option("--repeats", repeats, "rounds; each times both backends once");
  app.add_option("--threads", threads, "the CPU backend's threads");
  app.add_option("--key-n", key_n);
  app.add_option("--view-size", view_size);
  app.add_option("--device", device, "the OpenCL device (opencl or opencl:N; cpu: the CPU backend alone)");
  app.add_flag("--march-census", census,
               "also count the shadow marches' steps at every node: with the early stop, without, and with an "
               "oracle's stop (the bound on any exact early stop; tests/support/reference_planner.h)");
  app.add_flag("--march-targets", march_targets,
               "also time the CPU slice with the shadow path (contour pass and march) in each instruction set's lanes "
               "and ray by ray");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  const std::shared_ptr<const SliceEngine> other = makeSliceEngine(parseSliceDevice(device));
  const SliceEngine& cpu = cpuSliceEngine();
  std::cerr << "CPU backend: " << threads << " threads; other backend: " << other->description() << "\n";
  const PlanSettings settings = PlanSettings::defaults();
  const SphericalGrid grid = keyLightGrid(key_n);
  std::vector<LonLat> directions(grid.size());
  for (int i = 0; i < grid.size(); ++i) directions[i] = grid.node(i);

  for (const auto& name : names) {
    const Scene scene = bench::sharedScene(data_dir, name, 30.0, 20.0, 128);
    const Volume volume = readVolume(scene.volume_path);
    const Volume level = plannerVolumeLevel(volume, view_size);
    const ClassifiedVolume cv = classifyVolume(level, scene.transfer_function);
    const Camera camera = sceneCamera(scene, volume);
    const PlannerScene planner(scene, cv);
    const int resolution = planLightVolumeResolution(planner, camera, settings);
    const LightingModel model{&planner.extinction(resolution), scene.lighting.cone_aperture,
                              scene.lighting.lookup_offset_cells, settings.basis_aperture};
    const ViewContext view =
        makeViewContext(cv, camera, ViewContextSettings{view_size, view_size, scene.render.sample_step, 1.5});
    const BasisIlluminance basis = basisIlluminance(view, model, settings.basis_layout);
    // The evaluator's preparation (the tables of the view), timed over the rounds too.
    std::vector<double> prepare_rounds_s;
    for (int r = 0; r < repeats; ++r) {
      const auto tp = Clock::now();
      const SimplifiedEvaluator timed(view, basis, settings.objectiveOptions());
      prepare_rounds_s.push_back(since(tp));
    }
    SimplifiedEvaluator evaluator(view, basis, settings.objectiveOptions());
    const double prepare_s = median(prepare_rounds_s);
    const auto tu = Clock::now();
    const std::unique_ptr<PreparedSlice> on_other = other->prepare(evaluator);
    const double upload_s = since(tu);
    const std::unique_ptr<PreparedSlice> on_cpu = cpu.prepare(evaluator);
    std::vector<KeyLightTerms> a(directions.size()), b(directions.size());
    std::vector<double> cpu_s, other_s, ratio;
    for (int r = 0; r < repeats; ++r) {
      auto t = Clock::now();
      on_cpu->evaluate(directions, a);
      cpu_s.push_back(since(t));
      t = Clock::now();
      on_other->evaluate(directions, b);
      other_s.push_back(since(t));
      ratio.push_back(other_s.back() / cpu_s.back());
    }
    // The planner's light sweeps on both backends (SliceEngine::shadingIlluminance): the 13
    // basis volumes at the basis resolution, and one accurate-check volume at the scene's
    // check resolution, alternating round by round as the slices do.
    const int check_resolution = checkLightVolumeResolution(scene.lighting.light_volume_resolution);
    const ExtinctionGrid& check_grid = planner.extinction(check_resolution);
    std::vector<glm::dvec3> basis_lights;
    for (const auto& d : basisDirections(BasisLayout::TwoRings))
      basis_lights.push_back(worldFromEye(view.frame, eyeVectorFromLonLat(d.front())));
    const glm::dvec3 check_light = worldFromEye(view.frame, eyeVectorFromLonLat(grid.node(grid.size() / 3)));
    const auto& samples = view.samples.samples;
    std::vector<double> basis_cpu_s, basis_other_s, basis_ratio, check_cpu_s, check_other_s, check_ratio;
    double sweep_max_diff = 0.0;
    for (int r = 0; r < repeats; ++r) {
      auto t = Clock::now();
      const auto basis_cpu = cpu.shadingIlluminance(*model.extinction, basis_lights, model.basis_aperture,
                                                    model.lookup_offset_cells, samples);
      basis_cpu_s.push_back(since(t));
      t = Clock::now();
      const auto basis_other = other->shadingIlluminance(*model.extinction, basis_lights, model.basis_aperture,
                                                         model.lookup_offset_cells, samples);
      basis_other_s.push_back(since(t));
      basis_ratio.push_back(basis_other_s.back() / basis_cpu_s.back());
      t = Clock::now();
      const auto check_cpu = cpu.shadingIlluminance(check_grid, {&check_light, 1}, model.cone_aperture,
                                                    model.lookup_offset_cells, samples);
      check_cpu_s.push_back(since(t));
      t = Clock::now();
      const auto check_other = other->shadingIlluminance(check_grid, {&check_light, 1}, model.cone_aperture,
                                                         model.lookup_offset_cells, samples);
      check_other_s.push_back(since(t));
      check_ratio.push_back(check_other_s.back() / check_cpu_s.back());
      for (std::size_t d = 0; d < basis_cpu.size(); ++d)
        for (std::size_t i = 0; i < samples.size(); ++i)
          sweep_max_diff = std::max(sweep_max_diff, static_cast<double>(std::abs(basis_cpu[d][i] - basis_other[d][i])));
      for (std::size_t i = 0; i < samples.size(); ++i)
        sweep_max_diff = std::max(sweep_max_diff, static_cast<double>(std::abs(check_cpu[0][i] - check_other[0][i])));
    }
    MarchCensus march;
    if (census) {
      std::vector<MarchCensus> per_node(directions.size());
      tbb::parallel_for(std::size_t{0}, directions.size(), [&](std::size_t i) {
        per_node[i] = SimplifiedEvaluatorReference::marchCensus(evaluator, directions[i]);
      });
      for (const MarchCensus& c : per_node) {
        march.rays += c.rays, march.hits += c.hits;
        march.steps_early_stop += c.steps_early_stop, march.steps_no_stop += c.steps_no_stop;
        march.steps_oracle += c.steps_oracle;
      }
    }
    // The CPU slice per march: each Highway target's lanes, then ray by ray, round by round;
    // each round's ratio of ray by ray to the lanes.
    nlohmann::json per_march;
    if (march_targets) {
      const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
      std::vector<std::vector<double>> lanes_s(targets.size()), speed_up(targets.size());
      std::vector<double> rays_s;
      std::vector<KeyLightTerms> c(directions.size());
      for (int r = 0; r < repeats; ++r) {
        std::vector<double> round(targets.size());
        for (std::size_t t = 0; t < targets.size(); ++t) {
          hwy::SetSupportedTargetsForTest(targets[t]);
          const auto t0 = Clock::now();
          on_cpu->evaluate(directions, c);
          round[t] = since(t0);
          lanes_s[t].push_back(round[t]);
        }
        hwy::SetSupportedTargetsForTest(0);
        evaluator.setVectorMarch(false);
        const auto t0 = Clock::now();
        on_cpu->evaluate(directions, c);
        rays_s.push_back(since(t0));
        evaluator.setVectorMarch(true);
        for (std::size_t t = 0; t < targets.size(); ++t) speed_up[t].push_back(rays_s.back() / round[t]);
      }
      per_march["rays_s"] = median(rays_s);
      for (std::size_t t = 0; t < targets.size(); ++t)
        per_march[hwy::TargetName(targets[t])] = {{"slice_s", median(lanes_s[t])},
                                                  {"rays_over_lanes", median(speed_up[t])}};
    }
    double max_rel = 0.0;
    int pairs_differ = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double scale = std::max(std::abs(a[i].key), std::abs(b[i].key));
      if (scale > 0.0) max_rel = std::max(max_rel, std::abs(a[i].key - b[i].key) / scale);
      pairs_differ += a[i].shadow_pairs != b[i].shadow_pairs;
    }
    const nlohmann::json row = {{"volume", name},
                                {"nodes", grid.size()},
                                {"view_size", view_size},
                                {"view_samples", view.samples.samples.size()},
                                {"light_volume", resolution},
                                {"threads", threads},
                                {"prepare_s", prepare_s},
                                {"cpu", cpu.description()},
                                {"cpu_slice_s", median(cpu_s)},
                                {"cpu_rounds_s", cpu_s},
                                {"other", other->description()},
                                {"other_upload_s", upload_s},
                                {"other_slice_s", median(other_s)},
                                {"other_rounds_s", other_s},
                                {"other_over_cpu", median(ratio)},
                                {"max_rel_key", max_rel},
                                {"nodes_pairs_differ", pairs_differ},
                                {"check_light_volume", check_resolution},
                                {"basis_cpu_s", median(basis_cpu_s)},
                                {"basis_other_s", median(basis_other_s)},
                                {"basis_other_over_cpu", median(basis_ratio)},
                                {"check_cpu_s", median(check_cpu_s)},
                                {"check_other_s", median(check_other_s)},
                                {"check_other_over_cpu", median(check_ratio)},
                                {"sweep_max_abs_diff", sweep_max_diff}};
    nlohmann::json out = row;
    if (march_targets) out["march_targets"] = per_march;
    if (census) {
      const double nodes = static_cast<double>(directions.size());
      out["march_per_direction"] = {{"rays", march.rays / nodes},
                                    {"hits", march.hits / nodes},
                                    {"steps_early_stop", march.steps_early_stop / nodes},
                                    {"steps_no_stop", march.steps_no_stop / nodes},
                                    {"steps_oracle", march.steps_oracle / nodes}};
    }
    std::cout << out.dump() << std::endl;
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
