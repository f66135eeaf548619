#pragma once
// The straightforward evaluations that the planner's fast paths are held to, bit for bit:
// test oracles, not part of the library. Each calls the planner's one definition of every
// formula (planner/src/kernels/) and differs from the fast path only in organisation (no
// early stop of the shadow march, no lanes, no caches, no shared parts between
// candidates), so a difference in a value is a fault of the fast path's organisation.
//
// Built into keylight_reference_planner (tests/CMakeLists.txt), which the planner tests
// and keylight_bench_plan_speed --check link.

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/spherical_grid.h>

#include <span>

namespace keylight {

// SimplifiedEvaluator::evaluate() by the straightforward evaluation of the same tables:
// every pixel of the image in scan order, the shadow march over the whole depth buffer
// without the early stop, one basis at a time.
// How many steps the shadow marches of one direction take (every contour pixel's, as the
// evaluator marches them): with the evaluator's early stop (the wedge maps), without any
// stop, and with an oracle's stop, one step after the last at which a caster could still
// be met (the ray within the caster window's front bound, ez >= seen - tolerance, after it
// left its surface); no exact stop rule can stop a ray earlier than the oracle, so the
// oracle's count bounds what any exact early stop can save.
struct MarchCensus {
  long long rays = 0, hits = 0;
  long long steps_early_stop = 0, steps_no_stop = 0, steps_oracle = 0;
};

class SimplifiedEvaluatorReference {
 public:
  static KeyLightTerms evaluate(const SimplifiedEvaluator& evaluator, LonLat direction);
  static MarchCensus marchCensus(const SimplifiedEvaluator& evaluator, LonLat direction);

 private:
  // The terms (Eqs. 7, 8-9, 10) from the evaluator's tables, for the basis weights beta
  // (used: the bases with a weight) of the light le (eye frame) or l (world).
  static double localTerm(const SimplifiedEvaluator& e, const BasisWeights& beta, const int* used, int n_used,
                          const glm::dvec3& le);
  static double shadowTerm(const SimplifiedEvaluator& e, const BasisWeights& beta, const int* used, int n_used,
                           const glm::dvec3& l, int* pairs);
  static double aerialTerm(const SimplifiedEvaluator& e, const BasisWeights& beta, const int* used, int n_used,
                           const glm::dvec3& l, int* pixels);
};

inline KeyLightTerms evaluateSimplifiedReference(const SimplifiedEvaluator& evaluator, LonLat direction) {
  return SimplifiedEvaluatorReference::evaluate(evaluator, direction);
}

// planAccessoryLights() and planAccessoryLightsSimplified() with the straightforward
// search of each stage: every candidate direction and intensity evaluated on its own
// (Eqs. 11-16 element by element, weightedPearson for S), nothing shared between
// candidates or rounds. The problems (elements, weights) are the library's.
AccessoryResult planAccessoryLightsReference(const ViewContext& view, const Light& key, std::span<const float> key_ill,
                                             const IlluminanceSource& illuminance, const SphericalGrid& grid,
                                             const AccessoryOptions& options);
AccessoryResult planAccessoryLightsSimplifiedReference(const ViewContext& view, const BasisIlluminance& basis,
                                                       const Light& key, const SphericalGrid& grid,
                                                       const AccessoryOptions& options, int normal_table_size = 64);

}  // namespace keylight
