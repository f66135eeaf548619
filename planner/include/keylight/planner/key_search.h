#pragma once
// Exhaustive key-light search over the eye-frame grid (sections 4.1 and 4.4;
// docs/objectives.md, "Coordinates of a light direction": longitude [0, pi], latitude
// [0, pi/3], step pi / 2^n): the objective
// slice C_key(lon, lat) and its maximum, accurate or simplified.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/planner/spherical_grid.h>

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <utility>
#include <vector>

namespace keylight {

enum class SearchMode { Accurate, Simplified };

// Called with (candidates done, total) from the calling thread's point of view; may be
// called from worker threads, so it must be thread-safe.
using ProgressCallback = std::function<void(int, int)>;

struct KeySlice {
  SphericalGrid grid;
  std::vector<float> value;          // C_key per node (index = lat_index * lon_count + lon_index)
  std::vector<KeyLightTerms> terms;  // every term per node
  int best = -1;                     // argmax of value (over the evaluated nodes)
  double seconds = 0.0;
  // Per node: 1 where value and terms are the objective's own, 0 where the coarse-to-fine
  // search filled them in by interpolation of its coarse slice (all 1 for the exhaustive
  // search). evaluations: how many times the objective ran (nodes that are the same
  // direction, the pole row, share one evaluation).
  std::vector<std::uint8_t> evaluated;
  int evaluations = 0;
  // Simplified mode with KeySearchSettings::accurate_check > 0: the nodes the accurate
  // objective was evaluated at (the simplified maxima checked, then the climb), with
  // their accurate terms, in evaluation order; `best` is the best of them. Empty otherwise.
  std::vector<std::pair<int, KeyLightTerms>> accurate_checked;
  double accurate_check_seconds = 0.0;  // the part of `seconds` the check took
};

// How the key grid is searched (section 5.3 evaluates every node; the coarse-to-fine rule
// models no more of the slice than its maxima need, measured in docs/speed-accuracy.md).
//
// coarse_n > 0: coarse-to-fine. The coarse grid has step pi / 2^coarse_n over the same
// bounds; its nodes are fine-grid nodes (every 2^(n - coarse_n)-th one, spherical_grid.h),
// evaluated as such, so their values are the exhaustive slice's. The `refine_maxima` best
// local maxima of the coarse slice (8-neighbourhood) are refined: every fine node within
// `refine_radius` coarse steps of one is evaluated, and while the best node of a window
// lies on its edge (not the grid's edge) that side grows by one coarse step, since the
// peak then lies outside; a window that reaches the coarse grid's last row also takes in
// the fine rows beyond it (the key grid's rim, 56.25 to 59.06 deg at n = 4 -> 7, which
// no coarse node samples and where optima often are). Why this is enough: the optimum of
// a landscape that is smooth at the scale of a coarse step lies within a coarse step of
// one of its best coarse maxima; the shared volumes' landscapes have few broad basins
// (docs/stability.md); on most views of the speed-accuracy chart it finds the exhaustive
// optimum, elsewhere a peak a few percent below it, and with the accurate check after it
// the two searches tie against the accurate reference (docs/speed-accuracy.md, "The
// shortcuts", has the current counts). It is a heuristic, not a bound: a narrow peak
// between coarse nodes can be missed, which is why the exhaustive search stays the
// default of the signature without settings. The nodes not evaluated get the bilinear
// interpolation of the coarse slice, so the slice remains a landscape over the whole grid
// (e.g. for the animation DP, which needs every node); `evaluated` says which values are exact.
struct KeySearchSettings {
  SimplifiedSettings simplified;  // the simplified evaluator's tables
  int coarse_n = 0;               // 0: exhaustive; else < the grid's n
  int refine_maxima = 3;          // coarse local maxima refined, best first
  int refine_radius = 1;          // refinement window half-width, coarse steps
  int max_window_growth = 8;      // growth steps per window at most (then it stops)

  // Simplified mode only: the accurate check of the simplified optimum. The
  // `accurate_check` best local maxima of the simplified slice (8-neighbourhood, over the
  // evaluated nodes, best first) are evaluated with the accurate objective (a light volume
  // each, the render cone), and the best of them by that objective becomes `best`; with
  // `accurate_climb`, steepest ascent of the accurate objective on the grid from there
  // (the 8 neighbours per step, at most `max_climb_steps`). Why: the simplified
  // landscape's peaks are where the accurate one's are, but near-tied peaks far apart can
  // swap their order under the interpolation (docs/accuracy.md: chest_ct_lidc, aneurism,
  // boston_teapot), and a handful of accurate evaluations settles which is higher. It
  // costs one light volume per evaluation. 0: off (the paper's section 5).
  int accurate_check = 0;
  bool accurate_climb = false;
  int max_climb_steps = 16;
  // Then `check_correction_rounds` corrected rounds: fit log(accurate / simplified) over
  // the nodes checked so far as c0 + c . l (l the eye vector; the sphere's harmonics of
  // degree 0 and 1), rank the simplified maxima by the corrected values, evaluate the
  // `check_correction_candidates` best not yet checked, and climb from the best of them
  // when it beats `best`. Why: on a plateau of near-ties the simplified landscape's lean
  // (it lies 1.7-6.6 % below the accurate one over chest_ct_lidc's, more toward one side)
  // can hide the accurate peak in a basin none of the best simplified maxima is in; the
  // lean is smooth, and the checked nodes measure it. Every round only adds candidates,
  // so `best` never gets worse by the accurate objective. 0: off.
  int check_correction_rounds = 0;
  int check_correction_candidates = 3;
  // The checked maxima lie at least this far apart (radians; greedy, best first: a
  // maximum within it of a better one is passed over). 0: the best ones whatever their
  // places; on the n = 7 grid the best six are then often bumps of one peak.
  double check_separation = 0.0;
  // The lighting model of the check (null: the search's own). `keylight plan` gives the
  // basis light volumes the scene-derived resolution (plannerLightVolumeResolution) and
  // the check the scene's own, the renderer's and the accurate planner's, so that the
  // check climbs the objective the accurate planner maximizes (docs/speed-accuracy.md).
  // Must outlive the search.
  const LightingModel* accurate_check_model = nullptr;
  // The backend of the simplified objective's evaluations (slice_engine.h; null: the CPU
  // backend). Must outlive the search.
  const SliceEngine* slice_engine = nullptr;

  // Coarse-to-fine from coarse_n (kDefaultCoarseN below is `keylight plan`'s choice).
  static KeySearchSettings coarseToFine(int coarse_n) {
    KeySearchSettings s;
    s.coarse_n = coarse_n;
    return s;
  }
};

// `keylight plan`'s accurate check (docs/speed-accuracy.md "The accurate check"): the 6
// best simplified maxima, then the climb. The library's KeySearchSettings{} leaves it off
// (section 5's search alone), as it leaves the coarse-to-fine search off.
inline constexpr int kDefaultAccurateCheck = 6;
inline constexpr bool kDefaultAccurateClimb = true;
// `keylight plan`'s corrected rounds after the check (3 candidates each; docs/accuracy.md,
// "The corrected rounds"), when the key search evaluates every node: on the eight shared
// volumes they bring chest_ct_lidc, where the check alone misses, to the accurate
// planner's key. After the coarse-to-fine search they find nothing new on any of the
// eight (the basins it did not refine have only coarse nodes to rank) at 1.3-1.5x the
// plan time, so there the default is 0 (checkCorrectionRoundsFor).
inline constexpr int kDefaultCheckCorrectionRounds = 4;
inline constexpr int checkCorrectionRoundsFor(int coarse_n) { return coarse_n > 0 ? 0 : kDefaultCheckCorrectionRounds; }

// `keylight plan`'s coarse grids (docs/speed-accuracy.md "The shortcuts"): n = 5 for the
// simplified search with the accurate check (on the speed-accuracy front; n = 4 is no
// faster beyond the timing noise and no closer to the accurate reference), n = 4 for the
// accurate search (the exhaustive accurate key on almost every view of the chart, in less
// time than the exhaustive accurate search at n = 6).
inline constexpr int kDefaultCoarseN = 5;
// `keylight plan --phases M`'s separation of the checked maxima (M > 1): on the mean
// objective over 16 phases the best six simplified maxima are often bumps of one peak;
// checking maxima at least one n = 4 step apart keeps the regret within 2 % on all eight
// shared volumes (worst 1.4 %, against 7.8 % without) against the accurate planner on the
// same phases (docs/accuracy.md, "Planning on the mean over sub-pixel phases"). On one
// view it does worse than the best six, so there it is 0.
inline constexpr double kPhaseCheckSeparationDeg = 11.25;
inline constexpr int kDefaultAccurateCoarseN = 4;

// basis: the view's 13-volume basis for the simplified mode (built here when null).
KeySlice searchKeyLight(const ViewContext& view, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const ProgressCallback& progress = {},
                        const BasisIlluminance* basis = nullptr);

// The same with search settings (the signature above is KeySearchSettings{}: exhaustive,
// default tables). The slice is the same for any thread count. Throws
// std::invalid_argument when coarse_n is not below the grid's n or the grid's step is not
// pi / 2^n.
KeySlice searchKeyLight(const ViewContext& view, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const KeySearchSettings& settings,
                        const ProgressCallback& progress = {}, const BasisIlluminance* basis = nullptr);

// The lean of the simplified landscape that the check's corrected rounds use: the
// least-squares fit of log(accurate / simplified) = c0 + c . l over the given nodes
// (`accurate`: node, accurate C_key; `simplified`: C_key per node, NaN where not
// evaluated; l the node's eye vector), with a ridge of 1e-3 on c, since the checked nodes
// often lie in one region where c alone is poorly fixed. Returns {c0, c.x, c.y, c.z};
// nothing when fewer than four nodes have positive values both ways.
std::optional<std::array<double, 4>> fitCheckCorrection(const SphericalGrid& grid, const std::vector<float>& simplified,
                                                        std::span<const std::pair<int, double>> accurate);

// The accurate objective of a set of views at one world direction (one view: its
// evaluateKeyLight): one light volume read at the stacked samples of all views (`stacked`:
// stackSamples(views), stacked here when null), each view's terms, and their mean
// (meanKeyLightTerms).
KeyLightTerms evaluateAccurateKeyLight(std::span<const ViewContext> views, const LightingModel& model,
                                       const glm::dvec3& to_light, const KeyObjectiveOptions& options,
                                       const StackedSamples* stacked = nullptr);

// The key light of a set of views that share one eye frame: the sub-pixel phases of one
// camera (view_phases.h), whose mean objective does not alias on the pixel grid as one
// view's does (docs/stability.md, section 4). Every node's terms are the mean of the views'
// (meanKeyLightTerms); the accurate mode and the check read one light volume per direction
// at all views' samples (StackedSamples), the simplified mode evaluates section 5's
// objective per view (one basis per view: `bases`, built here when empty, from one set of
// 13 light volumes). One view gives the single-view search's slice, bit for bit. Throws
// std::invalid_argument when there is no view, the eye frames differ or `bases` has
// another count than `views`.
KeySlice searchKeyLight(std::span<const ViewContext> views, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const KeySearchSettings& settings,
                        const ProgressCallback& progress = {}, std::span<const BasisIlluminance> bases = {});

}  // namespace keylight
