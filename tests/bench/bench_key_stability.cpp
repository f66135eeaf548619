// How far the key light moves when a resolution that should not matter changes
// (docs/stability.md, section 4): the noise floor under the agreement targets of
// docs/accuracy.md (angle <= 5 deg, SSIM >= 0.98 between the simplified and the accurate
// planner's renderings).
//
// For each shared volume, camera as docs/accuracy.md's (azimuth 30, elevation 20, view
// angle 30), each setting of
//   - the planner's view buffer (--view-sizes, default 112,120,128,136,144; the light
//     volumes at 128^3), and
//   - the scene's light-volume resolution (--light-volumes, default 96,112,144; the view
//     buffer at 128^2), and
//   - the camera moved sideways by half a pixel of the 128^2 buffer (right, up, both;
//     --no-pans leaves them out): the same light directions, other pixel positions,
// plans the key light twice, as `keylight plan --accurate` does (a light volume per
// candidate, coarse-to-fine from n = 4) and as `keylight plan` does (the simplified
// planner with its accurate check of 6 maxima and the climb, the check on the scene's light
// volumes), and reports for each key:
//   - its angle to the accurate planner's key in the reference setting (view 128^2, light
//     volume 128^3), and to the other planner's key in the same setting;
//   - the reference setting's accurate objective at the key, as a regret against the
//     reference key (1 - C_key(key) / C_key(reference key)): how much worse the reference
//     objective finds the moved key;
//   - SSIM (bench_support.h's, on the 512^2 rendering of the key light alone, with the
//     reference renderer: 128^3 light volumes, 60 deg cone) against the reference key's
//     rendering.
// One JSON line per (volume, setting) on stdout; a summary per volume on stderr.
//
//   build/tests/bench/keylight_bench_key_stability --threads 2 > key-stability.jsonl

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_phases.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace keylight;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

nlohmann::json lonLatJson(LonLat d) { return {{"lon_deg", d.lon * kDeg}, {"lat_deg", d.lat * kDeg}}; }
nlohmann::json termsJson(const KeyLightTerms& t) {
  return {{"key", t.key},
          {"local", t.local},
          {"shadow", t.shadow},
          {"aerial", t.aerial},
          {"shadow_pairs", t.shadow_pairs},
          {"aerial_pixels", t.aerial_pixels}};
}

// One planner setting: the view buffer's size and the scene's light-volume resolution.
struct Setting {
  std::string name;
  int view_size = 128;
  int light_volume = 128;
  glm::dvec2 pan_px{0.0};  // the camera moved sideways by this many pixels of the 128^2 buffer
};

// One shared volume as docs/accuracy.md sets it up (bench::sharedScene: its reference
// transfer function, the camera at azimuth 30, elevation 20, view angle 30, the scene's
// 128^3 light volumes), classified, with its extinction grid.
struct SharedScene {
  Scene scene;
  ClassifiedVolume classified;
  Camera camera;
  ExtinctionGrid grid128;
  LightingModel model(const ExtinctionGrid& grid) const {
    return LightingModel{&grid, scene.lighting.cone_aperture, scene.lighting.lookup_offset_cells};
  }
};
std::optional<SharedScene> loadSharedScene(const std::string& data_dir, const std::string& name) {
  SharedScene s;
  try {
    s.scene = bench::sharedScene(data_dir, name, 30.0, 20.0, 128);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return std::nullopt;
  }
  const Volume volume = readVolume(s.scene.volume_path);
  s.classified = classifyVolume(volume, s.scene.transfer_function);
  s.camera = sceneCamera(s.scene, volume);
  s.grid128 = buildExtinctionGrid(s.classified, s.scene.lighting.light_volume_resolution);
  return s;
}

// The key light alone at 512^2 with the reference renderer (the scene's light volumes and cone).
bench::Picture keyAlonePicture(const SharedScene& scene, LonLat key) {
  RayCastSettings rs = scene.scene.render;
  rs.width = rs.height = 512;
  return bench::pictureOf(renderFrame(scene.classified, scene.grid128, scene.camera, {Light{key, 1.0, LightRole::Key}},
                                      rs, scene.scene.lighting));
}

// --supersample M: is the key light's dependence on the pixel grid aliasing, which
// averaging the objective over sub-pixel phases removes? On the key grid n = 5 (every
// node, accurate objective, one light volume per direction shared by all the views), for
// the 128^2 buffer at 2 M^2 sub-pixel phases, P = {(a, b) / M : a, b < M} and Q = P +
// (1, 1) / (2 M): each phase's own argmax, and the argmax of the mean objective over P and
// over Q.
// If the means agree where the single phases scatter, supersampling the objective is the
// cure. Renders as in the main study (the key alone, reference camera).
int supersampleStudy(const std::string& data_dir, const std::vector<std::string>& names,
                     const KeyObjectiveOptions& options, int m, const std::string& sheet) {
  std::vector<bench::Picture> cells;  // per volume: 4 single phases, then the means over P and Q
  const SphericalGrid grid = keyLightGrid(5);
  std::vector<glm::dvec2> phases;  // P, then Q
  for (const double offset : {0.0, 0.5 / m})
    for (int b = 0; b < m; ++b)
      for (int a = 0; a < m; ++a) phases.push_back(glm::dvec2(a, b) / static_cast<double>(m) + offset);
  const int per_set = m * m;
  for (const auto& name : names) {
    const std::optional<SharedScene> loaded = loadSharedScene(data_dir, name);
    if (!loaded) return 1;
    const SharedScene& scene = *loaded;
    const ClassifiedVolume& cv = scene.classified;
    const Camera& camera = scene.camera;
    const LightingModel model = scene.model(scene.grid128);
    const EyeFrame frame = eyeFrame(camera);
    std::vector<ViewContext> views;
    for (const glm::dvec2& ph : phases)
      views.push_back(makeViewContext(cv, pannedCamera(camera, ph, 128),
                                      ViewContextSettings{128, 128, scene.scene.render.sample_step, 1.5}));
    // value[v][node]; the pole row is one direction: evaluated once.
    std::vector<std::vector<double>> value(views.size(), std::vector<double>(grid.size(), 0.0));
    std::vector<int> distinct;
    for (int i = 0; i < grid.size(); ++i)
      if (grid.latIndex(i) > 0 || grid.lonIndex(i) == 0) distinct.push_back(i);
    tbb::parallel_for(0, static_cast<int>(distinct.size()), [&](int k) {
      const int i = distinct[k];
      const glm::dvec3 l = grid.worldVector(i, frame);
      const LightVolume lv = buildLightVolume(*model.extinction, l, model.cone_aperture);
      for (std::size_t v = 0; v < views.size(); ++v) {
        const auto& samples = views[v].samples.samples;
        std::vector<float> ill(samples.size());
        for (std::size_t j = 0; j < samples.size(); ++j)
          ill[j] = lv.shadingIlluminanceAt(glm::dvec3(samples[j].position), model.lookup_offset_cells);
        value[v][i] = evaluateKeyLight(views[v], ill, l, options).key;
      }
    });
    for (int i = 0; i < grid.size(); ++i)
      if (grid.latIndex(i) == 0)
        for (auto& v : value) v[i] = v[grid.index(0, 0)];
    auto argmaxOf = [&](const std::vector<double>& v) {
      int best = 0;
      for (int i = 1; i < grid.size(); ++i)
        if (v[i] > v[best]) best = i;
      return grid.node(best);
    };
    auto meanOf = [&](const std::vector<std::vector<double>>& slices, int first) {
      std::vector<double> mean(grid.size(), 0.0);
      for (int v = first; v < first + per_set; ++v)
        for (int i = 0; i < grid.size(); ++i) mean[i] += slices[v][i] / per_set;
      return mean;
    };
    auto meanOver = [&](int first) { return meanOf(value, first); };
    std::vector<LonLat> single;
    for (const auto& v : value) single.push_back(argmaxOf(v));
    const LonLat mean_p = argmaxOf(meanOver(0)), mean_q = argmaxOf(meanOver(per_set));

    // The simplified planner on the same phases (section 5's evaluator with keylight plan's
    // basis, every node of the n = 5 grid), alone and followed by keylight plan's accurate
    // check (the 6 best local maxima re-ranked by the accurate objective, then its climb,
    // here on the accurate slice already at hand): for each phase alone, and on the
    // objectives averaged over P and over Q.
    const ExtinctionGrid basis_grid = buildExtinctionGrid(cv, plannerLightVolumeResolution(cv, camera, 128, 128));
    const LightingModel basis_model = scene.model(basis_grid);
    std::vector<std::vector<double>> simplified(views.size(), std::vector<double>(grid.size(), 0.0));
    for (std::size_t v = 0; v < views.size(); ++v) {
      const SimplifiedEvaluator evaluator(views[v], basisIlluminance(views[v], basis_model), options);
      tbb::parallel_for(0, static_cast<int>(distinct.size()),
                        [&](int k) { simplified[v][distinct[k]] = evaluator.evaluate(grid.node(distinct[k])).key; });
      for (int i = 0; i < grid.size(); ++i)
        if (grid.latIndex(i) == 0) simplified[v][i] = simplified[v][grid.index(0, 0)];
    }
    auto neighbours = [&](int i) {
      std::vector<int> out;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = grid.lonIndex(i) + di, b = grid.latIndex(i) + dj;
          if ((di || dj) && a >= 0 && b >= 0 && a < grid.lon_count && b < grid.lat_count)
            out.push_back(grid.index(a, b));
        }
      return out;
    };
    auto checked = [&](const std::vector<double>& simp, const std::vector<double>& acc) {
      std::vector<int> maxima;
      for (int i = 0; i < grid.size(); ++i) {
        bool is_max = true;
        for (const int nb : neighbours(i)) is_max = is_max && !(simp[nb] > simp[i]);
        if (is_max) maxima.push_back(i);
      }
      std::sort(maxima.begin(), maxima.end(),
                [&](int a, int b) { return simp[a] > simp[b] || (simp[a] == simp[b] && a < b); });
      if (maxima.size() > 6) maxima.resize(6);
      int best = maxima.front();
      for (const int m : maxima)
        if (acc[m] > acc[best]) best = m;
      for (int step = 0; step < 16; ++step) {
        int next = best;
        for (const int nb : neighbours(best))
          if (acc[nb] > acc[next]) next = nb;
        if (next == best) break;
        best = next;
      }
      return grid.node(best);
    };
    int single_within = 0, single_checked_within = 0;
    for (std::size_t v = 0; v < views.size(); ++v) {
      single_within += bench::angleDeg(argmaxOf(simplified[v]), single[v]) <= 5.0;
      single_checked_within += bench::angleDeg(checked(simplified[v], value[v]), single[v]) <= 5.0;
    }
    nlohmann::json averaged_agreement = nlohmann::json::array();
    auto picture = [&](LonLat d) { return keyAlonePicture(scene, d); };
    auto luma = [&](LonLat d) { return bench::luma8(picture(d)); };
    double spread = 0.0, min_ssim = 1.0;
    std::vector<std::vector<double>> single_luma;
    std::vector<bench::Picture> single_picture;
    for (const LonLat& d : single) {
      single_picture.push_back(picture(d));
      single_luma.push_back(bench::luma8(single_picture.back()));
    }
    for (std::size_t a = 0; a < single.size(); ++a)
      for (std::size_t b = a + 1; b < single.size(); ++b) {
        spread = std::max(spread, bench::angleDeg(single[a], single[b]));
        min_ssim = std::min(min_ssim, bench::ssim(single_luma[a], single_luma[b], 512, 512));
      }
    const double means_angle = bench::angleDeg(mean_p, mean_q);
    const bench::Picture picture_p = picture(mean_p), picture_q = picture(mean_q);
    const std::vector<double> luma_p = bench::luma8(picture_p);
    const double means_ssim = bench::ssim(luma_p, bench::luma8(picture_q), 512, 512);
    if (!sheet.empty()) {
      const bench::Box box = bench::foregroundBox(single_picture[0]);
      for (int v = 0; v < 4 && v < static_cast<int>(single_picture.size()); ++v)
        cells.push_back(bench::shrink(bench::crop(single_picture[v], box), 112, 4));
      cells.push_back(bench::shrink(bench::crop(picture_p, box), 112, 4));
      cells.push_back(bench::shrink(bench::crop(picture_q, box), 112, 4));
    }
    for (const int first : {0, per_set}) {
      const std::vector<double> acc = meanOf(value, first), simp = meanOf(simplified, first);
      const LonLat acc_key = argmaxOf(acc), alone = argmaxOf(simp), with_check = checked(simp, acc);
      const std::vector<double> acc_luma = first == 0 ? luma_p : luma(acc_key);
      double acc_max = acc[0];
      for (const double x : acc) acc_max = std::max(acc_max, x);
      auto at = [&](LonLat d) {
        for (int i = 0; i < grid.size(); ++i)
          if (grid.node(i).lon == d.lon && grid.node(i).lat == d.lat) return acc[i];
        return 0.0;
      };
      auto sideJson = [&](LonLat d) {
        return nlohmann::json{{"key", lonLatJson(d)},
                              {"angle_deg", bench::angleDeg(d, acc_key)},
                              {"regret", acc_max != 0.0 ? 1.0 - at(d) / acc_max : 0.0},
                              {"ssim", bench::ssim(luma(d), acc_luma, 512, 512)}};
      };
      averaged_agreement.push_back({{"set", first == 0 ? "P" : "Q"},
                                    {"accurate_key", lonLatJson(acc_key)},
                                    {"simplified_search", sideJson(alone)},
                                    {"simplified_with_check", sideJson(with_check)}});
    }
    nlohmann::json singles = nlohmann::json::array();
    for (std::size_t v = 0; v < single.size(); ++v)
      singles.push_back({{"phase_px", {phases[v].x, phases[v].y}}, {"key", lonLatJson(single[v])}});
    std::cout << nlohmann::json{{"volume", name},
                                {"grid_n", 5},
                                {"phases_per_set", per_set},
                                {"single_phase_keys", singles},
                                {"single_phases_largest_angle_deg", spread},
                                {"single_phases_lowest_ssim", min_ssim},
                                {"mean_over_p", lonLatJson(mean_p)},
                                {"mean_over_q", lonLatJson(mean_q)},
                                {"means_angle_deg", means_angle},
                                {"means_ssim", means_ssim},
                                {"single_phase_agreement_within_5deg",
                                 {{"search", single_within},
                                  {"with_check", single_checked_within},
                                  {"phases", views.size()}}},
                                {"averaged_agreement", averaged_agreement}}
                     .dump()
              << std::endl;
    std::fprintf(
        stderr,
        "%s: single phases up to %.1f deg apart (SSIM down to %.4f); mean over P (%.1f, %.1f), over Q (%.1f, %.1f): "
        "%.1f deg apart, SSIM %.4f\n",
        name.c_str(), spread, min_ssim, mean_p.lon * kDeg, mean_p.lat * kDeg, mean_q.lon * kDeg, mean_q.lat * kDeg,
        means_angle, means_ssim);
    for (const auto& a : averaged_agreement)
      std::fprintf(stderr,
                   "  averaged over %s: simplified search %.1f deg (SSIM %.4f), with the check %.1f deg (SSIM %.4f)\n",
                   a["set"].get<std::string>().c_str(), a["simplified_search"]["angle_deg"].get<double>(),
                   a["simplified_search"]["ssim"].get<double>(), a["simplified_with_check"]["angle_deg"].get<double>(),
                   a["simplified_with_check"]["ssim"].get<double>());
    std::fprintf(stderr, "  single phases within 5 deg: search %d, with the check %d, of %zu\n", single_within,
                 single_checked_within, views.size());
  }
  if (!sheet.empty()) bench::writeSheet(sheet, cells, static_cast<int>(names.size()), 6, 4);
  return 0;
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Keylight: the key light under changes of the view buffer and light-volume resolution"};
  std::string data_dir = bench::dataDir();
  std::vector<std::string> names = {"neghip",   "engine",        "cthead",  "boston_teapot",
                                    "aneurism", "chest_ct_lidc", "mrbrain", "mri_head_ch2"};
  std::vector<int> view_sizes = {112, 120, 128, 136, 144}, light_volumes = {96, 112, 144};
  int threads = 2;
  std::string aerial_guard;
  bool scale_lengths = false, pans = true;
  int supersample = 0;
  std::string sheet;
  app.add_option(
      "--sheet", sheet,
      "--supersample: a contact sheet PNG, one row per volume: the key light alone for the first four phases "
      "of P, then for the means over P and over Q");
  app.add_option("--supersample", supersample,
                 "instead: the accurate objective on the n = 5 grid, exhaustive, for 2 M^2 sub-pixel phases of the "
                 "128^2 buffer, alone and averaged over two sets of M^2 (section 4's remedy)");
  app.add_flag("--pans,!--no-pans", pans,
               "also the 128^2 buffer with the camera moved sideways by half a pixel (x, y, both)");
  app.add_flag("--scale-shadow-length", scale_lengths,
               "reading 4's 2 px minimum shadow length scaled with the view buffer (2 px at 128^2)");
  app.add_option("--data", data_dir, "shared data folder (KEYLIGHT_DATA_DIR, else ../shared/data)");
  app.add_option("--aerial-guard", aerial_guard,
                 "KeyObjectiveOptions::aerial_fisher_guard: on | off (default: the default)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--volumes", names)->delimiter(',');
  app.add_option("--view-sizes", view_sizes, "view-buffer sizes (light volumes at 128^3)")->delimiter(',');
  app.add_option("--light-volumes", light_volumes, "light-volume resolutions (view buffer 128^2)")->delimiter(',');
  app.add_option("--threads", threads);
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  std::vector<Setting> settings;
  for (const int v : view_sizes) settings.push_back({"view " + std::to_string(v), v, 128});
  for (const int r : light_volumes)
    if (r != 128) settings.push_back({"light volume " + std::to_string(r), 128, r});
  if (pans)
    for (const glm::dvec2 pan : {glm::dvec2(0.5, 0.0), glm::dvec2(0.0, 0.5), glm::dvec2(0.5, 0.5)}) {
      char label[32];
      std::snprintf(label, sizeof label, "pan %.1f, %.1f px", pan.x, pan.y);
      settings.push_back({label, 128, 128, pan});
    }
  KeyObjectiveOptions base_options = KeyObjectiveOptions::defaults();
  if (!aerial_guard.empty()) base_options.aerial_fisher_guard = aerial_guard == "on";
  const KeyObjectiveOptions& options = base_options;

  if (supersample > 0) return supersampleStudy(data_dir, names, options, supersample, sheet);

  for (const auto& name : names) {
    const std::optional<SharedScene> loaded = loadSharedScene(data_dir, name);
    if (!loaded) return 1;
    const SharedScene& scene = *loaded;
    const ClassifiedVolume& cv = scene.classified;
    const Camera& camera = scene.camera;
    const ExtinctionGrid& grid128 = scene.grid128;
    const LightingModel model128 = scene.model(grid128);
    const ViewContext view128 =
        makeViewContext(cv, camera, ViewContextSettings{128, 128, scene.scene.render.sample_step, 1.5});

    // Both planners' keys in one setting (through planView, `keylight plan`'s defaults but
    // the setting's view size and light volumes), and that setting's accurate terms at its
    // own accurate key and at `other` (the reference key): which term made it move.
    KeyLightTerms at_own, at_other;
    auto planKeys = [&](const Setting& s, LonLat* accurate_key, LonLat* simplified_key, const LonLat* other) {
      Scene setting_scene = scene.scene;
      setting_scene.lighting.light_volume_resolution = s.light_volume;
      PlannerScene planner(setting_scene, cv);
      if (s.light_volume == 128) planner.shareExtinction(128, grid128);
      const LightingModel scene_model = scene.model(planner.extinction(s.light_volume));
      const Camera moved = pannedCamera(camera, s.pan_px, 128);
      const bool reference_view = s.view_size == 128 && s.pan_px == glm::dvec2(0.0);
      const ViewContext view =
          reference_view
              ? view128
              : makeViewContext(cv, moved,
                                ViewContextSettings{s.view_size, s.view_size, scene.scene.render.sample_step, 1.5});
      KeyObjectiveOptions options = base_options;
      if (scale_lengths) options.min_shadow_length_px *= s.view_size / 128.0;
      PlanSettings settings = PlanSettings::defaults();
      settings.view_size = s.view_size, settings.objective = options, settings.accessories = false;
      PlanSettings accurate_settings = settings;
      accurate_settings.mode = SearchMode::Accurate;
      *accurate_key = planView(planner, moved, accurate_settings).key.direction;
      auto termsAt = [&](LonLat d) {
        const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(d));
        return evaluateKeyLight(view, accurateIlluminance(view, scene_model, l), l, options);
      };
      at_own = termsAt(*accurate_key);
      at_other = other ? termsAt(*other) : at_own;
      *simplified_key = planView(planner, moved, settings).key.direction;
    };
    // The reference setting's accurate objective and the reference renderer.
    auto referenceKey = [&](LonLat d) {
      const glm::dvec3 l = worldFromEye(view128.frame, eyeVectorFromLonLat(d));
      return evaluateKeyLight(view128, accurateIlluminance(view128, model128, l), l, options).key;
    };
    auto luma = [&](LonLat d) { return bench::luma8(keyAlonePicture(scene, d)); };
    auto angle = [](LonLat a, LonLat b) { return bench::angleDeg(a, b); };

    LonLat ref_accurate, ref_simplified;
    planKeys({"view 128", 128, 128}, &ref_accurate, &ref_simplified, nullptr);
    const KeyLightTerms ref_terms = at_own;
    const double ref_value = referenceKey(ref_accurate);
    const std::vector<double> ref_luma = luma(ref_accurate);
    double max_angle_accurate = 0.0, max_angle_simplified = 0.0, min_ssim_accurate = 1.0;
    for (const Setting& s : settings) {
      LonLat acc, simp;
      if (s.view_size == 128 && s.light_volume == 128 && s.pan_px == glm::dvec2(0.0))
        acc = ref_accurate, simp = ref_simplified, at_own = at_other = ref_terms;
      else
        planKeys(s, &acc, &simp, &ref_accurate);
      auto side = [&](LonLat key) {
        const double value = referenceKey(key);
        return nlohmann::json{{"key", lonLatJson(key)},
                              {"angle_to_reference_deg", angle(key, ref_accurate)},
                              {"reference_regret", ref_value != 0.0 ? 1.0 - value / ref_value : 0.0},
                              {"ssim_to_reference", bench::ssim(luma(key), ref_luma, 512, 512)}};
      };
      const nlohmann::json a = side(acc), b = side(simp);
      max_angle_accurate = std::max(max_angle_accurate, a["angle_to_reference_deg"].get<double>());
      max_angle_simplified = std::max(max_angle_simplified, b["angle_to_reference_deg"].get<double>());
      min_ssim_accurate = std::min(min_ssim_accurate, a["ssim_to_reference"].get<double>());
      const nlohmann::json row = {{"volume", name},
                                  {"setting", s.name},
                                  {"view_size", s.view_size},
                                  {"light_volume", s.light_volume},
                                  {"pan_px", {s.pan_px.x, s.pan_px.y}},
                                  {"accurate", a},
                                  {"simplified", b},
                                  {"simplified_to_accurate_deg", angle(simp, acc)},
                                  {"terms_at_own_key", termsJson(at_own)},
                                  {"terms_at_reference_key", termsJson(at_other)},
                                  {"reference", {{"accurate_key", lonLatJson(ref_accurate)}, {"C_key", ref_value}}},
                                  {"aerial_fisher_guard", options.aerial_fisher_guard},
                                  {"scaled_shadow_length", scale_lengths}};
      std::cout << row.dump() << std::endl;
      std::fprintf(
          stderr,
          "%s %-16s accurate (%6.1f, %5.1f) %5.1f deg, regret %5.2f %%, SSIM %.4f | simplified %5.1f deg from it"
          " | here: own key %.3f (%.2f, %.2f, %.2f; %d pairs), reference key %.3f (%.2f, %.2f, %.2f; %d pairs)\n",
          name.c_str(), s.name.c_str(), acc.lon * kDeg, acc.lat * kDeg, a["angle_to_reference_deg"].get<double>(),
          100.0 * a["reference_regret"].get<double>(), a["ssim_to_reference"].get<double>(), angle(simp, acc),
          at_own.key, at_own.local, at_own.shadow, at_own.aerial, at_own.shadow_pairs, at_other.key, at_other.local,
          at_other.shadow, at_other.aerial, at_other.shadow_pairs);
    }
    std::fprintf(stderr, "%s: accurate key moves up to %.1f deg (SSIM down to %.4f); simplified up to %.1f deg\n",
                 name.c_str(), max_angle_accurate, min_ssim_accurate, max_angle_simplified);
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
