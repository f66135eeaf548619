// Planner accuracy benchmark (docs/accuracy.md): for each shared volume,
//  1. the simplified planner (section 5) against the accurate one (a light volume per
//     candidate): angle between the two key lights, regret of the simplified key under the
//     accurate objective, mean absolute difference and SSIM of the two final rigs rendered
//     at 512^2 (and the SSIM of the two key lights alone, which tells the key's share of
//     the difference from the accessories'), and the time of each side (key, fill,
//     detail, total; the paper's Table 1);
//  2. baselines (headlight, lightkit, four, butterfly) against the planned rigs, with two
//     proxies that do not use the objective (docs/objectives.md, "Objective-free proxies"): relief and detail lost
//     in shadow, and the key objective's terms at each rig's key direction;
//  3. one JSON line per volume (stdout and --json), full-size renders and contact sheets.
//
// Full-size renders in --out: NAME_{headlight,lightkit,four,butterfly,planned_simplified,
// planned_accurate,unshaded,difference_x4}.png, NAME_slice_{simplified,accurate}.json (C_key
// and every term per grid node; the rigs are in the JSON line). Contact sheets (no
// text), every picture of a volume cropped to the same
// square around the foreground, grey gaps (6 px; 4 px in the overall sheet):
//  baselines_NAME.png  headlight | lightkit | four | butterfly | planned (simplified)
//  accuracy_NAME.png   simplified rig | accurate rig | |difference| x 4 (sRGB)
//  baselines_all.png   one row per volume (in --volumes order), the five columns above
// (cells --sheet-cell, default 200, and --overall-cell, default 72 pixels; channels rounded
// to multiples of --sheet-step 4 and --overall-step 6 so that every sheet stays < 150 KB).
//
// SSIM is Wang et al. 2004 on Y = 0.2126 R + 0.7152 G + 0.0722 B of the 8-bit sRGB images,
// 11x11 Gaussian window (sigma 1.5), C1 = (0.01 * 255)^2, C2 = (0.03 * 255)^2, over the
// positions where the window lies inside the image ("valid"), averaged. The program checks
// it at start: SSIM(img, img) = 1 and SSIM falls for added noise.

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_phases.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/image_io.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace keylight;
using Clock = std::chrono::steady_clock;

using namespace keylight::bench;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// ---------------------------------------------------------------------------------------
// Proxies (docs/objectives.md, "Objective-free proxies"), on a rendered frame and the same view
// rendered unshadowed and unshaded (Ill = 1, ratio = 1 everywhere):
//  relief = mean |central-difference gradient| of the 8-bit sRGB luminance (0-255) over
//    foreground pixels (opacity > 0.5) whose four neighbours are foreground too and whose
//    normal faces the viewer, |n . v| >= 0.3 (v = the eye frame's back vector);
//  relief_relative = the same gradient sum over the sum of those pixels' luminance (a
//    Weber-like contrast that does not fall only because an image is darker);
//  dark_share = share of foreground pixels whose linear luminance is below 10 % of the
//    unshadowed, unshaded rendering's at that pixel (detail lost in shadow);
//  dark_low_ratio, dark_low_ill = of those dark pixels, the shares whose composited
//    diffuse ratio (attached shadow: the surface faces away from the key and the detail
//    lights) or Ill (cast shadow and occlusion: what fill lights change) is below 0.1.
nlohmann::json proxies(const RenderResult& r, const RenderResult& full, const Camera& camera) {
  const int W = r.width, H = r.height;
  const glm::dvec3 v = eyeFrame(camera).back;
  const std::vector<double> y8 = luma8(pictureOf(r));
  auto fg = [&](int x, int y) { return x >= 0 && y >= 0 && x < W && y < H && r.opacity[y * W + x] > 0.5f; };
  auto linY = [](const glm::vec4& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; };
  double grad_sum = 0.0, luma_sum = 0.0, relief_luma = 0.0;
  long relief_n = 0, fg_n = 0, dark_n = 0, black_reference = 0, dark_low_ratio = 0, dark_low_ill = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (!fg(x, y)) continue;
      const std::size_t p = static_cast<std::size_t>(y) * W + x;
      ++fg_n;
      luma_sum += y8[p];
      const double ref = linY(full.rgba[p]);
      if (ref <= 0.0)
        ++black_reference;
      else if (linY(r.rgba[p]) < 0.1 * ref) {
        ++dark_n;
        dark_low_ratio += r.ratio[p] < 0.1f;
        dark_low_ill += r.illuminance[p] < 0.1f;
      }
      const glm::dvec3 n(r.normal[p]);
      if (glm::dot(n, n) <= 0.0) continue;
      if (std::abs(glm::dot(glm::normalize(n), v)) < 0.3) continue;
      if (!fg(x - 1, y) || !fg(x + 1, y) || !fg(x, y - 1) || !fg(x, y + 1)) continue;
      const double gx = 0.5 * (y8[p + 1] - y8[p - 1]), gy = 0.5 * (y8[p + W] - y8[p - W]);
      grad_sum += std::hypot(gx, gy);
      relief_luma += y8[p];
      ++relief_n;
    }
  return {{"relief", relief_n ? grad_sum / relief_n : 0.0},
          {"relief_relative", relief_luma > 0.0 ? grad_sum / relief_luma : 0.0},
          {"dark_share", fg_n ? double(dark_n) / fg_n : 0.0},
          {"dark_low_ratio", dark_n ? double(dark_low_ratio) / dark_n : 0.0},
          {"dark_low_ill", dark_n ? double(dark_low_ill) / dark_n : 0.0},
          {"mean_luma8", fg_n ? luma_sum / fg_n : 0.0},
          {"foreground_pixels", fg_n},
          {"relief_pixels", relief_n},
          {"black_reference_pixels", black_reference}};
}

nlohmann::json termsJson(const KeyLightTerms& t) {
  return {{"local", t.local},
          {"shadow", t.shadow},
          {"aerial", t.aerial},
          {"key", t.key},
          {"shadow_pairs", t.shadow_pairs},
          {"aerial_pixels", t.aerial_pixels}};
}

nlohmann::json lonLatJson(LonLat d) { return {{"lon_deg", d.lon * kDeg}, {"lat_deg", d.lat * kDeg}}; }

int nearestNode(const SphericalGrid& grid, LonLat d) {
  int best = 0;
  double best_angle = 1e9;
  for (int i = 0; i < grid.size(); ++i) {
    const double a = angleDeg(grid.node(i), d);
    if (a < best_angle - 1e-12) best_angle = a, best = i;
  }
  return best;
}

nlohmann::json rigJson(const Light& key, const AccessoryResult& acc) {
  nlohmann::json fills = nlohmann::json::array(), details = nlohmann::json::array();
  for (const auto& f : acc.fills)
    fills.push_back({{"dir", lonLatJson(f.light.direction)},
                     {"intensity", f.light.intensity},
                     {"S", f.terms.strength},
                     {"P", f.terms.perceptibility},
                     {"C", f.terms.value}});
  for (const auto& d : acc.details)
    details.push_back({{"dir", lonLatJson(d.light.direction)},
                       {"intensity", d.light.intensity},
                       {"S", d.terms.strength},
                       {"P", d.terms.perceptibility},
                       {"C", d.terms.value}});
  const auto& rj = acc.fill_rejected;
  nlohmann::json rejected = nullptr;
  if (rj.terms.value >= 0.0)
    rejected = {{"dir", lonLatJson(rj.light.direction)},
                {"intensity", rj.light.intensity},
                {"S", rj.terms.strength},
                {"P", rj.terms.perceptibility},
                {"C", rj.terms.value}};
  return {{"key", lonLatJson(key.direction)},
          {"fills", fills},
          {"details", details},
          {"fill_without",
           {{"S", acc.fill_without.strength}, {"P", acc.fill_without.perceptibility}, {"C", acc.fill_without.value}}},
          {"fill_stop", accessoryStopName(acc.fill_stop)},
          {"fill_rejected", rejected}};
}

// The contact sheets, from the full-size renders in `out` (see the header comment). Every
// picture of a volume is cropped to the same square: the foreground of its unshadowed,
// unshaded render (NAME_unshaded.png) with a 4 % margin.
void makeSheets(const fs::path& out, const std::vector<std::string>& names, int cell, int overall_cell, int step,
                int overall_step) {
  const std::vector<std::string> columns = {"headlight", "lightkit", "four", "butterfly", "planned_simplified"};
  std::vector<Picture> overall;
  for (const auto& name : names) {
    const Box box = foregroundBox(readPicture(out / (name + "_unshaded.png")));
    std::vector<Picture> sheet;
    for (const auto& c : columns) {
      const Picture p = crop(readPicture(out / (name + "_" + c + ".png")), box);
      sheet.push_back(shrink(p, cell, step));
      overall.push_back(shrink(p, overall_cell, overall_step));
    }
    writeSheet(out / ("baselines_" + name + ".png"), sheet, 1, 5, 6);
    std::vector<Picture> accuracy;
    for (const char* c : {"_planned_simplified.png", "_planned_accurate.png", "_difference_x4.png"})
      accuracy.push_back(shrink(crop(readPicture(out / (name + c)), box), cell, step));
    writeSheet(out / ("accuracy_" + name + ".png"), accuracy, 1, 3, 6);
  }
  if (!overall.empty()) writeSheet(out / "baselines_all.png", overall, static_cast<int>(names.size()), 5, 4);
}

// A key-light slice with every term per node, for inspection (bench output only).
void writeSliceJson(const fs::path& file, const KeySlice& slice) {
  const SphericalGrid& g = slice.grid;
  std::vector<double> local, shadow, aerial;
  std::vector<int> pairs;
  for (const auto& t : slice.terms)
    local.push_back(t.local), shadow.push_back(t.shadow), aerial.push_back(t.aerial), pairs.push_back(t.shadow_pairs);
  const nlohmann::json j = {{"layout", "value[lat_index * lon_count + lon_index]"},
                            {"lon_count", g.lon_count},
                            {"lat_count", g.lat_count},
                            {"lon_min_deg", g.lon_min * kDeg},
                            {"lat_min_deg", g.lat_min * kDeg},
                            {"step_deg", g.step * kDeg},
                            {"best", slice.best},
                            {"key", slice.value},
                            {"local", local},
                            {"shadow", shadow},
                            {"aerial", aerial},
                            {"shadow_pairs", pairs}};
  std::ofstream(file) << j.dump() << "\n";
}

struct Plan {
  KeySlice slice;
  Light key;
  AccessoryResult accessories;
  std::vector<Light> rig;
  double basis_s = 0.0, key_s = 0.0;
  double total() const { return basis_s + key_s + accessories.fill_seconds + accessories.detail_seconds; }
};

// --accurate-cache: the accurate side (its slice with every term, its accessories, its
// times) of one volume and setting, so that a second run with another simplified setting
// (e.g. --basis) does not repeat the minutes of accurate search. `tag` names everything
// the accurate side depends on; a file with another tag is recomputed.
nlohmann::json stepsJson(const std::vector<AccessoryStep>& steps) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& s : steps)
    a.push_back({{"lon", s.light.direction.lon},
                 {"lat", s.light.direction.lat},
                 {"intensity", s.light.intensity},
                 {"role", lightRoleName(s.light.role)},
                 {"S", s.terms.strength},
                 {"P", s.terms.perceptibility},
                 {"C", s.terms.value}});
  return a;
}
std::vector<AccessoryStep> stepsFromJson(const nlohmann::json& a) {
  std::vector<AccessoryStep> steps;
  for (const auto& s : a)
    steps.push_back({Light{{s["lon"].get<double>(), s["lat"].get<double>()},
                           s["intensity"].get<double>(),
                           lightRoleFromName(s["role"].get<std::string>())},
                     {s["S"].get<double>(), s["P"].get<double>(), s["C"].get<double>()}});
  return steps;
}
nlohmann::json termsJson(const AccessoryTerms& t) { return {t.strength, t.perceptibility, t.value}; }
AccessoryTerms termsFromJson(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

void writeAccurateCache(const fs::path& file, const std::string& tag, const Plan& p) {
  nlohmann::json terms = nlohmann::json::array();
  for (const auto& t : p.slice.terms)
    terms.push_back({t.local, t.shadow, t.aerial, t.key, t.shadow_pairs, t.aerial_pixels});
  const AccessoryResult& a = p.accessories;
  const nlohmann::json j = {
      {"tag", tag},
      {"best", p.slice.best},
      {"value", p.slice.value},
      {"terms", terms},
      {"evaluations", p.slice.evaluations},
      {"key_s", p.key_s},
      {"fills", stepsJson(a.fills)},
      {"details", stepsJson(a.details)},
      {"fill_without", termsJson(a.fill_without)},
      {"detail_without", termsJson(a.detail_without)},
      {"fill_stop", static_cast<int>(a.fill_stop)},
      {"fill_rejected", stepsJson(a.fill_rejected.terms.value >= 0.0 ? std::vector<AccessoryStep>{a.fill_rejected}
                                                                     : std::vector<AccessoryStep>{})},
      {"fill_seconds", a.fill_seconds},
      {"detail_seconds", a.detail_seconds}};
  fs::create_directories(file.parent_path());
  const fs::path tmp = file.string() + ".part";
  std::ofstream(tmp) << j.dump() << "\n";
  fs::rename(tmp, file);
}

bool readAccurateCache(const fs::path& file, const std::string& tag, const SphericalGrid& grid, Plan* p) {
  std::ifstream in(file);
  if (!in) return false;
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception&) {
    return false;
  }
  if (j.value("tag", std::string()) != tag || j["value"].size() != static_cast<std::size_t>(grid.size())) return false;
  p->slice.grid = grid;
  p->slice.value = j["value"].get<std::vector<float>>();
  p->slice.best = j["best"];
  p->slice.evaluations = j["evaluations"];
  p->slice.evaluated.assign(grid.size(), 1);
  for (const auto& t : j["terms"])
    p->slice.terms.push_back({t[0].get<double>(), t[1].get<double>(), t[2].get<double>(), t[3].get<double>(),
                              t[4].get<int>(), t[5].get<int>()});
  p->key_s = j["key_s"];
  p->key = Light{grid.node(p->slice.best), 1.0, LightRole::Key};
  AccessoryResult& a = p->accessories;
  a.fills = stepsFromJson(j["fills"]);
  a.details = stepsFromJson(j["details"]);
  a.fill_without = termsFromJson(j["fill_without"]);
  a.detail_without = termsFromJson(j["detail_without"]);
  a.fill_stop = static_cast<AccessoryStop>(j["fill_stop"].get<int>());
  const auto rejected = stepsFromJson(j["fill_rejected"]);
  if (!rejected.empty()) a.fill_rejected = rejected[0];
  a.fill_seconds = j["fill_seconds"], a.detail_seconds = j["detail_seconds"];
  return true;
}

nlohmann::json timesJson(const Plan& p) {
  return {{"basis", p.basis_s},
          {"key", p.key_s},
          {"fill", p.accessories.fill_seconds},
          {"detail", p.accessories.detail_seconds},
          {"total", p.total()}};
}

}  // namespace

int run(int argc, char** argv) {
  CLI::App app{"Planner accuracy: simplified vs accurate planner, and baseline rigs with objective-free proxies"};
  std::string data_dir = dataDir();
  std::vector<std::string> names = {"neghip",   "engine",        "cthead",  "boston_teapot",
                                    "aneurism", "chest_ct_lidc", "mrbrain", "mri_head_ch2"};
  int key_n = PlanSettings::defaults().key_n, accessory_n = PlanSettings::defaults().accessory_n, accurate_key_n = -1,
      accurate_accessory_n = -1, threads = 0;
  int view_size = 128, render_size = 512;
  std::string out_dir = "bench-out/planner", json_file, code_version;
  int sheet_cell = 200, overall_cell = 72, sheet_step = 4, overall_step = 6;  // PNGs < 150 KB
  bool sheets_only = false;
  // Readings of the shadow term (key_objective.h), to compare old and new: the defaults
  // unless given.
  KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  std::string caster_search, shadow_amount, fisher_guard;
  std::string basis_layout = basisLayoutName(PlanSettings::defaults().basis_layout);
  double basis_aperture_deg = PlanSettings::defaults().basis_aperture * 180.0 / std::numbers::pi;
  int simplified_light_volume = 0;           // 0: from the scene, as keylight plan (plannerLightVolumeResolution)
  bool check_at_planner_resolution = false;  // the accurate check on the simplified side's light volumes
  int accurate_check = PlanSettings::defaults().accurate_check;  // as `keylight plan`
  bool accurate_climb = PlanSettings::defaults().accurate_climb;
  int check_rounds =
      kDefaultCheckCorrectionRounds;  // as keylight plan on the whole slice (this side searches every node)
  std::string accurate_cache;
  int phases = 1;                   // both sides plan the key on the mean objective over phases^2 sub-pixel offsets
  int accurate_coarse_n = 0;        // 0: the accurate side searches every node
  std::string fill_scope = "view";  // Eq. 13's sum (accessory_lights.h), both sides
  const std::map<std::string, CasterSearch> caster_names = {{"volume", CasterSearch::VolumeMarch},
                                                            {"depth", CasterSearch::DepthBuffer}};
  const std::map<std::string, ShadowAmount> amount_names = {{"none", ShadowAmount::None},
                                                            {"pairs", ShadowAmount::PairCount},
                                                            {"effective", ShadowAmount::EffectivePairCount}};
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volumes", names, "volume names (comma-separated)")->delimiter(',');
  app.add_option("--key-n", key_n, "key grid step pi/2^n (both sides unless --accurate-key-n)")
      ->check(CLI::Range(1, 9));
  app.add_option("--accessory-n", accessory_n, "accessory grid step pi/2^n")->check(CLI::Range(1, 8));
  app.add_option("--accurate-key-n", accurate_key_n, "key grid of the accurate side (default --key-n)")
      ->check(CLI::Range(1, 9));
  app.add_option("--accurate-accessory-n", accurate_accessory_n,
                 "accessory grid of the accurate side (default --accessory-n)")
      ->check(CLI::Range(1, 8));
  app.add_option("--basis", basis_layout, "simplified side's basis layout (global_effects.h)")
      ->check(CLI::IsMember({"paper-mean", "two-rings"}));
  app.add_option("--basis-aperture", basis_aperture_deg,
                 "simplified side's basis cone aperture, deg (global_effects.h)")
      ->check(CLI::Range(1.0, 150.0));
  app.add_option("--accurate-check", accurate_check,
                 "simplified side: re-rank its best K maxima by the accurate objective (key_search.h; 0: off)")
      ->check(CLI::Range(0, 64));
  app.add_option("--check-rounds", check_rounds,
                 "simplified side: corrected rounds after the check (key_search.h; keylight plan --check-rounds)")
      ->check(CLI::Range(0, 16));
  app.add_flag("--accurate-climb,!--no-accurate-climb", accurate_climb,
               "simplified side: then climb the accurate objective (key_search.h; default on)");
  app.add_option("--view", view_size, "planner view size (pixels, square)");
  app.add_option("--light-volume", simplified_light_volume,
                 "simplified side's light-volume resolution (0: from the scene, at most 64, as keylight plan; the "
                 "accurate side and the renders keep 128)");
  app.add_flag("--check-at-planner-resolution", check_at_planner_resolution,
               "the accurate check on the simplified side's light volumes instead of the accurate side's 128 "
               "(docs/speed-accuracy.md)");
  app.add_option("--render", render_size, "render size (pixels, square)");
  app.add_option("--threads", threads, "worker threads (0: all cores)");
  app.add_option("--out", out_dir, "output folder (renders, slices, sheets)");
  app.add_option("--phases", phases,
                 "both planners plan the key on the objective averaged over M x M sub-pixel camera offsets "
                 "(keylight plan --phases; view_phases.h)")
      ->check(CLI::Range(1, 8));
  double check_separation_deg = 0.0;
  app.add_option(
      "--check-separation", check_separation_deg,
      "simplified side: the checked maxima at least this far apart, deg (KeySearchSettings::check_separation)");
  app.add_option("--fill-scope", fill_scope,
                 "both sides: P_fill (Eq. 13) over every visible sample (view) or over Eq. 12's scope (shadowed)")
      ->check(CLI::IsMember({"view", "shadowed"}));
  app.add_option(
         "--accurate-coarse-n", accurate_coarse_n,
         "the accurate side's key search coarse-to-fine from pi/2^n, as keylight plan --accurate (0: every node)")
      ->check(CLI::Range(0, 8));
  app.add_option("--accurate-cache", accurate_cache,
                 "folder of cached accurate sides (one JSON per volume and setting; computed when missing)");
  app.add_option("--code-version", code_version, "free text stored in every line (e.g. the git commit)");
  app.add_option("--json", json_file, "JSON lines file (default OUT/planner-accuracy.json)");
  app.add_option("--sheet-cell", sheet_cell, "cell size of the per-volume contact sheets (pixels)");
  app.add_option("--overall-cell", overall_cell, "cell size of the overall sheet (pixels)");
  app.add_option("--sheet-step", sheet_step, "round sheet pixels to multiples of this (1: exact)");
  app.add_option("--overall-step", overall_step, "the same for the overall sheet");
  app.add_flag("--sheets-only", sheets_only, "only rebuild the sheets from the renders already in --out");
  app.add_option("--caster-search", caster_search,
                 "accurate evaluator's caster rule: volume | depth (default: defaults())")
      ->check(CLI::IsMember({"volume", "depth"}));
  app.add_option("--shadow-amount", shadow_amount, "shadow-amount factor F: none (gate) | pairs | effective")
      ->check(CLI::IsMember({"none", "pairs", "effective"}));
  app.add_option("--shadow-n0", options.shadow_amount_n0_per_sqrt_px, "F's n0 per sqrt(foreground pixels)");
  app.add_option("--fisher-guard", fisher_guard, "Fisher lower bound on |corr|: on | off")
      ->check(CLI::IsMember({"on", "off"}));
  CLI11_PARSE(app, argc, argv);
  if (!caster_search.empty()) options.caster_search = caster_names.at(caster_search);
  if (!shadow_amount.empty()) options.shadow_amount = amount_names.at(shadow_amount);
  if (!fisher_guard.empty()) options.fisher_guard = fisher_guard == "on";
  std::string options_caster, options_amount;
  for (const auto& [k, v] : caster_names)
    if (v == options.caster_search) options_caster = k;
  for (const auto& [k, v] : amount_names)
    if (v == options.shadow_amount) options_amount = k;
  const nlohmann::json shadow_reading = {{"caster_search", options_caster},
                                         {"shadow_amount", options_amount},
                                         {"shadow_n0_per_sqrt_px", options.shadow_amount_n0_per_sqrt_px},
                                         {"fisher_guard", options.fisher_guard}};
  if (sheets_only) {
    makeSheets(fs::path(out_dir), names, sheet_cell, overall_cell, sheet_step, overall_step);
    return 0;
  }
  if (accurate_key_n < 0) accurate_key_n = key_n;
  if (accurate_accessory_n < 0) accurate_accessory_n = accessory_n;
  std::optional<tbb::global_control> limit;
  if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
  fs::create_directories(out_dir);
  const fs::path out(out_dir);
  if (json_file.empty()) json_file = (out / "planner-accuracy.json").string();
  if (fs::path(json_file).has_parent_path()) fs::create_directories(fs::path(json_file).parent_path());
  std::ofstream json_out(json_file);
  if (!json_out) {
    std::cerr << json_file << ": cannot write\n";
    return 1;
  }

  const nlohmann::json ssim_check = checkSsim();
  std::fprintf(stderr, "ssim check: identical %.6f, noise sigma 5: %.4f, sigma 20: %.4f\n",
               ssim_check["identical"].get<double>(), ssim_check["noise_sigma5"].get<double>(),
               ssim_check["noise_sigma20"].get<double>());

  const std::vector<std::string> presets = {"headlight", "lightkit", "four", "butterfly"};

  for (const auto& name : names) {
    const auto t0 = Clock::now();
    const Scene scene = sharedScene(data_dir, name, 30.0, 20.0, 128);
    const Volume volume = readVolume(scene.volume_path);
    const ClassifiedVolume cv = classifyVolume(volume, scene.transfer_function);
    const ExtinctionGrid extinction = buildExtinctionGrid(cv, scene.lighting.light_volume_resolution);
    const Camera camera = sceneCamera(scene, volume);
    PlannerScene planner(scene, cv);
    planner.shareExtinction(scene.lighting.light_volume_resolution, extinction);
    const auto t1 = Clock::now();
    // The accurate objective's views and lighting model, for scoring both sides' keys.
    const std::vector<ViewContext> views =
        makePhaseViews(cv, camera, ViewContextSettings{view_size, view_size, scene.render.sample_step, 1.5}, phases);
    const ViewContext& view = views[0];  // the camera's own; the accessories and renders use it
    const LightingModel model{&extinction, scene.lighting.cone_aperture, scene.lighting.lookup_offset_cells,
                              basis_aperture_deg * std::numbers::pi / 180.0};
    AccessoryOptions accessory_options;
    accessory_options.fill_perceptibility_scope = fillPerceptibilityScopeFromName(fill_scope);
    const auto t2 = Clock::now();
    std::fprintf(stderr, "%s: prepared in %.1f s, view context %.1f s, %zu samples\n", name.c_str(), seconds(t0, t1),
                 seconds(t1, t2), view.samples.samples.size());

    auto toWorld = [&](LonLat d) { return worldFromEye(view.frame, eyeVectorFromLonLat(d)); };
    auto finishRig = [](Plan& p) {
      p.rig = {p.key};
      for (const auto& f : p.accessories.fills) p.rig.push_back(f.light);
      for (const auto& d : p.accessories.details) p.rig.push_back(d.light);
    };

    // Simplified planner (section 5), searching every node, with `keylight plan`'s check.
    PlanSettings simp_settings = PlanSettings::defaults();
    simp_settings.key_n = key_n, simp_settings.accessory_n = accessory_n, simp_settings.coarse_n = 0;
    simp_settings.basis_layout = basisLayoutFromName(basis_layout);
    simp_settings.basis_aperture = basis_aperture_deg * std::numbers::pi / 180.0;
    simp_settings.accurate_check = accurate_check, simp_settings.accurate_climb = accurate_climb;
    simp_settings.check_rounds = check_rounds;
    simp_settings.check_separation = check_separation_deg * std::numbers::pi / 180.0;
    simp_settings.check_on_basis_grid = check_at_planner_resolution;
    simp_settings.light_volume = simplified_light_volume;
    simp_settings.view_size = view_size, simp_settings.phases = phases;
    simp_settings.objective = options, simp_settings.accessory_options = accessory_options;
    const int simp_resolution = planLightVolumeResolution(planner, camera, simp_settings);
    Plan simp;
    {
      planner.extinction(simp_resolution);  // outside the plan time
      const ViewPlan v = planView(planner, camera, simp_settings);
      simp.slice = v.slice, simp.key = v.key, simp.accessories = v.accessories;
      simp.basis_s = v.basis_seconds, simp.key_s = v.search_seconds;
      finishRig(simp);
    }
    std::fprintf(stderr, "%s: simplified plan %.2f s (key at %.1f, %.1f; %zu fills, %zu details)\n", name.c_str(),
                 simp.total(), simp.key.direction.lon * kDeg, simp.key.direction.lat * kDeg,
                 simp.accessories.fills.size(), simp.accessories.details.size());

    // Accurate planner: a light volume per candidate.
    PlanSettings acc_settings = PlanSettings::defaults();
    acc_settings.mode = SearchMode::Accurate;
    acc_settings.key_n = accurate_key_n, acc_settings.accessory_n = accurate_accessory_n;
    acc_settings.coarse_n = accurate_coarse_n;
    acc_settings.view_size = view_size, acc_settings.phases = phases;
    acc_settings.objective = options, acc_settings.accessory_options = accessory_options;
    Plan acc;
    // Everything the accurate side depends on besides the code.
    const std::string acc_tag =
        name + " acc_key_n " + std::to_string(accurate_key_n) + " acc_accessory_n " +
        std::to_string(accurate_accessory_n) + " view " + std::to_string(view_size) + " reading " +
        shadow_reading.dump() + " revision " + std::to_string(kKeyObjectiveRevision) +
        (phases > 1 ? " phases " + std::to_string(phases) : std::string()) +
        (accurate_coarse_n > 0 ? " coarse_n " + std::to_string(accurate_coarse_n) : std::string());
    const fs::path acc_file =
        accurate_cache.empty()
            ? fs::path()
            : fs::path(accurate_cache) /
                  (name + "_acc" + std::to_string(accurate_key_n) + "_" + std::to_string(accurate_accessory_n) +
                   (phases > 1 ? "_phases" + std::to_string(phases) : "") +
                   (accurate_coarse_n > 0 ? "_c" + std::to_string(accurate_coarse_n) : "") + ".json");
    // Another fill reading changes only the accessories: the key comes from the default
    // reading's cache when it is there, and the accessories are planned again.
    const bool fill_default = fill_scope == "view";
    const std::string fill_suffix = fill_default ? "" : "_fill" + fill_scope;
    const fs::path acc_fill_file = acc_file.empty() || fill_default
                                       ? acc_file
                                       : acc_file.parent_path() / (acc_file.stem().string() + fill_suffix + ".json");
    const std::string acc_fill_tag = acc_tag + (fill_default ? "" : " fill " + fill_scope);
    bool cached =
        !acc_fill_file.empty() && readAccurateCache(acc_fill_file, acc_fill_tag, keyLightGrid(accurate_key_n), &acc);
    if (!cached && !fill_default && !acc_file.empty() &&
        readAccurateCache(acc_file, acc_tag, keyLightGrid(accurate_key_n), &acc)) {
      acc.accessories = planAccessoriesForKey(planner, camera, acc.key, acc_settings);
      writeAccurateCache(acc_fill_file, acc_fill_tag, acc);
      cached = true;
    }
    if (cached) {
      finishRig(acc);
      std::fprintf(stderr, "%s: accurate side from %s\n", name.c_str(), acc_fill_file.string().c_str());
    } else {
      const auto a = Clock::now();
      std::atomic<long long> last{0};
      const ProgressCallback progress = [&](int done, int total) {
        const long long now = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - a).count();
        long long l = last.load();
        if (done != total && now - l < 20000) return;
        if (!last.compare_exchange_strong(l, now)) return;
        std::fprintf(stderr, "%s: accurate key %d/%d, %.0f s\n", name.c_str(), done, total, now / 1000.0);
      };
      const ViewPlan v = planView(planner, camera, acc_settings, progress);
      acc.slice = v.slice, acc.key = v.key, acc.accessories = v.accessories;
      acc.key_s = v.search_seconds;
      finishRig(acc);
      if (!acc_fill_file.empty()) writeAccurateCache(acc_fill_file, acc_fill_tag, acc);
    }
    std::fprintf(stderr, "%s: accurate plan %.1f s (key %.1f s at %.1f, %.1f; fill %.1f s, detail %.1f s)\n",
                 name.c_str(), acc.total(), acc.key_s, acc.key.direction.lon * kDeg, acc.key.direction.lat * kDeg,
                 acc.accessories.fill_seconds, acc.accessories.detail_seconds);

    // Key comparison under the accurate objective.
    const SphericalGrid& agrid = acc.slice.grid;
    const double acc_max = acc.slice.value[acc.slice.best];
    const int simp_node = nearestNode(agrid, simp.key.direction);  // the same node when the grids agree
    const double regret_node = acc_max != 0.0 ? 1.0 - acc.slice.value[simp_node] / acc_max : 0.0;
    // Every key scored by the accurate objective of the planners' views (all phases).
    const StackedSamples stacked = views.size() > 1 ? stackSamples(views) : StackedSamples{};
    auto accurateTerms = [&](LonLat d) {
      return evaluateAccurateKeyLight(views, model, toWorld(d), options, &stacked);
    };
    const KeyLightTerms simp_exact = accurateTerms(simp.key.direction);
    const double regret_exact = acc_max != 0.0 ? 1.0 - simp_exact.key / acc_max : 0.0;
    const double key_angle = angleDeg(simp.key.direction, acc.key.direction);
    const double key_angle_node = angleDeg(agrid.node(simp_node), acc.key.direction);
    // The other way round: the accurate key under the simplified objective.
    const int acc_node = nearestNode(simp.slice.grid, acc.key.direction);
    const double simp_max = simp.slice.value[simp.slice.best];
    const double simp_regret_of_acc = simp_max != 0.0 ? 1.0 - simp.slice.value[acc_node] / simp_max : 0.0;
    writeSliceJson(out / (name + "_slice_simplified.json"), simp.slice);
    writeSliceJson(out / (name + "_slice_accurate.json"), acc.slice);

    // Renders.
    RayCastSettings rs = scene.render;
    rs.width = rs.height = render_size;
    const LightingSettings lighting = scene.lighting;
    const auto t3 = Clock::now();
    RayCastSettings rs_full = rs;
    rs_full.ambient = 1.0;
    const RenderResult full =
        renderVolume(cv, camera, {LitLight{Light{{0.0, 0.0}, 1.0, LightRole::Key}, nullptr}}, rs_full, lighting);
    const RenderResult img_simp = renderFrame(cv, extinction, camera, simp.rig, rs, lighting);
    const RenderResult img_acc = renderFrame(cv, extinction, camera, acc.rig, rs, lighting);
    const Picture pic_simp = pictureOf(img_simp), pic_acc = pictureOf(img_acc);
    writeImage8(out / (name + "_planned_simplified.png"), pic_simp.width, pic_simp.height, 3, pic_simp.rgb);
    writeImage8(out / (name + "_planned_accurate.png"), pic_acc.width, pic_acc.height, 3, pic_acc.rgb);
    writeImage8(out / (name + "_unshaded.png"), render_size, render_size, 3, pictureOf(full).rgb);
    const double mad = meanAbsDiff(pic_simp, pic_acc);
    const double ssim_value = ssim(luma8(pic_simp), luma8(pic_acc), render_size, render_size);
    // The key lights alone (the rigs less their accessories): how much of the difference
    // between the two renderings is the key's, and how much the fill and detail lights'.
    const double ssim_keys_only =
        ssim(luma8(pictureOf(renderFrame(cv, extinction, camera, {simp.key}, rs, lighting))),
             luma8(pictureOf(renderFrame(cv, extinction, camera, {acc.key}, rs, lighting))), render_size, render_size);
    const Picture diff = absDiff(pic_simp, pic_acc, 4);
    writeImage8(out / (name + "_difference_x4.png"), diff.width, diff.height, 3, diff.rgb);

    // Baselines.
    nlohmann::json baselines = nlohmann::json::object();
    auto keyTerms = [&](LonLat d) { return accurateTerms(d); };
    for (const auto& preset : presets) {
      const std::vector<Light> rig = lightPreset(preset);
      const RenderResult img = renderFrame(cv, extinction, camera, rig, rs, lighting);
      const Picture pic = pictureOf(img);
      writeImage8(out / (name + "_" + preset + ".png"), pic.width, pic.height, 3, pic.rgb);
      // The key direction: the strongest light (the first of equals: "four" has four).
      std::size_t k = 0;
      for (std::size_t i = 1; i < rig.size(); ++i)
        if (rig[i].intensity > rig[k].intensity) k = i;
      baselines[preset] = {{"proxies", proxies(img, full, camera)},
                           {"key_dir", lonLatJson(rig[k].direction)},
                           {"key_from", rig.size() == 1 ? "the only light" : "strongest light (first of equals)"},
                           {"key_terms", termsJson(keyTerms(rig[k].direction))},
                           {"lights", rig.size()}};
    }
    baselines["planned"] = {{"proxies", proxies(img_simp, full, camera)},
                            {"key_dir", lonLatJson(simp.key.direction)},
                            {"key_from", "simplified planner's key"},
                            {"key_terms", termsJson(simp_exact)},
                            {"lights", simp.rig.size()}};
    baselines["planned_accurate"] = {{"proxies", proxies(img_acc, full, camera)},
                                     {"key_dir", lonLatJson(acc.key.direction)},
                                     {"key_from", "accurate planner's key"},
                                     {"key_terms", termsJson(acc.slice.terms[acc.slice.best])},
                                     {"lights", acc.rig.size()}};
    const auto t4 = Clock::now();

    const auto& pl = baselines["planned"]["proxies"];
    const bool relief_ok = pl["relief"].get<double>() > baselines["headlight"]["proxies"]["relief"].get<double>();
    const bool dark_ok = pl["dark_share"].get<double>() <= baselines["lightkit"]["proxies"]["dark_share"].get<double>();

    const nlohmann::json line = {
        {"volume", name},
        {"code_version", code_version},
        {"settings",
         {{"key_n", key_n},
          {"accurate_key_n", accurate_key_n},
          {"accessory_n", accessory_n},
          {"accurate_accessory_n", accurate_accessory_n},
          {"view", view_size},
          {"render", render_size},
          {"light_volume", scene.lighting.light_volume_resolution},
          {"simplified_light_volume", simp_resolution},
          {"check_light_volume",
           check_at_planner_resolution ? simp_resolution : scene.lighting.light_volume_resolution},
          {"aperture_deg", scene.lighting.cone_aperture * kDeg},
          {"lookup_offset_cells", scene.lighting.lookup_offset_cells},
          {"camera", {{"view_angle_deg", 30}, {"azimuth_deg", 30}, {"elevation_deg", 20}}},
          {"threads", threads},
          {"shadow_reading", shadow_reading},
          {"basis_layout", basis_layout},
          {"basis_aperture_deg", basis_aperture_deg},
          {"accurate_check", accurate_check},
          {"accurate_climb", accurate_climb},
          {"check_rounds", check_rounds},
          {"phases", phases},
          {"accurate_coarse_n", accurate_coarse_n},
          {"fill_scope", fill_scope},
          {"check_separation_deg", check_separation_deg}}},
        {"samples", view.samples.samples.size()},
        {"foreground_pixels",
         std::count_if(view.surface_sample.begin(), view.surface_sample.end(), [](int s) { return s >= 0; })},
        {"simplified",
         {{"rig", rigJson(simp.key, simp.accessories)},
          {"time_s", timesJson(simp)},
          {"key_terms_simplified_evaluator", termsJson(simp.slice.terms[simp.slice.best])},
          {"key_terms_accurate_evaluator", termsJson(simp_exact)},
          {"accurate_checked", simp.slice.accurate_checked.size()}}},
        {"accurate",
         {{"rig", rigJson(acc.key, acc.accessories)},
          {"time_s", timesJson(acc)},
          {"key_terms", termsJson(acc.slice.terms[acc.slice.best])}}},
        {"comparison",
         {{"key_angle_deg", key_angle},
          {"simplified_key_node", lonLatJson(agrid.node(simp_node))},
          {"key_angle_node_deg", key_angle_node},
          {"accurate_max", acc_max},
          {"accurate_at_simplified_node", acc.slice.value[simp_node]},
          {"regret", regret_node},
          {"accurate_at_simplified_exact", simp_exact.key},
          {"regret_exact", regret_exact},
          {"simplified_max", simp_max},
          {"simplified_at_accurate_node", simp.slice.value[acc_node]},
          {"simplified_regret_of_accurate_key", simp_regret_of_acc},
          {"simplified_terms_at_accurate_node", termsJson(simp.slice.terms[acc_node])},
          {"mean_abs_diff_srgb", mad},
          {"ssim", ssim_value},
          {"ssim_keys_only", ssim_keys_only},
          {"targets",
           {{"angle_le_5", key_angle <= 5.0},
            {"regret_le_2pct", regret_node <= 0.02},
            {"ssim_ge_0_98", ssim_value >= 0.98}}}}},
        {"baselines", baselines},
        {"baseline_targets", {{"relief_above_headlight", relief_ok}, {"dark_not_above_lightkit", dark_ok}}},
        {"ssim_unit_check", ssim_check},
        {"time_s",
         {{"prepare", seconds(t0, t1)},
          {"view_context", seconds(t1, t2)},
          {"plans", seconds(t2, t3)},
          {"renders", seconds(t3, t4)},
          {"total", seconds(t0, t4)}}}};
    std::cout << line.dump() << std::endl;
    json_out << line.dump() << std::endl;
  }
  makeSheets(out, names, sheet_cell, overall_cell, sheet_step, overall_step);
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, run); }
