// Speed against accuracy of the planner's simplifications (docs/speed-accuracy.md).
//
// For each shared volume and camera frame, the reference is the accurate planner (a light
// volume per candidate, sections 4.1-4.3) at its finest setting affordable here: key grid
// n = 7, accessory grid n = 5, light volumes 128^3, cone aperture 60 deg, planner image
// 128^2. Then each setting of the simplified planner (section 5), one parameter at a time
// from the defaults (key n 7 coarse-to-fine from n 5, accessory n 4, light volume from the
// scene, normal table 64, image 128, basis aperture 90 deg, accurate check of 6 maxima with
// the climb), the accurate key search at coarser grids, and the shortcuts
// (coarse-to-fine key search; fixed light volumes against the scene-derived one) are planned
// and compared with the reference:
//  plan_s       median over --repeats of view context + basis + key + fill + detail time;
//  key_angle    great-circle angle between the key and the reference key (deg);
//  regret       1 - C_key,acc(key) / C_key,acc(reference key), the accurate objective (the
//               reference's view and light volumes) at the exact key direction;
//  mad, ssim    of the final rigs rendered at 512^2 (renderFrame, light volumes 128, 60 deg)
//               against the reference rig's rendering (bench_support.h).
// One CSV row per volume x frame x setting (--csv, and OUT/speed-accuracy.csv), then charts
// of the median over views: plan time (log axis) against each error, one series per
// parameter, the Pareto front and the defaults marked, as PNG and SVG (--images).

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_plan.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>
#include <keylight/render/volume_level.h>

#include "bench_support.h"

#include <keylight/plot/chart.h>
#include <CLI/CLI.hpp>

#include <cairo.h>
#include <tbb/global_control.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace keylight;
using namespace keylight::bench;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
// The renderer's light-volume resolution here (the references and every rendering), which
// caps the planner's scene-derived one as the scene's `light_volume_resolution` does in
// `keylight plan`.
constexpr int kRenderLightVolume = 128;

double since(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

// ---------------------------------------------------------------------------------------
// Settings.

struct Setting {
  std::string series;     // the parameter varied ("default" for the defaults)
  double value = 0.0;     // its value
  bool accurate = false;  // accurate key search (accessories: simplified, see below)
  // light_volume 0: the planner's light volume from the scene (plannerLightVolumeResolution,
  // scene_budget.h: at most 64 and the renderer's 128), `keylight plan`'s default.
  int key_n = PlanSettings::defaults().key_n, accessory_n = PlanSettings::defaults().accessory_n,
      light_volume = PlanSettings::defaults().light_volume, normal_table = PlanSettings::defaults().normal_table_size,
      view = PlanSettings::defaults().view_size;
  // Cone of the simplified planner's 13 basis light volumes (LightingModel::basis_aperture);
  // the accurate key search, the reference and the renderer keep the scene's 60 deg.
  double aperture_deg = PlanSettings::defaults().basis_aperture * kDeg;
  // Coarse-to-fine key search from the coarse grid pi/2^coarse_n (0: exhaustive). The
  // planner's default since this chart showed it on the front (docs/speed-accuracy.md).
  int coarse_n = PlanSettings::defaults().resolvedCoarseN();
  BasisLayout basis = PlanSettings::defaults().basis_layout;  // series "basis": 0 paper-mean, 1 two-rings
  // The accurate check of the simplified key search (KeySearchSettings::accurate_check,
  // accurate_climb), as `keylight plan` runs it.
  int accurate_check = PlanSettings::defaults().accurate_check;
  bool accurate_climb = PlanSettings::defaults().accurate_climb;
  int check_rounds = PlanSettings::defaults()
                         .keySearchSettings()
                         .check_correction_rounds;  // corrected rounds after the check, as keylight plan
  // The check on the planner's own light volumes instead of the renderer's 128, which
  // `keylight plan` uses.
  bool check_at_planner_resolution = false;
  // > 0: the planner reads the level of the volume with at most this many voxels per axis
  // (volumeLevel, scene_budget.h's plannerVolumeLevel); 0: the volume itself, as `keylight
  // plan` plans the shared volumes. The reference and the renders keep the volume itself.
  int volume_level = 0;
  // With a level: march the planner's view at the volume's own world step (0.5 of its
  // smallest spacing) instead of 0.5 of the level's, to tell the level's values from its
  // coarser sampling (series volume_level_volume_step).
  bool level_at_volume_step = false;
  bool isDefault() const { return series == "default"; }
};

// One parameter at a time from the defaults. The default appears once ("default") and is
// drawn in every series.
std::vector<Setting> sweep(const std::set<std::string>& only) {
  std::vector<Setting> out;
  auto want = [&](const std::string& s) { return only.empty() || only.count(s); };
  out.push_back(Setting{"default", 0.0});
  auto add = [&](const std::string& series, double v, auto&& set) {
    if (!want(series)) return;
    Setting s;
    s.series = series, s.value = v;
    set(s);
    out.push_back(s);
  };
  // The key grid's n with the default coarse-to-fine search (exhaustive at n = 4, where
  // the coarse grid would be the grid itself).
  const Setting base;
  for (int n : {4, 5, 6, 8})
    add("key_n", n, [&](Setting& s) { s.key_n = n, s.coarse_n = n > 4 ? std::min(base.coarse_n, n - 1) : 0; });
  for (int n : {4, 5, 6, 7})
    if (n != base.accessory_n) add("accessory_n", n, [&](Setting& s) { s.accessory_n = n; });
  for (const BasisLayout b : {BasisLayout::PaperMean, BasisLayout::TwoRings})
    if (b != base.basis) add("basis", b == BasisLayout::TwoRings ? 1 : 0, [&](Setting& s) { s.basis = b; });
  // Fixed resolutions (capped at the volume's voxels);
  // 64 (the default's cap, kMaxBasisLightVolume) is the default's value on every view here.
  for (int r : {32, 96, 128, 256}) add("light_volume", r, [&](Setting& s) { s.light_volume = r; });
  for (int t : {32, 128}) add("normal_table", t, [&](Setting& s) { s.normal_table = t; });
  for (int v : {32, 64, 256}) add("view", v, [&](Setting& s) { s.view = v; });
  for (int a : {45, 60, 75, 90, 120})
    if (a != static_cast<int>(std::lround(base.aperture_deg)))
      add("aperture", a, [&](Setting& s) { s.aperture_deg = a; });
  for (int n : {4, 5, 6}) add("accurate_key_n", n, [&](Setting& s) { s.accurate = true, s.key_n = n, s.coarse_n = 0; });
  // 0: the exhaustive search of every node (the paper's section 5.3, the default before).
  for (int c : {0, 4, 5})
    if (c != base.coarse_n) add("coarse_to_fine", c, [&](Setting& s) { s.coarse_n = c; });
  add("accurate_coarse_to_fine", kDefaultAccurateCoarseN,
      [&](Setting& s) { s.accurate = true, s.coarse_n = kDefaultAccurateCoarseN; });
  // The accurate check of the simplified optimum (key_search.h): K maxima re-ranked, and
  // the same followed by an accurate climb.
  // K maxima, then the climb (0: no check, section 5's search alone); and without the climb.
  for (int k : {0, 3, 12})
    if (k != base.accurate_check) add("accurate_check", k, [&](Setting& s) { s.accurate_check = k; });
  for (int k : {3, 6})
    add("accurate_check_no_climb", k, [&](Setting& s) { s.accurate_check = k, s.accurate_climb = false; });
  // The corrected rounds after the check (KeySearchSettings::check_correction_rounds).
  for (int k : {0, 4})
    if (k != base.check_rounds) add("check_rounds", k, [&](Setting& s) { s.check_rounds = k; });
  add("exhaustive_check_rounds", kDefaultCheckCorrectionRounds,
      [&](Setting& s) { s.coarse_n = 0, s.check_rounds = kDefaultCheckCorrectionRounds; });
  // 0: the check on the planner's light volumes (the value is a label).
  add("check_light_volume", 0, [&](Setting& s) { s.check_at_planner_resolution = true; });
  // The planner on a coarser level of the volume: what a 512-class volume's plan reads is
  // what the 256-class level gives, measured here as the 256-class volumes' 128 and 64.
  for (int n : {128, 64}) add("volume_level", n, [&](Setting& s) { s.volume_level = n; });
  for (int n : {128})
    add("volume_level_volume_step", n, [&](Setting& s) { s.volume_level = n, s.level_at_volume_step = true; });
  return out;
}

// ---------------------------------------------------------------------------------------
// One scene: a volume, its extinction grids, a camera.

struct BenchScene {
  std::string name;
  double azimuth = 0.0;
  Scene scene;  // bench::sharedScene: the scene loader's defaults
  Volume volume;
  ClassifiedVolume cv;
  Camera camera;
  std::map<int, ExtinctionGrid> grids;  // of the volume itself, by light-volume resolution, built on first use
  const ExtinctionGrid& grid(int resolution) {
    auto it = grids.find(resolution);
    if (it == grids.end()) it = grids.emplace(resolution, buildExtinctionGrid(cv, resolution)).first;
    return it->second;
  }
  // The renderer's and the reference's lighting model: the scene's own light volumes.
  LightingModel renderModel(int resolution) {
    return LightingModel{&grid(resolution), scene.lighting.cone_aperture, scene.lighting.lookup_offset_cells};
  }
  // The planner's levels of the volume (series volume_level) by voxels per axis, 0 the
  // volume itself, each with its planner inputs (grids built from the level). Built on
  // first use, outside the plan time (as `keylight animate` builds its level once for
  // every frame).
  std::map<int, ClassifiedVolume> levels;
  std::map<int, std::unique_ptr<PlannerScene>> planners;
  const ClassifiedVolume& planVolume(int level) {
    if (level <= 0) return cv;
    auto it = levels.find(level);
    if (it == levels.end())
      it = levels.emplace(level, classifyVolume(volumeLevel(volume, level), scene.transfer_function)).first;
    return it->second;
  }
  const PlannerScene& planner(int level) {
    std::unique_ptr<PlannerScene>& p = planners[std::max(level, 0)];
    if (!p) {
      p = std::make_unique<PlannerScene>(scene, planVolume(level));
      if (level <= 0) p->shareExtinction(kRenderLightVolume, grid(kRenderLightVolume));
    }
    return *p;
  }
};

struct Plan {
  std::vector<Light> rig;
  Light key;
  double view_s = 0, basis_s = 0, key_s = 0, fill_s = 0, detail_s = 0;
  int key_evaluations = 0, light_volume = 0;
  // Over the repeats of this setting: the fastest and slowest plan, and how many ran
  // (the spread is the timing noise that the Pareto front allows for).
  double total_min = 0, total_max = 0;
  int repeats = 1;
  double total() const { return view_s + basis_s + key_s + fill_s + detail_s; }
};

// The setting as the view planner's settings. The accurate series searches the key
// accurately and plans the accessories with the simplified planner: an accurate accessory
// search takes 5-60 s per view (docs/accuracy.md), which the time budget of the sweep
// allows for the reference only.
PlanSettings planSettingsOf(const Setting& s, BenchScene& scene) {
  PlanSettings p = PlanSettings::defaults();
  p.mode = s.accurate ? SearchMode::Accurate : SearchMode::Simplified;
  p.accessory_mode = SearchMode::Simplified;
  p.key_n = s.key_n, p.accessory_n = s.accessory_n, p.coarse_n = s.coarse_n;
  p.light_volume = s.light_volume, p.normal_table_size = s.normal_table, p.view_size = s.view;
  p.basis_aperture = s.aperture_deg / kDeg, p.basis_layout = s.basis;
  p.accurate_check = s.accurate_check, p.accurate_climb = s.accurate_climb, p.check_rounds = s.check_rounds;
  p.check_on_basis_grid = s.check_at_planner_resolution;
  if (s.level_at_volume_step)
    p.view_sample_step =
        scene.scene.render.sample_step * scene.cv.minSpacing() / scene.planVolume(s.volume_level).minSpacing();
  return p;
}

// Plans once with a setting, through the library's planView.
Plan planOnce(BenchScene& scene, const Setting& s) {
  const PlanSettings settings = planSettingsOf(s, scene);
  const PlannerScene& planner = scene.planner(s.volume_level);
  // The extinction grids per volume and resolution, outside the plan time (as the renderer's).
  planner.extinction(planLightVolumeResolution(planner, scene.camera, settings));
  planner.extinction(scene.scene.lighting.light_volume_resolution);
  const ViewPlan v = planView(planner, scene.camera, settings);
  Plan p;
  p.light_volume = v.light_volume;
  p.view_s = v.view_seconds, p.basis_s = v.basis_seconds, p.key_s = v.search_seconds;
  p.fill_s = v.accessories.fill_seconds, p.detail_s = v.accessories.detail_seconds;
  p.key_evaluations = v.slice.evaluations;
  p.key = v.key;
  p.rig = v.rig();
  return p;
}

// ---------------------------------------------------------------------------------------
// The reference (accurate planner), cached as JSON.

struct Reference {
  std::vector<Light> rig;
  double best = 0.0;  // C_key,acc at the reference key
  double key_s = 0, fill_s = 0, detail_s = 0, view_s = 0;
};

nlohmann::json toJson(const Reference& r) {
  nlohmann::json lights = nlohmann::json::array();
  for (const auto& l : r.rig)
    lights.push_back({{"lon", l.direction.lon},
                      {"lat", l.direction.lat},
                      {"intensity", l.intensity},
                      {"role", lightRoleName(l.role)}});
  return {{"rig", lights},
          {"best", r.best},
          {"key_s", r.key_s},
          {"fill_s", r.fill_s},
          {"detail_s", r.detail_s},
          {"view_s", r.view_s},
          {"settings", "accurate key n 7, accessory n 5, light volume 128, aperture 60 deg, view 128"}};
}

Reference fromJson(const nlohmann::json& j) {
  Reference r;
  for (const auto& l : j["rig"])
    r.rig.push_back(Light{{l["lon"].get<double>(), l["lat"].get<double>()},
                          l["intensity"].get<double>(),
                          lightRoleFromName(l["role"].get<std::string>())});
  r.best = j["best"], r.key_s = j["key_s"], r.fill_s = j["fill_s"], r.detail_s = j["detail_s"], r.view_s = j["view_s"];
  return r;
}

// The reference: the accurate planner searching every node of the n = 7 key grid, its
// accessories accurate on the n = 5 grid.
PlanSettings referenceSettings() {
  PlanSettings p = PlanSettings::defaults();
  p.mode = SearchMode::Accurate;
  p.key_n = 7, p.coarse_n = 0, p.accessory_n = 5;
  return p;
}

Reference computeReference(BenchScene& scene) {
  Reference r;
  const ViewPlan v = planView(scene.planner(0), scene.camera, referenceSettings());
  r.key_s = v.search_seconds;
  r.best = v.slice.value[v.slice.best];
  r.fill_s = v.accessories.fill_seconds, r.detail_s = v.accessories.detail_seconds;
  r.rig = v.rig();
  std::fprintf(stderr, "%s az %g: reference key %.1f s (%.1f, %.1f deg), fill %.1f s, detail %.1f s\n",
               scene.name.c_str(), scene.azimuth, r.key_s, v.key.direction.lon * kDeg, v.key.direction.lat * kDeg,
               r.fill_s, r.detail_s);
  return r;
}

// ---------------------------------------------------------------------------------------
// Rows.

struct Row {
  std::string volume;
  double azimuth = 0;
  Setting setting;
  Plan plan;
  double key_angle = 0, regret = 0, mad = 0, ssim = 1;
};

const char* kCsvHeader =
    "volume,azimuth,series,value,is_default,accurate,key_n,accessory_n,light_volume,normal_table,view,aperture_deg,"
    "coarse_n,plan_s,view_s,basis_s,key_s,fill_s,detail_s,key_evaluations,key_lon_deg,key_lat_deg,lights,"
    "key_angle_deg,regret,mad,ssim,plan_s_min,plan_s_max,repeats";

std::string csvLine(const Row& r) {
  const Setting& s = r.setting;
  const Plan& p = r.plan;
  char b[1024];
  std::snprintf(b, sizeof b,
                "%s,%g,%s,%g,%d,%d,%d,%d,%d,%d,%d,%g,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%.3f,%.3f,%zu,%.3f,%.5f,%.4f,"
                "%.5f,%.4f,%.4f,%d",
                r.volume.c_str(), r.azimuth, s.series.c_str(), s.value, s.isDefault() ? 1 : 0, s.accurate ? 1 : 0,
                s.key_n, s.accessory_n, p.light_volume, s.normal_table, s.view, s.aperture_deg, s.coarse_n, p.total(),
                p.view_s, p.basis_s, p.key_s, p.fill_s, p.detail_s, p.key_evaluations, p.key.direction.lon * kDeg,
                p.key.direction.lat * kDeg, p.rig.size(), r.key_angle, r.regret, r.mad, r.ssim, p.total_min,
                p.total_max, p.repeats);
  return b;
}

// Reads back what csvLine wrote (for --charts-only).
std::vector<Row> readCsv(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (f.size() < 27 || f[2] == "reference") continue;
    Row r;
    r.volume = f[0], r.azimuth = std::stod(f[1]);
    r.setting.series = f[2], r.setting.value = std::stod(f[3]), r.setting.accurate = f[5] == "1";
    r.setting.key_n = std::stoi(f[6]), r.setting.accessory_n = std::stoi(f[7]);
    r.plan.light_volume = std::stoi(f[8]);
    r.plan.view_s = std::stod(f[14]), r.plan.basis_s = std::stod(f[15]), r.plan.key_s = std::stod(f[16]);
    r.plan.fill_s = std::stod(f[17]), r.plan.detail_s = std::stod(f[18]);
    r.key_angle = std::stod(f[23]), r.regret = std::stod(f[24]), r.mad = std::stod(f[25]), r.ssim = std::stod(f[26]);
    if (f.size() >= 30) {  // files of before the timing spread have one time per row
      r.plan.total_min = std::stod(f[27]), r.plan.total_max = std::stod(f[28]), r.plan.repeats = std::stoi(f[29]);
    } else {
      r.plan.total_min = r.plan.total_max = r.plan.total();
    }
    rows.push_back(r);
  }
  return rows;
}

// ---------------------------------------------------------------------------------------
// Charts.

struct Point {
  std::string series;
  double value = 0, time = 0, error = 0;
  bool is_default = false, on_front = false;
  std::string beaten_by;  // the first setting that beats it (off the front), "series value"
};

struct Metric {
  std::string id, label;
  double (*of)(const Row&);
};

const std::vector<Metric>& metrics() {
  static const std::vector<Metric> m = {
      {"key_angle", "key angle to the reference (deg)", [](const Row& r) { return r.key_angle; }},
      {"regret", "regret 1 - C_acc(key) / C_acc(reference key)", [](const Row& r) { return r.regret; }},
      {"mad", "MAD of the 512^2 renderings (0-255)", [](const Row& r) { return r.mad; }},
      {"one_minus_ssim", "1 - SSIM of the 512^2 renderings", [](const Row& r) { return 1.0 - r.ssim; }}};
  return m;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double x = q * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(x);
  return i + 1 < v.size() ? v[i] + (x - i) * (v[i + 1] - v[i]) : v.back();
}

std::string numberLabel(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// The timing noise of the sweep: the median over the rows that ran more than once of the
// relative spread of their plan times, max / min - 1 (0 when no row repeated). Settings
// whose plan times differ by less than this are not told apart by the front.
double timingNoise(const std::vector<Row>& rows) {
  std::vector<double> spread;
  for (const Row& r : rows)
    if (r.plan.repeats > 1 && r.plan.total_min > 0.0) spread.push_back(r.plan.total_max / r.plan.total_min - 1.0);
  return spread.empty() ? 0.0 : median(spread);
}

// Ties per error: differences below these are not told apart per view (the CSV's
// precision is finer; identical rigs give identical errors).
constexpr std::array<double, 4> kErrorTie = {0.01, 1e-4, 0.01, 1e-4};  // deg, regret, MAD, 1 - SSIM
// One-sided significance of the per-view sign test below.
constexpr double kSignTestAlpha = 0.05;

// P(X >= k) for X ~ Binomial(n, 1/2): the one-sided sign test's p-value of k of n views
// going one way.
double signTestTail(int k, int n) {
  if (k <= 0) return 1.0;
  double p = 0.0, c = 1.0;  // c = C(n, i)
  for (int i = 0; i <= n; ++i) {
    if (i >= k) p += c;
    c = c * (n - i) / (i + 1);
  }
  return p / std::pow(2.0, n);
}

// Per view (volume, azimuth), setting o against setting p in each error: how many views
// o is better on and how many worse (ties, within kErrorTie, not counted), over the views
// both ran.
struct PerViewRecord {
  std::array<int, 4> better{}, worse{};
  bool significantlyBetter(std::size_t i) const {
    return signTestTail(better[i], better[i] + worse[i]) < kSignTestAlpha;
  }
  bool significantlyWorse(std::size_t i) const { return signTestTail(worse[i], better[i] + worse[i]) < kSignTestAlpha; }
};
using SettingKey = std::pair<std::string, double>;
using ViewKey = std::pair<std::string, double>;
using ErrorsByView = std::map<ViewKey, std::array<double, 4>>;

PerViewRecord perViewRecord(const ErrorsByView& o, const ErrorsByView& p) {
  PerViewRecord r;
  for (const auto& [view, eo] : o) {
    const auto it = p.find(view);
    if (it == p.end()) continue;
    for (std::size_t i = 0; i < 4; ++i) {
      const double d = eo[i] - it->second[i];
      if (d < -kErrorTie[i])
        ++r.better[i];
      else if (d > kErrorTie[i])
        ++r.worse[i];
    }
  }
  return r;
}

// Per setting: its plan time and errors per view, and their medians over views.
struct SettingSummary {
  SettingKey key;
  double time = 0;
  std::array<double, 4> error{};
  ErrorsByView by_view;
  std::map<ViewKey, double> time_by_view;
};

// The median over the views both ran of o's plan time over p's: the paired time ratio
// (a ratio of the two medians over views would compare different views' times).
double timeRatio(const SettingSummary& o, const SettingSummary& p) {
  std::vector<double> r;
  for (const auto& [view, t] : o.time_by_view) {
    const auto it = p.time_by_view.find(view);
    if (it != p.time_by_view.end() && it->second > 0.0) r.push_back(t / it->second);
  }
  return r.empty() ? 1.0 : median(r);
}
std::vector<SettingSummary> summarize(const std::vector<Row>& rows) {
  std::map<SettingKey, SettingSummary> by;
  for (const Row& r : rows) {
    SettingSummary& s = by[{r.setting.series, r.setting.value}];
    const ViewKey view{r.volume, r.azimuth};
    s.time_by_view[view] = r.plan.total();
    for (std::size_t i = 0; i < 4; ++i) s.by_view[view][i] = metrics()[i].of(r);
  }
  std::vector<SettingSummary> out;
  for (auto& [k, s] : by) {
    s.key = k;
    std::vector<double> t;
    std::array<std::vector<double>, 4> e;
    for (const auto& [view, time] : s.time_by_view) t.push_back(time);
    for (const auto& [view, errors] : s.by_view)
      for (std::size_t i = 0; i < 4; ++i) e[i].push_back(errors[i]);
    s.time = median(t);
    for (std::size_t i = 0; i < 4; ++i) s.error[i] = median(e[i]);
    out.push_back(s);
  }
  return out;
}

// The Pareto front over plan time and all four errors at once (the charts are its
// projections), with a noise term on each axis:
//  - time: the paired time ratio over the views (timeRatio) against the measured timing
//    noise tau (timingNoise);
//  - errors: the views. Setting o is worse than p in an error when its median over views
//    is higher, or when the per-view sign test says o is worse on significantly more views
//    than it is better (one-sided, kSignTestAlpha); o is better than p in an error only
//    when the sign test says so. A lower median alone is not a gain: with the accurate
//    check most views match the reference exactly, so a median moves when two of 16
//    views change, and a rule on medians would move a default on such a tie
//    (docs/speed-accuracy.md, "What is measured").
// o beats p when it is worse in no error and either faster beyond the noise
// (ratio * (1 + tau) < 1) or, no slower beyond the noise (ratio <= 1 + tau), better in at
// least one error. A setting is on the front when nothing beats it; `beaten_by` names the first that
// does. A front per chart would let a setting that wins one error by a hair and loses the
// other three push the defaults off it.
struct FrontEntry {
  bool on_front = true;
  std::string beaten_by;
};
using Front = std::map<SettingKey, FrontEntry>;
bool beats(const SettingSummary& o, const SettingSummary& p, double tau) {
  const PerViewRecord rec = perViewRecord(o.by_view, p.by_view);
  bool worse = false, better = false;
  for (std::size_t i = 0; i < 4; ++i) {
    worse |= o.error[i] > p.error[i] || rec.significantlyWorse(i);
    better |= rec.significantlyBetter(i);
  }
  const double ratio = timeRatio(o, p);
  const bool faster = ratio * (1.0 + tau) < 1.0, not_slower = ratio <= 1.0 + tau;
  return !worse && (faster || (not_slower && better));
}
Front paretoFront(const std::vector<Row>& rows) {
  const std::vector<SettingSummary> summary = summarize(rows);
  const double tau = timingNoise(rows);
  Front front;
  for (const SettingSummary& p : summary) {
    FrontEntry& f = front[p.key];
    for (const SettingSummary& o : summary) {
      if (o.key == p.key || !beats(o, p, tau)) continue;
      f.on_front = false;
      f.beaten_by = o.key.first + " " + numberLabel(o.key.second);
      break;
    }
  }
  return front;
}

// For the reading of the chart (stderr): every setting against the defaults, per view, as
// "better/worse" view counts per error (a '*' where the sign test is significant), with
// the median time ratio.
void printAgainstDefaults(const std::vector<Row>& rows) {
  const std::vector<SettingSummary> summary = summarize(rows);
  const auto def =
      std::find_if(summary.begin(), summary.end(), [](const SettingSummary& s) { return s.key.first == "default"; });
  if (def == summary.end()) return;
  std::fprintf(stderr,
               "against the defaults, views better/worse (* sign test p < %.2f): median over views of the time ratio "
               "to the defaults, key angle, regret, "
               "MAD, 1 - SSIM\n",
               kSignTestAlpha);
  for (const SettingSummary& s : summary) {
    if (s.key == def->key) continue;
    const PerViewRecord r = perViewRecord(s.by_view, def->by_view);
    std::fprintf(stderr, "  %-24s %6g  %6.3fx", s.key.first.c_str(), s.key.second, timeRatio(s, *def));
    for (std::size_t i = 0; i < 4; ++i)
      std::fprintf(stderr, "  %2d/%-2d%s", r.better[i], r.worse[i],
                   r.significantlyBetter(i)  ? "*+"
                   : r.significantlyWorse(i) ? "*-"
                                             : "  ");
    std::fprintf(stderr, "\n");
  }
}

// Per setting (series, value): the median (or q-quantile) over views of time and error,
// with its place on the front (paretoFront, the same for every chart).
std::vector<Point> aggregate(const std::vector<Row>& rows, const Metric& m, double q, const Front& front) {
  std::map<std::pair<std::string, double>, std::pair<std::vector<double>, std::vector<double>>> by;
  for (const Row& r : rows) {
    auto& e = by[{r.setting.series, r.setting.value}];
    e.first.push_back(r.plan.total());
    e.second.push_back(m.of(r));
  }
  std::vector<Point> out;
  for (const auto& [k, v] : by) {
    const FrontEntry& f = front.at(k);
    out.push_back(
        {k.first, k.second, median(v.first), quantile(v.second, q), k.first == "default", f.on_front, f.beaten_by});
  }
  return out;
}

// The defaults' value on series `series`: the defaults' point belongs to the series that
// vary one default and skip the default's own value; not to the ones that change several
// settings at once, nor to light_volume (the default's light volume follows the scene).
std::optional<double> defaultValueOn(const std::string& series) {
  const Setting base;
  if (series == "key_n") return base.key_n;
  if (series == "accessory_n") return base.accessory_n;
  if (series == "normal_table") return base.normal_table;
  if (series == "view") return base.view;
  if (series == "basis") return base.basis == BasisLayout::TwoRings ? 1 : 0;
  if (series == "accurate_check") return base.accurate_check;
  if (series == "aperture") return base.aperture_deg;
  if (series == "coarse_to_fine") return base.coarse_n;
  if (series == "check_rounds") return base.check_rounds;
  return std::nullopt;
}

// Plan time (log x) against one error (linear y); one polyline per series through its
// values in order, the defaults' point on every series, the front as a dashed line.
void drawChart(cairo_t* cr, double W, double H, const std::vector<Point>& pts, const std::string& ylabel,
               const std::string& title) {
  const chart::Pen pen{cr, 1.0};
  setColour(cr, kPaper);
  cairo_paint(cr);
  double tmin = 1e300, tmax = 0, emin = 0, emax = 0;
  for (const auto& p : pts)
    tmin = std::min(tmin, p.time), tmax = std::max(tmax, p.time), emin = std::min(emin, p.error),
    emax = std::max(emax, p.error);
  if (!(tmin > 0)) tmin = 1e-3;
  double lx0 = std::floor(std::log10(tmin) * 4) / 4 - 0.05, lx1 = std::ceil(std::log10(tmax) * 4) / 4 + 0.05;
  if (lx1 - lx0 < 0.5) lx1 = lx0 + 0.5;
  if (emax <= emin) emax = emin + 1;
  chart::Axes a{
      {80, 40, W - 80 - 250, H - 40 - 60}, lx0, lx1, emin - 0.04 * (emax - emin), emax + 0.06 * (emax - emin)};
  a.log_x = true;
  chart::AxesLabels labels;
  labels.x = "plan time (s, log scale; median over views)";
  labels.y = ylabel;
  labels.x_format = numberLabel;
  labels.y_format = [](double y) { return numberLabel(std::abs(y) < 1e-12 ? 0.0 : y); };
  chart::drawAxes(pen, a, chart::logTicks(std::pow(10.0, lx0), std::pow(10.0, lx1)), chart::niceTicks(a.y0, a.y1, 6),
                  labels);
  chart::text(pen, a.r.x, 14, title, 14, 0.0, 0.0, kInk);
  // The front, through its points in time order (a front over four errors need not be
  // monotone in one of them, so no step line), each point outlined by a square.
  std::vector<Point> front;
  for (const auto& p : pts)
    if (p.on_front) front.push_back(p);
  std::sort(front.begin(), front.end(), [](const Point& x, const Point& y) { return x.time < y.time; });
  std::vector<glm::dvec2> front_line;
  for (const Point& p : front) front_line.push_back({p.time, p.error});
  cairo_save(cr);
  chart::setDash(pen, 6, 4);
  chart::strokePolyline(pen, a, front_line, kInk, 2.5, 0.45);
  cairo_restore(cr);
  cairo_set_line_width(cr, 1.5);
  setColour(cr, kInk, 0.45);
  for (const auto& p : front) {
    cairo_rectangle(cr, a.px(p.time) - 8, a.py(p.error) - 8, 16, 16);
    cairo_stroke(cr);
  }
  // Series, and their legend.
  std::vector<std::string> series;
  for (const auto& p : pts)
    if (!p.is_default && std::find(series.begin(), series.end(), p.series) == series.end()) series.push_back(p.series);
  const Point* def = nullptr;
  for (const auto& p : pts)
    if (p.is_default) def = &p;
  std::vector<chart::LegendEntry> legend;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Colour colour = seriesColour(static_cast<int>(k));
    std::vector<Point> s;
    for (const auto& p : pts)
      if (p.series == series[k]) s.push_back(p);
    if (const auto value = defaultValueOn(series[k]); def && value) {
      Point d = *def;
      d.value = *value;
      s.push_back(d);
    }
    std::sort(s.begin(), s.end(), [](const Point& x, const Point& y) { return x.value < y.value; });
    std::vector<glm::dvec2> line;
    for (const Point& p : s) line.push_back({p.time, p.error});
    chart::strokePolyline(pen, a, line, colour, 1.5);
    for (const auto& p : s) {
      chart::dot(pen, a.px(p.time), a.py(p.error), 4, colour);
      if (!p.is_default)
        chart::text(pen, a.px(p.time) + 5, a.py(p.error) - 4, numberLabel(p.value), 10, 0.0, 1.0, kInk);
    }
    legend.push_back({chart::Swatch::Line, colour, series[k]});
  }
  if (def) {
    setColour(cr, kInk);
    cairo_set_line_width(cr, 2);
    cairo_new_path(cr);
    cairo_arc(cr, a.px(def->time), a.py(def->error), 8, 0, 2 * std::numbers::pi);
    cairo_stroke(cr);
    chart::text(pen, a.px(def->time) + 10, a.py(def->error) + 6, def->on_front ? "defaults (on front)" : "defaults", 11,
                0.0, 0.0, kInk);
  }
  legend.push_back({chart::Swatch::Dashed, kInk, "Pareto front (time, 4 errors)"});
  legend.push_back({chart::Swatch::Dot, kPaper, "defaults (ringed)"});
  // One entry per row: the legend wraps at its own left edge.
  const double lx = a.r.x + a.r.w + 14;
  for (std::size_t k = 0; k < legend.size(); ++k) chart::legend(pen, lx, a.r.y + 8 + 18.0 * k, lx + 1.0, {legend[k]});
}

void writeCharts(const std::vector<Row>& rows, const fs::path& dir, const std::string& subtitle) {
  const Front front = paretoFront(rows);
  const double tau = timingNoise(rows);
  fs::create_directories(dir);
  const double W = 960, H = 600;
  for (const Metric& m : metrics())
    for (const auto& [q, tag] : std::vector<std::pair<double, std::string>>{{0.5, ""}, {0.9, "_p90"}}) {
      const std::vector<Point> pts = aggregate(rows, m, q, front);
      char noise[64];
      std::snprintf(noise, sizeof noise, "; front: %.0f %% timing noise, per-view sign test", 100.0 * tau);
      const std::string title = (q == 0.5 ? "median " : "90th percentile ") + m.id + " over views; " + subtitle + noise;
      const fs::path png = dir / (m.id + tag + ".png"), svg = dir / (m.id + tag + ".svg");
      const chart::Drawing draw = [&](cairo_t* cr) { drawChart(cr, W, H, pts, m.label, title); };
      chart::writePng(png, int(W), int(H), draw);
      chart::writeSvg(svg, int(W), int(H), draw);
      if (q == 0.5) {
        std::fprintf(stderr, "%s (median over views): time s, error, on front (timing noise %.1f %%)\n", m.id.c_str(),
                     100.0 * tau);
        for (const auto& p : pts)
          std::fprintf(stderr, "  %-24s %6g  %8.3f  %9.4f  %s\n", p.series.c_str(), p.value, p.time, p.error,
                       p.on_front ? "front" : ("beaten by " + p.beaten_by).c_str());
      }
    }
  printAgainstDefaults(rows);
}

// The shared volume NAME_*.nrrd in data_dir (README of the shared data).
// Calls fn(name, azimuth, scene, cv, grid, view) for every volume and frame: the benchmark
// scene (bench::sharedScene at the azimuth, elevation 20), the volume classified with its
// reference transfer function (cv), its 128^3 extinction grid, and the planner's 128^2 view
// of the scene's camera, as the sweep's views.
template <class Fn>
void forEachView(const std::string& data_dir, const std::vector<std::string>& names, const std::vector<double>& frames,
                 Fn&& fn) {
  for (const auto& name : names) {
    Scene scene = sharedScene(data_dir, name, 0.0, 20.0, kRenderLightVolume);
    const Volume volume = readVolume(scene.volume_path);
    const ClassifiedVolume cv = classifyVolume(volume, scene.transfer_function);
    const ExtinctionGrid grid = buildExtinctionGrid(cv, kRenderLightVolume);
    for (const double azimuth : frames) {
      scene.auto_camera->azimuth_deg = azimuth;
      fn(name, azimuth, scene, cv, grid,
         makeViewContext(cv, sceneCamera(scene, volume), ViewContextSettings{128, 128, scene.render.sample_step, 1.5}));
    }
  }
}

// --landscape-check: on every view, the simplified key search's coarse-to-fine optimum
// against the exhaustive one on the same grid (n = 7), for coarse n = 4 and 5: the same
// node? how many evaluations? (The accurate counterpart is the sweep's
// accurate_coarse_to_fine row: key angle 0 to the exhaustive reference.)
int landscapeCheck(const std::string& data_dir, const std::vector<std::string>& names,
                   const std::vector<double>& frames) {
  int mismatches = 0;
  std::printf(
      "volume,azimuth,coarse_n,exhaustive_best,exhaustive_value,exhaustive_evaluations,c2f_best,c2f_value,"
      "c2f_evaluations,same_node,exhaustive_s,c2f_s\n");
  forEachView(
      data_dir, names, frames,
      [&](const std::string& name, double azimuth, const Scene& scene, const ClassifiedVolume& cv,
          const ExtinctionGrid&, const ViewContext& view) {
        // The simplified slice as `keylight plan` computes it: the basis on the planner's light
        // volumes (plannerLightVolumeResolution, 64^3 here).
        const ExtinctionGrid planner_grid =
            buildExtinctionGrid(cv, plannerLightVolumeResolution(cv, view.camera, 128, kRenderLightVolume));
        const LightingModel model{&planner_grid, scene.lighting.cone_aperture, scene.lighting.lookup_offset_cells};
        const BasisIlluminance basis = basisIlluminance(view, model);
        const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
        const KeySlice full = searchKeyLight(view, model, keyLightGrid(7), options, SearchMode::Simplified, {}, &basis);
        for (int coarse_n : {4, 5}) {
          KeySearchSettings ks;
          ks.coarse_n = coarse_n;
          const KeySlice c2f =
              searchKeyLight(view, model, keyLightGrid(7), options, SearchMode::Simplified, ks, {}, &basis);
          const bool same = c2f.best == full.best;
          mismatches += same ? 0 : 1;
          std::printf("%s,%g,%d,%d,%.6f,%d,%d,%.6f,%d,%d,%.4f,%.4f\n", name.c_str(), azimuth, coarse_n, full.best,
                      full.value[full.best], full.evaluations, c2f.best, c2f.value[c2f.best], c2f.evaluations,
                      same ? 1 : 0, full.seconds, c2f.seconds);
          std::fflush(stdout);
        }
      });
  std::fprintf(stderr, "landscape check: %d mismatch(es)\n", mismatches);
  return mismatches == 0 ? 0 : 2;
}

// --interpolation-check: how close the interpolated global effects of section 5 are to
// the rendered ones, as a function of the basis cone (LightingModel::basis_aperture). On
// every view, for directions between the bases (the key grid n = 4, and the accessory
// grid n = 3 above the horizon), Ill interpolated from the 13 basis light volumes built
// with each aperture is compared with Ill of that direction's own light volume at the
// render cone (60 deg): the visibility-weighted mean |Ill_interp - Ill_rendered| over the
// view's samples, per direction. One CSV row per view x grid x aperture (stdout): the
// median and 90th percentile over the directions. It isolates the interpolation from the
// objective: the sweep's `aperture` series measures what it does to the chosen lights.
int interpolationCheck(const std::string& data_dir, const std::vector<std::string>& names,
                       const std::vector<double>& frames) {
  const std::vector<int> apertures = {45, 60, 75, 90, 120};
  std::printf("volume,azimuth,grid,aperture_deg,directions,median_abs_err,p90_abs_err,mean_ill\n");
  std::map<std::pair<std::string, int>, std::vector<double>> medians;  // (grid, aperture) -> per view
  forEachView(
      data_dir, names, frames,
      [&](const std::string& name, double azimuth, const Scene& scene, const ClassifiedVolume&,
          const ExtinctionGrid& grid, const ViewContext& view) {
        const std::vector<ViewSample>& samples = view.samples.samples;
        std::vector<BasisIlluminance> bases;
        for (const int a : apertures)
          bases.push_back(basisIlluminance(
              view, LightingModel{&grid, scene.lighting.cone_aperture, scene.lighting.lookup_offset_cells, a / kDeg}));
        const LightingModel render_model{&grid, scene.lighting.cone_aperture, scene.lighting.lookup_offset_cells};
        for (const std::string grid_name : {"key", "accessory"}) {
          const SphericalGrid g = grid_name == "key" ? keyLightGrid(4) : accessoryLightGrid(3);
          std::vector<std::vector<double>> err(apertures.size());
          double ill_sum = 0.0, w_sum = 0.0;
          for (int i = 0; i < g.size(); ++i) {
            const LonLat d = g.node(i);
            if (grid_name == "key" && d.lat == 0.0 && i > 0) continue;  // the pole, once
            const std::vector<float> rendered =
                accurateIlluminance(view, render_model, worldFromEye(view.frame, eyeVectorFromLonLat(d)));
            for (std::size_t a = 0; a < apertures.size(); ++a) {
              const std::vector<float> interp = interpolatedIlluminance(bases[a], d);
              double e = 0.0, w = 0.0;
              for (std::size_t k = 0; k < samples.size(); ++k) {
                e += samples[k].visibility * std::abs(double(interp[k]) - rendered[k]);
                w += samples[k].visibility;
                if (a == 0) ill_sum += samples[k].visibility * rendered[k], w_sum += samples[k].visibility;
              }
              err[a].push_back(w > 0.0 ? e / w : 0.0);
            }
          }
          for (std::size_t a = 0; a < apertures.size(); ++a) {
            std::vector<double> v = err[a];
            std::sort(v.begin(), v.end());
            const double med = v[v.size() / 2], p90 = v[std::min(v.size() - 1, v.size() * 9 / 10)];
            medians[{grid_name, apertures[a]}].push_back(med);
            std::printf("%s,%g,%s,%d,%zu,%.5f,%.5f,%.4f\n", name.c_str(), azimuth, grid_name.c_str(), apertures[a],
                        v.size(), med, p90, w_sum > 0.0 ? ill_sum / w_sum : 0.0);
          }
          std::fflush(stdout);
        }
      });
  std::fprintf(stderr, "interpolation check: median over views of the per-view median |Ill_interp - Ill_rendered|\n");
  for (auto& [key, v] : medians) {
    std::sort(v.begin(), v.end());
    std::fprintf(stderr, "  %-9s aperture %3d deg: %.5f\n", key.first.c_str(), key.second, v[v.size() / 2]);
  }
  return 0;
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Planner speed against accuracy: simplification settings and shortcuts vs the accurate planner"};
  std::string data_dir = dataDir();
  std::vector<std::string> names = {"neghip",   "engine",        "cthead",  "boston_teapot",
                                    "aneurism", "chest_ct_lidc", "mrbrain", "mri_head_ch2"};
  std::vector<double> frames = {30.0, 120.0};
  std::vector<std::string> series_only;
  std::string out_dir = "bench-out/speed-accuracy", csv_file = "docs/bench-results/speed-accuracy.csv",
              image_dir = "docs/images/speed-accuracy", cache_dir;
  int repeats = 3, threads = 0;
  bool charts_only = false, landscape_check = false, references_only = false, interpolation_check = false;
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volumes", names, "volume names (comma-separated)")->delimiter(',');
  app.add_option("--frames", frames, "camera azimuths, deg (the scene's automatic camera at elevation 20)")
      ->delimiter(',');
  app.add_option("--series", series_only,
                 "only these series (comma-separated; the defaults always run): key_n, accessory_n, light_volume, "
                 "normal_table, view, aperture, accurate_key_n, coarse_to_fine, accurate_coarse_to_fine, "
                 "accurate_check, accurate_check_no_climb, check_light_volume, volume_level, volume_level_volume_step")
      ->delimiter(',');
  app.add_option("--repeats", repeats, "plans per setting; plan_s is their median")->check(CLI::Range(1, 50));
  app.add_option("--threads", threads, "worker threads (0: all cores)");
  app.add_option("--out", out_dir, "output folder (CSV copy, reference renders)");
  app.add_option("--csv", csv_file, "CSV file");
  app.add_option("--images", image_dir, "chart folder (PNG and SVG)");
  app.add_option("--reference-cache", cache_dir, "folder of cached accurate references (computed when missing)");
  app.add_flag("--charts-only", charts_only, "only redraw the charts from --csv");
  app.add_flag("--references-only", references_only,
               "only compute the accurate references missing from --reference-cache, then stop");
  app.add_flag("--landscape-check", landscape_check,
               "only compare the coarse-to-fine key optimum with the exhaustive one on every view (CSV on stdout)");
  app.add_flag("--interpolation-check", interpolation_check,
               "only compare interpolated with rendered Ill for each basis aperture on every view (CSV on stdout)");
  CLI11_PARSE(app, argc, argv);
  std::optional<tbb::global_control> limit;
  if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
  std::string subtitle;
  {
    std::set<std::string> v(names.begin(), names.end());
    subtitle = std::to_string(v.size()) + " volume(s) x " + std::to_string(frames.size()) + " frame(s)";
  }
  if (landscape_check) return landscapeCheck(data_dir, names, frames);
  if (interpolation_check) return interpolationCheck(data_dir, names, frames);
  if (charts_only) {
    const std::vector<Row> rows = readCsv(csv_file);
    std::set<std::pair<std::string, double>> views;
    for (const auto& r : rows) views.insert({r.volume, r.azimuth});
    writeCharts(rows, image_dir, std::to_string(views.size()) + " views");
    return 0;
  }
  checkSsim();
  fs::create_directories(out_dir);
  if (!cache_dir.empty()) fs::create_directories(cache_dir);
  if (fs::path(csv_file).has_parent_path()) fs::create_directories(fs::path(csv_file).parent_path());
  std::ofstream csv;  // not opened (writes are no-ops) for --references-only
  if (!references_only) csv.open(csv_file);
  csv << kCsvHeader << "\n";
  const std::set<std::string> only(series_only.begin(), series_only.end());
  const std::vector<Setting> settings = sweep(only);
  std::vector<Row> rows;
  const auto start = Clock::now();

  for (const auto& name : names) {
    const fs::path volume_file = bench::findSharedVolume(data_dir, name);
    if (volume_file.empty()) {
      std::cerr << "no volume " << name << " in " << data_dir << "\n";
      return 1;
    }
    BenchScene scene;
    scene.name = name;
    scene.scene = sharedScene(data_dir, name, 0.0, 20.0, kRenderLightVolume);
    scene.volume = readVolume(scene.scene.volume_path);
    scene.cv = classifyVolume(scene.volume, scene.scene.transfer_function);
    for (const double azimuth : frames) {
      scene.azimuth = azimuth;
      scene.scene.auto_camera->azimuth_deg = azimuth;
      scene.camera = sceneCamera(scene.scene, scene.volume);
      // The reference's view and light volumes: also the accurate objective of the regret.
      auto t = Clock::now();
      const ViewContext ref_view = makeViewContext(scene.cv, scene.camera, ViewContextSettings{128, 128, 0.5, 1.5});
      const double ref_view_s = since(t);
      const LightingModel ref_model = scene.renderModel(kRenderLightVolume);
      const fs::path cache_file =
          cache_dir.empty() ? fs::path() : fs::path(cache_dir) / (name + "_az" + numberLabel(azimuth) + ".json");
      Reference ref;
      if (!cache_file.empty() && fs::exists(cache_file)) {
        ref = fromJson(nlohmann::json::parse(std::ifstream(cache_file)));
      } else {
        ref = computeReference(scene);
        ref.view_s = ref_view_s;
        if (!cache_file.empty()) std::ofstream(cache_file) << toJson(ref).dump(1) << "\n";
      }
      if (references_only) continue;
      auto accurateKey = [&](LonLat d) {
        const glm::dvec3 l = worldFromEye(ref_view.frame, eyeVectorFromLonLat(d));
        return evaluateKeyLight(ref_view, accurateIlluminance(ref_view, ref_model, l), l,
                                KeyObjectiveOptions::defaults())
            .key;
      };
      RayCastSettings rs;
      rs.width = rs.height = 512;
      const LightingSettings lighting = scene.scene.lighting;
      const Picture ref_pic = pictureOf(renderFrame(scene.cv, scene.grid(128), scene.camera, ref.rig, rs, lighting));
      writeImage8(fs::path(out_dir) / (name + "_az" + numberLabel(azimuth) + "_reference.png"), 512, 512, 3,
                  ref_pic.rgb);
      const std::vector<double> ref_luma = luma8(ref_pic);
      {  // The reference as a row of its own (accurate planner, errors 0 by definition).
        Row r;
        r.volume = name, r.azimuth = azimuth;
        r.setting.series = "reference", r.setting.value = 7, r.setting.accurate = true;
        // Its own settings (computeReference), not the simplified defaults.
        r.setting.key_n = 7, r.setting.accessory_n = 5, r.setting.aperture_deg = 60.0, r.setting.coarse_n = 0;
        r.setting.accurate_check = 0, r.setting.accurate_climb = false;
        r.plan.rig = ref.rig, r.plan.key = ref.rig[0], r.plan.light_volume = 128;
        r.plan.view_s = ref.view_s, r.plan.key_s = ref.key_s, r.plan.fill_s = ref.fill_s,
        r.plan.detail_s = ref.detail_s;
        csv << csvLine(r) << "\n";
      }
      // Repeats round-robin over the settings, so that a change of the machine's load
      // (shared cores) spreads over all settings instead of biasing a few. The accurate
      // key searches (tens of seconds each) run once.
      std::vector<std::vector<Plan>> plans(settings.size());
      for (int k = 0; k < repeats; ++k)
        for (std::size_t i = 0; i < settings.size(); ++i)
          if (k == 0 || !settings[i].accurate) plans[i].push_back(planOnce(scene, settings[i]));
      for (std::size_t i = 0; i < settings.size(); ++i) {
        const Setting& s = settings[i];
        std::vector<double> totals;
        for (const auto& p : plans[i]) totals.push_back(p.total());
        // The plan of median time (plans are deterministic: every repeat gives the same rig),
        // its parts scaled to the median where that is the mean of two.
        const double m = median(totals);
        std::size_t mid = 0;
        for (std::size_t k = 0; k < totals.size(); ++k)
          if (std::abs(totals[k] - m) < std::abs(totals[mid] - m)) mid = k;
        Row r;
        r.volume = name, r.azimuth = azimuth, r.setting = s, r.plan = plans[i][mid];
        const double f = m / r.plan.total();
        r.plan.view_s *= f, r.plan.basis_s *= f, r.plan.key_s *= f, r.plan.fill_s *= f, r.plan.detail_s *= f;
        r.plan.total_min = *std::min_element(totals.begin(), totals.end());
        r.plan.total_max = *std::max_element(totals.begin(), totals.end());
        r.plan.repeats = static_cast<int>(totals.size());
        r.key_angle = angleDeg(r.plan.key.direction, ref.rig[0].direction);
        r.regret = ref.best != 0.0 ? 1.0 - accurateKey(r.plan.key.direction) / ref.best : 0.0;
        const Picture pic = pictureOf(renderFrame(scene.cv, scene.grid(128), scene.camera, r.plan.rig, rs, lighting));
        r.mad = meanAbsDiff(pic, ref_pic);
        r.ssim = bench::ssim(luma8(pic), ref_luma, 512, 512);
        csv << csvLine(r) << "\n" << std::flush;
        std::fprintf(stderr,
                     "%s az %g %-24s %5g: plan %.3f s, key %.2f deg, regret %.4f, MAD %.2f, SSIM %.4f (%.0f s)\n",
                     name.c_str(), azimuth, s.series.c_str(), s.value, r.plan.total(), r.key_angle, r.regret, r.mad,
                     r.ssim, since(start));
        rows.push_back(r);
      }
    }
  }
  csv.close();
  if (references_only) return 0;
  if (fs::absolute(csv_file) != fs::absolute(fs::path(out_dir) / "speed-accuracy.csv"))
    fs::copy_file(csv_file, fs::path(out_dir) / "speed-accuracy.csv", fs::copy_options::overwrite_existing);
  writeCharts(rows, image_dir, subtitle);
  std::fprintf(stderr, "done in %.0f s\n", since(start));
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
