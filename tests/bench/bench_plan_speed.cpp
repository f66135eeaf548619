// Per-frame planning time broken down as the paper's Table 1 (docs/benchmarks.md):
// key, fill and detail lights with the simplified planner, and the final 512x512
// rendering with the planned rig, for each shared 256-class volume; medians of --repeats.

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_phases.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"
#include "reference_planner.h"  // tests/support: the straightforward evaluation --check compares with

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <numbers>

namespace fs = std::filesystem;
using namespace keylight;
using Clock = std::chrono::steady_clock;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double relativeDifference(double a, double b) {
  const double scale = std::max(std::abs(a), std::abs(b));
  return scale > 0.0 ? std::abs(a - b) / scale : 0.0;
}

// --check: the key slice of the fast simplified evaluation against
// evaluateSimplifiedReference (tests/support, the straightforward evaluation), node by
// node: the largest relative difference of each term, the count of nodes whose terms
// differ at all, and whether the argmax is the same.
nlohmann::json checkSlice(const ViewContext& view, const BasisIlluminance& basis, const KeyObjectiveOptions& options,
                          const KeySlice& slice) {
  const SimplifiedEvaluator evaluator(view, basis, options);
  std::vector<KeyLightTerms> ref(slice.grid.size());
  tbb::parallel_for(0, slice.grid.size(),
                    [&](int i) { ref[i] = evaluateSimplifiedReference(evaluator, slice.grid.node(i)); });
  std::vector<float> ref_value(ref.size());
  double d_key = 0.0, d_local = 0.0, d_shadow = 0.0, d_aerial = 0.0;
  int differing = 0, pair_count_differing = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ref_value[i] = static_cast<float>(ref[i].key);
    if (!slice.evaluated.empty() && !slice.evaluated[i]) continue;  // coarse-to-fine: interpolated there
    const KeyLightTerms& a = slice.terms[i];
    const KeyLightTerms& b = ref[i];
    d_key = std::max(d_key, relativeDifference(a.key, b.key));
    d_local = std::max(d_local, relativeDifference(a.local, b.local));
    d_shadow = std::max(d_shadow, relativeDifference(a.shadow, b.shadow));
    d_aerial = std::max(d_aerial, relativeDifference(a.aerial, b.aerial));
    if (a.key != b.key || a.local != b.local || a.shadow != b.shadow || a.aerial != b.aerial) ++differing;
    if (a.shadow_pairs != b.shadow_pairs || a.aerial_pixels != b.aerial_pixels) ++pair_count_differing;
  }
  const int ref_best = argmax(ref_value).index;
  return {{"max_rel_key", d_key},       {"max_rel_local", d_local},     {"max_rel_shadow", d_shadow},
          {"max_rel_aerial", d_aerial}, {"nodes_differing", differing}, {"nodes_count_differing", pair_count_differing},
          {"best", slice.best},         {"reference_best", ref_best},   {"same_best", ref_best == slice.best}};
}
}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Keylight planning speed (Table 1)"};
  std::string data_dir = keylight::bench::dataDir();
  std::vector<std::string> names = {"engine", "aneurism", "boston_teapot", "cthead", "chest_ct_lidc", "mrbrain"};
  int repeats = 3, threads = 2, key_n = PlanSettings::defaults().key_n,
      accessory_n = PlanSettings::defaults().accessory_n, view_size = PlanSettings::defaults().view_size, image = 512;
  int coarse_n = -1;  // keylight plan's default key search (0: every node; -1: the mode's default)
  app.add_option("--data", data_dir);
  app.add_option("--volumes", names)->delimiter(',');
  app.add_option("--repeats", repeats);
  app.add_option("--threads", threads);
  app.add_option("--key-n", key_n);
  app.add_option("--coarse-n", coarse_n, "coarse-to-fine key search from pi/2^n (0: every node), as keylight plan");
  app.add_option("--accessory-n", accessory_n);
  app.add_option("--view-size", view_size);
  int light_volume = 0;
  bool check_at_planner_resolution = false;
  app.add_flag("--check-at-planner-resolution", check_at_planner_resolution,
               "the accurate check on the planner's light volumes instead of the renderer's 128");
  app.add_option("--light-volume", light_volume,
                 "planner light-volume resolution (0: as keylight plan: the simplified planner's from the scene, at "
                 "most 128; the accurate planner 128)");
  bool check = false, accurate = false;
  int accurate_check = PlanSettings::defaults().accurate_check;  // as keylight plan
  bool accurate_climb = PlanSettings::defaults().accurate_climb;
  int check_rounds = -1;  // -1: as keylight plan, checkCorrectionRoundsFor the search
  app.add_option("--check-rounds", check_rounds,
                 "simplified: corrected rounds after the check (keylight plan --check-rounds)");
  app.add_option("--accurate-check", accurate_check,
                 "simplified: re-rank the best K key maxima by the accurate objective (0: off), as keylight plan")
      ->check(CLI::Range(0, 64));
  app.add_flag("--accurate-climb,!--no-accurate-climb", accurate_climb, "simplified: then climb (default on)");
  std::string basis_layout = basisLayoutName(PlanSettings::defaults().basis_layout);
  app.add_option("--basis", basis_layout, "simplified planner's basis layout")
      ->check(CLI::IsMember({"paper-mean", "two-rings"}));
  app.add_flag("--accurate", accurate,
               "the accurate planner as keylight plan --accurate runs it (a light volume per candidate, key and "
               "accessories; the key search coarse-to-fine unless --coarse-n 0)");
  double check_separation_deg = 0.0;
  app.add_option("--check-separation", check_separation_deg, "simplified: the checked maxima this far apart, deg");
  int phases = 1;
  app.add_option("--phases", phases,
                 "the key on the mean objective over M x M sub-pixel phases (keylight plan --phases)")
      ->check(CLI::Range(1, 8));
  app.add_flag("--check", check,
               "compare the key slice with the straightforward simplified evaluation (tests/support)");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  // The view planner's settings: the library's defaults with the flags applied.
  PlanSettings settings = PlanSettings::defaults();
  settings.mode = accurate ? SearchMode::Accurate : SearchMode::Simplified;
  settings.key_n = key_n, settings.accessory_n = accessory_n, settings.coarse_n = coarse_n;
  settings.view_size = view_size, settings.phases = phases, settings.light_volume = light_volume;
  settings.basis_layout = basisLayoutFromName(basis_layout);
  settings.accurate_check = accurate_check, settings.accurate_climb = accurate_climb;
  settings.check_rounds = check_rounds;
  settings.check_separation = check_separation_deg * std::numbers::pi / 180.0;
  settings.check_on_basis_grid = check_at_planner_resolution;
  const int rounds_used = settings.keySearchSettings().check_correction_rounds;

  for (const auto& name : names) {
    const Scene scene = bench::sharedScene(data_dir, name, 30.0, 20.0, 128);
    const Volume volume = readVolume(scene.volume_path);
    const ClassifiedVolume cv = classifyVolume(volume, scene.transfer_function);
    const Camera camera = sceneCamera(scene, volume);
    // The renderer's light volumes (the scene's) and the planner's, as `keylight plan`
    // chooses them; built outside the plan time, as there.
    const ExtinctionGrid grid = buildExtinctionGrid(cv, scene.lighting.light_volume_resolution);
    PlannerScene planner(scene, cv);
    planner.shareExtinction(scene.lighting.light_volume_resolution, grid);
    const int planner_resolution = planLightVolumeResolution(planner, camera, settings);
    planner.extinction(planner_resolution);
    std::vector<double> view_s, basis_s, key_s, check_s, fill_s, detail_s, render_s, total_s;
    std::vector<int> checked;
    std::vector<Light> rig;
    nlohmann::json check_result;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      const ViewPlan plan = planView(planner, camera, settings);
      total_s.push_back(since(t0));
      view_s.push_back(plan.view_seconds);
      basis_s.push_back(plan.basis_seconds);
      key_s.push_back(plan.search_seconds);
      check_s.push_back(plan.slice.accurate_check_seconds);
      checked.push_back(static_cast<int>(plan.slice.accurate_checked.size()));
      fill_s.push_back(plan.accessories.fill_seconds);
      detail_s.push_back(plan.accessories.detail_seconds);
      rig = plan.rig();
      if (check && r == 0 && !accurate) {  // not timed: the view and basis planView used, rebuilt
        const LightingModel model{&planner.extinction(planner_resolution), scene.lighting.cone_aperture,
                                  scene.lighting.lookup_offset_cells, settings.basis_aperture};
        const ViewContext view =
            makeViewContext(cv, camera, ViewContextSettings{view_size, view_size, scene.render.sample_step, 1.5});
        check_result = checkSlice(view, basisIlluminance(view, model, settings.basis_layout),
                                  settings.objectiveOptions(), plan.slice);
      }
      RayCastSettings rs = scene.render;
      rs.width = rs.height = image;
      const auto t = Clock::now();
      renderFrame(cv, grid, camera, rig, rs, scene.lighting);
      render_s.push_back(since(t));
    }
    const nlohmann::json row = {
        {"volume", name},
        {"mode", accurate ? "accurate" : "simplified"},
        {"basis", accurate ? "" : basis_layout},
        {"repeats", repeats},
        {"threads", threads},
        {"key_n", key_n},
        {"coarse_n", coarse_n},
        {"accessory_n", accessory_n},
        {"view_size", view_size},
        {"phases", phases},
        {"check_separation_deg", check_separation_deg},
        {"light_volume", planner_resolution},
        {"check_light_volume",
         check_at_planner_resolution ? planner_resolution : scene.lighting.light_volume_resolution},
        {"accurate_check", accurate ? 0 : accurate_check},
        {"accurate_climb", !accurate && accurate_climb},
        {"check_rounds", accurate ? 0 : rounds_used},
        {"view_s", median(view_s)},
        {"basis_s", median(basis_s)},
        {"key_s", median(key_s)},
        {"key_check_s", median(check_s)},
        {"accurate_checked", checked.empty() ? 0 : checked.front()},
        {"fill_s", median(fill_s)},
        {"detail_s", median(detail_s)},
        {"plan_total_s", median(total_s)},
        {"render_512_s", median(render_s)},
        {"lights", rig.size()},
        {"key",
         {{"lon_deg", rig.front().direction.lon * 180.0 / std::numbers::pi},
          {"lat_deg", rig.front().direction.lat * 180.0 / std::numbers::pi}}}};
    nlohmann::json out = row;
    if (check) out["check"] = check_result;
    std::cout << out.dump() << std::endl;
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
