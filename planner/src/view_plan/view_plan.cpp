#include <keylight/planner/scene_budget.h>
#include <keylight/planner/view_phases.h>
#include <keylight/planner/view_plan.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

constexpr double kRad = std::numbers::pi / 180.0;

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The translucent margin of the planner's view samples (view_context.h).
constexpr double kTranslucentMarginVoxels = 1.5;

ViewContextSettings viewSettings(const PlannerScene& scene, const PlanSettings& s) {
  const double step = s.view_sample_step > 0.0 ? s.view_sample_step : scene.scene().render.sample_step;
  return ViewContextSettings{s.view_size, s.view_size, step, kTranslucentMarginVoxels};
}

SearchMode accessoryModeOf(const PlanSettings& s) { return s.accessory_mode.value_or(s.mode); }

LightingModel lightingModel(const PlannerScene& scene, const PlanSettings& s, int resolution) {
  const Scene& sc = scene.scene();
  return LightingModel{&scene.extinction(resolution), sc.lighting.cone_aperture, sc.lighting.lookup_offset_cells,
                       s.basis_aperture, s.slice_engine.get()};
}

AccessoryOptions accessoryOptions(const PlanSettings& s) {
  AccessoryOptions options = s.accessory_options;
  options.local = s.objectiveOptions().local;
  return options;
}

// The accessory stage on one view: the simplified way from its basis, the accurate way
// with a light volume per candidate.
AccessoryResult planAccessories(const ViewContext& view, const LightingModel& model, const BasisIlluminance* basis,
                                const Light& key, const PlanSettings& s) {
  const SphericalGrid grid = accessoryLightGrid(s.accessory_n);
  if (accessoryModeOf(s) == SearchMode::Simplified)
    return planAccessoryLightsSimplified(view, *basis, key, grid, accessoryOptions(s), s.normal_table_size);
  const IlluminanceSource illuminance = [&](LonLat direction) {
    return accurateIlluminance(view, model, worldFromEye(view.frame, eyeVectorFromLonLat(direction)));
  };
  const std::vector<float> key_ill = illuminance(key.direction);
  return planAccessoryLights(view, key, key_ill, illuminance, grid, accessoryOptions(s));
}

}  // namespace

int PlanSettings::resolvedCoarseN() const {
  const int coarse = coarse_n >= 0                  ? coarse_n
                     : mode == SearchMode::Accurate ? kDefaultAccurateCoarseN
                                                    : kDefaultCoarseN;
  return whole_slice || coarse >= key_n ? 0 : coarse;
}

KeySearchSettings PlanSettings::keySearchSettings() const {
  const int coarse = resolvedCoarseN();
  KeySearchSettings search = coarse > 0 ? KeySearchSettings::coarseToFine(coarse) : KeySearchSettings{};
  search.simplified.normal_table_size = normal_table_size;
  search.accurate_check = accurate_check;
  search.accurate_climb = accurate_climb;
  const double separation_deg = check_separation >= 0.0 ? check_separation / kRad
                                : phases > 1            ? kPhaseCheckSeparationDeg
                                                        : 0.0;
  search.check_separation = separation_deg * kRad;
  search.check_correction_rounds = check_rounds >= 0 ? check_rounds : phases > 1 ? 0 : checkCorrectionRoundsFor(coarse);
  search.slice_engine = slice_engine.get();
  return search;
}

KeyObjectiveOptions PlanSettings::objectiveOptions() const {
  if (objective) return *objective;
  return literal ? KeyObjectiveOptions::literal() : KeyObjectiveOptions::defaults();
}

void validatePlanSettings(const PlanSettings& s) {
  auto fail = [](const std::string& what) { throw std::invalid_argument("plan settings: " + what); };
  if (s.key_n < 1 || s.key_n > 9) fail("key_n must be in [1, 9], got " + std::to_string(s.key_n));
  if (s.accessory_n < 1 || s.accessory_n > 8)
    fail("accessory_n must be in [1, 8], got " + std::to_string(s.accessory_n));
  if (s.coarse_n < -1 || s.coarse_n > 9) fail("coarse_n must be -1 (default), 0 (every node) or in [1, 9]");
  if (!(s.basis_aperture > 0.0 && s.basis_aperture <= std::numbers::pi))
    fail("basis_aperture must be in (0, 180] degrees");
  if (s.accurate_check < 0) fail("accurate_check must be >= 0");
  if (!(s.check_separation < 0.0 || (std::isfinite(s.check_separation) && s.check_separation <= std::numbers::pi)))
    fail("check_separation must be in [0, 180] degrees (or negative for the default)");
  if (s.view_size < 16 || s.view_size > 1024)
    fail("view_size must be in [16, 1024], got " + std::to_string(s.view_size));
  if (s.phases < 1 || s.phases > 16) fail("phases must be in [1, 16], got " + std::to_string(s.phases));
  if (s.light_volume < 0 || s.light_volume == 1 || s.light_volume > 1024)
    fail("light_volume must be 0 (from the scene) or in [2, 1024]");
  if (s.normal_table_size < 2 || s.normal_table_size > 1024) fail("normal_table_size must be in [2, 1024]");
  if (!(s.view_sample_step >= 0.0 && s.view_sample_step <= 64.0)) fail("view_sample_step must be in [0, 64] voxels");
}

struct PlannerScene::GridCache {
  std::mutex mutex;
  std::map<int, std::unique_ptr<ExtinctionGrid>> by_resolution;
};

std::shared_ptr<PlannerScene::GridCache> PlannerScene::makeGridCache() { return std::make_shared<GridCache>(); }

PlannerScene::PlannerScene(const Scene& scene, const ClassifiedVolume& level, std::shared_ptr<GridCache> cache)
    : scene_(&scene), volume_(&level), cache_(cache ? std::move(cache) : makeGridCache()) {}

const ExtinctionGrid& PlannerScene::extinction(int resolution) const {
  if (shared_grid_ && resolution == shared_resolution_) return *shared_grid_;
  std::lock_guard<std::mutex> lock(cache_->mutex);
  std::unique_ptr<ExtinctionGrid>& grid = cache_->by_resolution[resolution];
  if (!grid) grid = std::make_unique<ExtinctionGrid>(buildExtinctionGrid(*volume_, resolution));
  return *grid;
}

void PlannerScene::shareExtinction(int resolution, const ExtinctionGrid& grid) {
  shared_resolution_ = resolution;
  shared_grid_ = &grid;
}

std::vector<Light> ViewPlan::rig() const {
  std::vector<Light> lights = {key};
  for (const auto& f : accessories.fills) lights.push_back(f.light);
  for (const auto& d : accessories.details) lights.push_back(d.light);
  return lights;
}

int planLightVolumeResolution(const PlannerScene& scene, const Camera& camera, const PlanSettings& s) {
  const int scene_resolution = scene.scene().lighting.light_volume_resolution;
  if (s.light_volume > 0) return s.light_volume;
  if (s.mode == SearchMode::Accurate) return scene_resolution;
  return plannerLightVolumeResolution(scene.volume(), camera, s.view_size, scene_resolution);
}

ViewPlan planView(const PlannerScene& scene, const Camera& camera, const PlanSettings& s,
                  const ProgressCallback& progress) {
  validatePlanSettings(s);
  ViewPlan plan;
  plan.light_volume = planLightVolumeResolution(scene, camera, s);
  const LightingModel model = lightingModel(scene, s, plan.light_volume);
  auto t = std::chrono::steady_clock::now();
  const std::vector<ViewContext> views = makePhaseViews(scene.volume(), camera, viewSettings(scene, s), s.phases);
  plan.view_seconds = secondsSince(t);
  t = std::chrono::steady_clock::now();
  std::vector<BasisIlluminance> bases;
  if (s.mode == SearchMode::Simplified || accessoryModeOf(s) == SearchMode::Simplified)
    bases = basisIlluminance(views, model, s.basis_layout);
  plan.basis_seconds = secondsSince(t);

  KeySearchSettings search = s.keySearchSettings();
  // The check evaluates the objective the accurate planner maximizes: on the scene's own
  // light volumes (no finer than kMaxCheckLightVolume), which the basis may be coarser
  // than (docs/speed-accuracy.md).
  const int check_resolution = checkLightVolumeResolution(scene.scene().lighting.light_volume_resolution);
  LightingModel check_model = model;
  if (s.mode == SearchMode::Simplified && s.accurate_check > 0 && !s.check_on_basis_grid &&
      plan.light_volume != check_resolution) {
    check_model = lightingModel(scene, s, check_resolution);
    search.accurate_check_model = &check_model;
  }
  const SphericalGrid grid = keyLightGrid(s.key_n);
  const KeyObjectiveOptions options = s.objectiveOptions();
  t = std::chrono::steady_clock::now();
  plan.slice = searchKeyLight(views, model, grid, options, s.mode, search, progress,
                              s.mode == SearchMode::Simplified ? std::span<const BasisIlluminance>(bases)
                                                               : std::span<const BasisIlluminance>());
  plan.search_seconds = secondsSince(t);
  plan.key_seconds = plan.view_seconds + plan.basis_seconds + plan.search_seconds;
  plan.key = Light{grid.node(plan.slice.best), 1.0, LightRole::Key};
  plan.key_terms = plan.slice.terms[plan.slice.best];
  for (const auto& [node, terms] : plan.slice.accurate_checked)
    if (node == plan.slice.best) plan.key_terms = terms, plan.key_terms_accurate = true;

  if (s.accessories)
    plan.accessories = planAccessories(views[0], model, bases.empty() ? nullptr : &bases[0], plan.key, s);
  return plan;
}

AccessoryResult planAccessoriesForKey(const PlannerScene& scene, const Camera& camera, const Light& key,
                                      const PlanSettings& s) {
  validatePlanSettings(s);
  const LightingModel model = lightingModel(scene, s, planLightVolumeResolution(scene, camera, s));
  const ViewContext view = makeViewContext(scene.volume(), camera, viewSettings(scene, s));
  BasisIlluminance basis;
  if (accessoryModeOf(s) == SearchMode::Simplified) basis = basisIlluminance(view, model, s.basis_layout);
  return planAccessories(view, model, &basis, key, s);
}

std::vector<float> checkedLandscape(const KeySlice& slice) {
  std::vector<float> out = slice.value;
  if (slice.accurate_checked.empty()) return out;
  std::vector<float> simplified(slice.value.size(), std::numeric_limits<float>::quiet_NaN());
  for (std::size_t i = 0; i < slice.value.size(); ++i)
    if (slice.evaluated.empty() || slice.evaluated[i]) simplified[i] = slice.value[i];
  std::vector<std::pair<int, double>> accurate;
  for (const auto& [node, terms] : slice.accurate_checked) accurate.emplace_back(node, terms.key);
  if (const auto fit = fitCheckCorrection(slice.grid, simplified, accurate)) {
    const auto& c = *fit;
    for (int i = 0; i < slice.grid.size(); ++i) {
      const glm::dvec3 l = slice.grid.eyeVector(i);
      out[i] = static_cast<float>(out[i] * std::exp(c[0] + c[1] * l.x + c[2] * l.y + c[3] * l.z));
    }
  }
  float best_checked = -std::numeric_limits<float>::infinity();
  for (const auto& [node, terms] : slice.accurate_checked)
    best_checked = std::max(best_checked, static_cast<float>(terms.key));
  // Strictly below the best checked value, so that the maximum is the check's choice.
  const float cap = std::nextafter(best_checked, -std::numeric_limits<float>::infinity());
  std::vector<std::uint8_t> checked(out.size(), 0);
  for (const auto& [node, terms] : slice.accurate_checked) checked[node] = 1;
  for (std::size_t i = 0; i < out.size(); ++i)
    if (!checked[i] && std::isfinite(out[i])) out[i] = std::min(out[i], cap);
  for (const auto& [node, terms] : slice.accurate_checked) out[node] = static_cast<float>(terms.key);
  return out;
}

}  // namespace keylight
