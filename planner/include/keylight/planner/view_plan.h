#pragma once
// Planning the lights of one view: the library's single entry point for `keylight plan`,
// each frame of `keylight animate` and every benchmark. A scene's planner inputs
// (PlannerScene) + a camera + PlanSettings -> the key slice, the key light, the fill and
// detail lights, and the time each stage took.
//
//   PlannerScene (the planner's volume level, its extinction grids by resolution)
//     --makePhaseViews--> the view(s)             (view_context.h, view_phases.h)
//     --basisIlluminance--> 13 basis light volumes (simplified mode; global_effects.h)
//     --searchKeyLight--> KeySlice, key           (key_search.h; Eqs. 1-10)
//     --planAccessoryLights[Simplified]--> fills, details (accessory_lights.h; Eqs. 11-16)
//
// A benchmark that wants another policy changes a field of PlanSettings; nothing outside
// this module assembles the stages.

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/scene.h>

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

namespace keylight {

// Every choice of the view planner, with its default. docs/speed-accuracy.md measures each
// default against its alternatives; docs/objectives.md says what each objective option is.
struct PlanSettings {
  SearchMode mode = SearchMode::Simplified;
  bool literal = false;  // the paper's objective read literally (KeyObjectiveOptions::literal)
  // The objective's readings (key_objective.h) when a study varies them; unset:
  // KeyObjectiveOptions::defaults(), or ::literal() with `literal`.
  std::optional<KeyObjectiveOptions> objective;
  // The fill and detail searches' options (accessory_lights.h); their local-shape readings
  // are always the objective's.
  AccessoryOptions accessory_options;
  int key_n = kDefaultKeyGridN;              // key grid step pi / 2^n
  int accessory_n = kDefaultAccessoryGridN;  // accessory grid step pi / 2^n
  // Coarse-to-fine key search from this coarse grid; 0: every node; -1: the mode's
  // default (kDefaultCoarseN simplified, kDefaultAccurateCoarseN accurate).
  int coarse_n = -1;
  // Evaluate every node of the key grid whatever coarse_n says (a landscape picture or a
  // slice file shows the objective's own values, never the coarse-to-fine interpolation).
  bool whole_slice = false;
  BasisLayout basis_layout = kDefaultBasisLayout;  // simplified mode
  double basis_aperture = kDefaultBasisAperture;   // simplified mode, radians
  // The accurate check of the simplified maxima (KeySearchSettings::accurate_check).
  int accurate_check = kDefaultAccurateCheck;
  bool accurate_climb = kDefaultAccurateClimb;
  // KeySearchSettings::check_separation in radians; < 0: kPhaseCheckSeparationDeg when
  // phases > 1, else 0.
  double check_separation = -1.0;
  // KeySearchSettings::check_correction_rounds; < 0: checkCorrectionRoundsFor the search
  // (0 with phases > 1).
  int check_rounds = -1;
  int view_size = 128;  // the planner's square image (pixels per side)
  // The key planned on the mean objective over phases x phases sub-pixel offsets of the
  // camera (view_phases.h); the accessory lights on the camera's own view.
  int phases = 1;
  // The simplified planner's basis light-volume resolution; 0: plannerLightVolumeResolution.
  // The accurate planner and the check read the scene's own resolution.
  int light_volume = 0;
  // The accurate check on the basis light volumes instead of the scene's own (cheaper,
  // and a different objective from the accurate planner's; measured in
  // docs/speed-accuracy.md).
  bool check_on_basis_grid = false;
  // The simplified evaluator's normal table, bins per side (section 5; KeySearchSettings::simplified).
  int normal_table_size = 64;
  // The planner's view is marched at this step in voxels of the level it reads; 0: the
  // scene's sample_step.
  double view_sample_step = 0.0;
  bool accessories = true;  // plan the fill and detail lights after the key
  // The accessory search's mode; unset: the key's (an accurate accessory search renders a
  // light volume per candidate and intensity: 10-55 s per view).
  std::optional<SearchMode> accessory_mode;

  // The backend of the simplified objective's slices (slice_engine.h): where the key
  // search runs, not what it computes (the OpenCL backend's terms equal the CPU's to
  // rounding). Null: the CPU backend.
  std::shared_ptr<const SliceEngine> slice_engine;
  static PlanSettings defaults() { return {}; }

  // The settings resolved: the coarse grid actually used (0: every node), and the key
  // search's settings (without the check's lighting model, which needs the scene).
  int resolvedCoarseN() const;
  KeySearchSettings keySearchSettings() const;
  KeyObjectiveOptions objectiveOptions() const;
};

// Throws std::invalid_argument naming the first field outside its domain.
void validatePlanSettings(const PlanSettings& settings);

// What planning any view of one scene shares: the scene's lighting and sampling, the
// planner's level of the volume classified (plannerVolumeLevel), and the extinction grids
// the planner sweeps its light volumes through, built from that level once per resolution
// and kept in a cache (safe to use from several threads). The scene and the level must
// outlive the object.
class PlannerScene {
 public:
  struct GridCache;  // the grids built so far, by resolution; shared by copies
  static std::shared_ptr<GridCache> makeGridCache();

  // cache: grids built by an earlier PlannerScene of the same scene and level (for
  // example every frame of an animation); empty: a cache of its own.
  PlannerScene(const Scene& scene, const ClassifiedVolume& level, std::shared_ptr<GridCache> cache = {});

  const Scene& scene() const { return *scene_; }
  const ClassifiedVolume& volume() const { return *volume_; }
  // The extinction grid of the level at `resolution` (buildExtinctionGrid), built on first use.
  const ExtinctionGrid& extinction(int resolution) const;
  // Uses `grid` (buildExtinctionGrid of this level at `resolution` with every sweep axis,
  // e.g. the frames' own) instead of building another; it must outlive this object (the
  // cache does not keep it).
  void shareExtinction(int resolution, const ExtinctionGrid& grid);

 private:
  const Scene* scene_;
  const ClassifiedVolume* volume_;
  std::shared_ptr<GridCache> cache_;
  int shared_resolution_ = 0;
  const ExtinctionGrid* shared_grid_ = nullptr;
};

struct ViewPlan {
  KeySlice slice;  // C_key over the key grid; slice.best is the key's node
  Light key;
  KeyLightTerms key_terms;          // the key's terms: the accurate objective's where the check evaluated it
  bool key_terms_accurate = false;  // simplified mode: whether key_terms are the accurate objective's
  AccessoryResult accessories;      // empty when PlanSettings::accessories is off
  int light_volume = 0;             // the basis light-volume resolution used
  // Stage times: the view(s), the basis light volumes, the key search; key_seconds is
  // their sum. The accessory stages' are in accessories.
  double view_seconds = 0.0, basis_seconds = 0.0, search_seconds = 0.0, key_seconds = 0.0;

  std::vector<Light> rig() const;  // key, fills, details
};

// The basis light-volume resolution planView uses for this camera.
int planLightVolumeResolution(const PlannerScene& scene, const Camera& camera, const PlanSettings& settings);

// Plans one view. progress reports the key search's candidates (key_search.h). The result
// is the same for any thread count. Throws std::invalid_argument for bad settings.
ViewPlan planView(const PlannerScene& scene, const Camera& camera, const PlanSettings& settings,
                  const ProgressCallback& progress = {});

// The fill and detail lights of a view for a given key (the animation's key comes from its
// path, not from this view's slice); the accessory stage of planView.
AccessoryResult planAccessoriesForKey(const PlannerScene& scene, const Camera& camera, const Light& key,
                                      const PlanSettings& settings);

// The key landscape with what the accurate check learnt folded in, on the accurate
// objective's scale: the simplified values turned by the check's fit of their lean
// (fitCheckCorrection), the checked nodes' accurate values, and no unchecked node above
// the best checked one (the check evaluated the landscape's best maxima; an estimate it
// did not verify may not outrank what it did). So its maximum is the key planView picks,
// and the animation's path solver, which reads it, agrees with `keylight plan` on every
// frame where the path is free. A slice without a check is returned as it is.
std::vector<float> checkedLandscape(const KeySlice& slice);

}  // namespace keylight
