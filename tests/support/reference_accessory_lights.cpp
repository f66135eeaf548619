// The reference of the accessory-light searches (reference_planner.h): the library's
// problems (planAccessoryLights*With, planner/src/accessories/accessory_stages.h) searched the
// straightforward way, every candidate direction and intensity on its own. Built as
// accessory_lights.cpp is, -fno-math-errno -ffp-contract=off (tests/CMakeLists.txt), so
// that the formulas of planner/src/kernels/ round here as they do in the library.

#include "reference_planner.h"

#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include "accessories/accessory_stages.h"
#include "kernels/accessory_terms.h"

#include <vector>

namespace keylight {
namespace {

using namespace accessory;

// Section 4.2: fill lights one at a time, each candidate's terms by FillState::terms.
FillOutcome referenceFills(const FillProblem& fp, const ElementIlluminance& source, const SphericalGrid& grid,
                           const AccessoryOptions& options, double key_intensity) {
  FillState state(fp, options);
  FillOutcome out;
  out.without = state.terms(nullptr, 0.0);
  const StageRounds rounds = runStageRounds(
      options.max_fill_lights, out.without, options,
      [&](const std::vector<glm::dvec3>& taken) {
        return bestCandidate(grid, taken, [&](int d) {
          const LonLat dir = grid.node(d);
          const std::vector<float> ill = source(dir);
          AccessoryStep step{{dir, 0.0, LightRole::Fill}, {0.0, 0.0, -1.0}};
          for (double I : options.fill_intensities) {
            const AccessoryTerms t = state.terms(&ill, I);
            if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Fill}, t};
          }
          return step;
        });
      },
      [&](const AccessoryStep& best) {
        state.add(source(best.light.direction), best.light.intensity / key_intensity);
      });
  finishFillOutcome(rounds, state, out);
  return out;
}

// A candidate detail light over the problem's elements, computed afresh: its ratio per
// element of Eq. 15's scope and its unit-intensity Eq. 16 vector per element.
struct Candidate {
  std::vector<float> ratio;     // per attached element
  std::vector<glm::dvec2> vec;  // per element
};
Candidate candidateOf(const DetailState& state, const ViewContext& view, LonLat dir, const LocalShapeReading& reading) {
  const DetailProblem& dp = state.dp;
  const std::size_t n = dp.normal.size();
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(dir));
  std::vector<float> ratio(n);
  Candidate c{std::vector<float>(state.attached.size()), std::vector<glm::dvec2>(n)};
  for (std::size_t i = 0; i < n; ++i)
    detailCandidateElement(dp.normal[i], tangentEye(dp.normal[i], dp.to_eye[i]), l, reading, &ratio[i], &c.vec[i]);
  for (std::size_t j = 0; j < state.attached.size(); ++j) c.ratio[j] = ratio[state.attached[j]];
  return c;
}

// Eqs. 14-16 for one candidate (null: none) at one intensity, S by weightedPearson.
AccessoryTerms detailTerms(const DetailState& state, const Candidate* c, double intensity) {
  AccessoryTerms t;
  const double total = kernels::rigIntensity(state.detail_intensity, intensity);
  const std::vector<double> y = state.ratioAfter(c ? c->ratio.data() : nullptr, intensity, total);
  t.strength = weightedPearson(state.strengthX(), y, state.strengthWeights());             // Eq. 15
  t.perceptibility = state.perceptibility(c ? c->vec.data() : nullptr, intensity, total);  // Eq. 16 with w_detail
  t.value = kernels::detailObjective(t.strength, t.perceptibility);                        // Eq. 14
  return t;
}

// Section 4.3: detail lights one at a time, given the key and the fills.
std::vector<AccessoryStep> referenceDetails(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
                                            const AccessoryOptions& options, double key_intensity,
                                            AccessoryTerms* without) {
  DetailState state(dp, options);
  *without = detailTerms(state, nullptr, 0.0);
  const StageRounds rounds = runStageRounds(
      options.max_detail_lights, *without, options,
      [&](const std::vector<glm::dvec3>& taken) {
        return bestCandidate(grid, taken, [&](int d) {
          const LonLat dir = grid.node(d);
          const Candidate c = candidateOf(state, view, dir, options.local);
          AccessoryStep step{{dir, 0.0, LightRole::Detail}, {0.0, 0.0, -1.0}};
          for (double I : options.detail_intensities) {
            const AccessoryTerms t = detailTerms(state, &c, I);
            if (t.value > step.terms.value) step = {{dir, I * key_intensity, LightRole::Detail}, t};
          }
          return step;
        });
      },
      [&](const AccessoryStep& best) {
        const Candidate c = candidateOf(state, view, best.light.direction, options.local);
        state.add(c.ratio.data(), c.vec, best.light.intensity / key_intensity);
      });
  return rounds.placed;
}

constexpr StageSearches kReferenceSearches{referenceFills, referenceDetails};

}  // namespace

AccessoryResult planAccessoryLightsReference(const ViewContext& view, const Light& key, std::span<const float> key_ill,
                                             const IlluminanceSource& illuminance, const SphericalGrid& grid,
                                             const AccessoryOptions& options) {
  return planAccessoryLightsWith(kReferenceSearches, view, key, key_ill, illuminance, grid, options);
}

AccessoryResult planAccessoryLightsSimplifiedReference(const ViewContext& view, const BasisIlluminance& basis,
                                                       const Light& key, const SphericalGrid& grid,
                                                       const AccessoryOptions& options, int normal_table_size) {
  return planAccessoryLightsSimplifiedWith(kReferenceSearches, view, basis, key, grid, options, normal_table_size);
}

}  // namespace keylight
