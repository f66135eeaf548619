#pragma once
// The two stages of the accessory-light planner (sections 4.2, 4.3) as accessory_lights.cpp
// runs them, internal to the planner (not under include/): the problems each stage
// searches (its elements and their weights), the state a stage carries from round to
// round, the rules every search applies between rounds, and the seam through which
// tests/support runs the library's problems with its straightforward searches.
//
// Every translation unit that includes this header is compiled as accessory_lights.cpp
// is, -fno-math-errno -ffp-contract=off (see kernels/accessory_terms.h).

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include "kernels/accessory_terms.h"

#include <tbb/parallel_for.h>

#include <cstddef>
#include <functional>
#include <span>
#include <vector>

namespace keylight::accessory {

// The fill problem over some elements (samples or pixels): each with its visibility and
// the key light's Ill. A candidate gives one Ill per element.
struct FillProblem {
  std::vector<float> vis, ill_key;
};
using ElementIlluminance = std::function<std::vector<float>(LonLat)>;

// The detail problem over some elements (samples or normal-table bins): the weight of
// Eq. 15 (vis Ill / dIll), the weight of Eq. 16 (vis Ill / dL), the normal, the vector
// toward the eye, and the key light's ratio and Eq. 16 vector.
struct DetailProblem {
  std::vector<double> strength_weight, perceptibility_weight;
  std::vector<glm::dvec3> normal, to_eye;
  std::vector<float> ratio_key;
  std::vector<glm::dvec2> detail_key;
};

struct FillOutcome {
  std::vector<AccessoryStep> fills;
  AccessoryTerms without;
  AccessoryStop stop = AccessoryStop::MaxLights;
  AccessoryStep rejected{{}, {0.0, 0.0, -1.0}};
  std::vector<double> ill_after;  // per element, after the fills (normalised)
};

// Whether grid node i points where one of the lights already placed in this stage points
// (eye vectors; the latitude-0 row is one direction, the headlight). Such a candidate is
// not a new light but more intensity for an old one, which would let a stage stack lights
// beyond its intensity set (three 0.5 fills at the headlight make one of 1.5), so the
// search leaves it out.
inline bool alreadyTaken(const SphericalGrid& grid, int i, const std::vector<glm::dvec3>& taken) {
  const glm::dvec3 e = grid.eyeVector(i);
  for (const glm::dvec3& t : taken)
    if (glm::dot(e, t) > 1.0 - 1e-12) return true;
  return false;
}

template <class Evaluate>
AccessoryStep bestCandidate(const SphericalGrid& grid, const std::vector<glm::dvec3>& taken, const Evaluate& evaluate) {
  // Per direction the best intensity; then the first best direction in grid order, so the
  // choice does not depend on the thread count.
  std::vector<AccessoryStep> per_direction(grid.size());
  std::vector<char> skip(grid.size(), 0);
  for (int i = 0; i < grid.size(); ++i) skip[i] = alreadyTaken(grid, i, taken);
  tbb::parallel_for(0, grid.size(), [&](int i) {
    if (!skip[i]) per_direction[i] = evaluate(i);
  });
  AccessoryStep best{{}, {0.0, 0.0, -1.0}};
  bool found = false;
  for (int i = 0; i < grid.size(); ++i)
    if (!skip[i] && (!found || per_direction[i].terms.value > best.terms.value)) {
      best = per_direction[i];
      found = true;
    }
  return best;
}

inline bool worthAdding(const AccessoryTerms& before, const AccessoryTerms& after, const AccessoryOptions& o) {
  if (after.strength < o.min_strength) return false;
  if (before.value <= 0.0) return after.value > 0.0;
  return (after.value - before.value) / before.value >= o.min_gain;
}

// The rounds of one stage: in each, search_round(taken) gives the best candidate over the
// grid (bestCandidate, skipping `taken`, the eye vectors of the stage's lights so far);
// the stage stops after max_lights, or at the first best candidate that is not worth
// adding (its S below min_strength, or its gain below min_gain), else add(best) places
// it and the next round starts from its terms.
struct StageRounds {
  std::vector<AccessoryStep> placed;
  AccessoryStop stop = AccessoryStop::MaxLights;
  AccessoryStep rejected{{}, {0.0, 0.0, -1.0}};
};
template <class SearchRound, class Add>
StageRounds runStageRounds(int max_lights, const AccessoryTerms& without, const AccessoryOptions& options,
                           const SearchRound& search_round, const Add& add) {
  StageRounds out;
  AccessoryTerms current = without;
  std::vector<glm::dvec3> taken;  // eye vectors of the lights so far
  for (int added = 0; added < max_lights; ++added) {
    const AccessoryStep best = search_round(taken);
    if (!worthAdding(current, best.terms, options)) {
      out.stop = best.terms.strength < options.min_strength ? AccessoryStop::Strength : AccessoryStop::Gain;
      out.rejected = best;
      break;
    }
    add(best);
    out.placed.push_back(best);
    taken.push_back(eyeVectorFromLonLat(best.light.direction));
    current = best.terms;
  }
  return out;
}

// Section 4.2's state between rounds: Eq. 12's scope, Eq. 13's elements, and what the
// fills placed so far add (intensities relative to the key, 1).
struct FillState {
  const FillProblem& fp;
  std::vector<std::size_t> shadowed;  // Eq. 12's scope: Ill_key below the threshold
  bool p_over_scope = false;          // Eq. 13 over the scope (FillPerceptibilityScope::Shadowed)
  std::vector<double> fill_sum;       // sum_f I_f Ill_f
  double fill_intensity = 0.0;

  FillState(const FillProblem& problem, const AccessoryOptions& options)
      : fp(problem), fill_sum(problem.vis.size(), 0.0) {
    for (std::size_t i = 0; i < fp.vis.size(); ++i)
      if (fp.ill_key[i] < options.shadow_threshold) shadowed.push_back(i);
    // Eq. 13's elements: every one, or Eq. 12's scope (FillPerceptibilityScope).
    p_over_scope = options.fill_perceptibility_scope == FillPerceptibilityScope::Shadowed;
  }
  std::size_t pCount() const { return p_over_scope ? shadowed.size() : fp.vis.size(); }
  std::size_t pElement(std::size_t j) const { return p_over_scope ? shadowed[j] : j; }
  // Ill_key plus the fills' Ill so far at element i (not yet normalised).
  double before(std::size_t i) const { return fp.ill_key[i] + fill_sum[i]; }

  // The terms with the candidate's Ill (null: no candidate, intensity 0) at `intensity`,
  // the straightforward way: Eqs. 11-13 element by element, S by weightedPearson.
  AccessoryTerms terms(const std::vector<float>* candidate, double intensity) const {
    AccessoryTerms t;
    const double total = kernels::rigIntensity(fill_intensity, intensity);
    auto after = [&](std::size_t i) {
      return kernels::fillIlluminanceAfter(before(i), candidate ? intensity : 0.0, candidate ? (*candidate)[i] : 0.0,
                                           total);
    };
    std::vector<double> x(shadowed.size()), y(shadowed.size()), w(shadowed.size());
    for (std::size_t j = 0; j < shadowed.size(); ++j) {
      x[j] = fp.ill_key[shadowed[j]];
      y[j] = after(shadowed[j]);
      w[j] = fp.vis[shadowed[j]];
    }
    t.strength = weightedPearson(x, y, w);  // Eq. 12
    // Perceptibility in the image as rendered: the normalised Ill_after (the renderer
    // divides by the total intensity), so a fill that repeats the key changes nothing and
    // a fill never lowers P where its Ill is at least the key's.
    double num = 0.0, den = 0.0;
    for (std::size_t j = 0; j < pCount(); ++j) {
      const std::size_t i = pElement(j);
      num += kernels::fillPerceptibilityTerm(fp.vis[i], after(i));
      den += fp.vis[i];
    }
    t.perceptibility = kernels::fillPerceptibility(num, den);        // Eq. 13
    t.value = kernels::fillObjective(t.strength, t.perceptibility);  // Eq. 11
    return t;
  }

  // Places a fill of Ill `ill` at intensity I (relative to the key).
  void add(const std::vector<float>& ill, double I) {
    for (std::size_t i = 0; i < fill_sum.size(); ++i) fill_sum[i] += I * ill[i];
    fill_intensity += I;
  }

  // Per element, Ill after the fills, normalised by the rig's intensity.
  std::vector<double> illAfter() const {
    std::vector<double> out(fill_sum.size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = (fp.ill_key[i] + fill_sum[i]) / (1.0 + fill_intensity);
    return out;
  }
};

// What a candidate detail light gives at one element (normal n, the eye's part of its
// tangent angles `eye`): its diffuse ratio (Eq. 15) and its detailVector() at unit
// intensity (Eq. 16). An element without a normal (homogeneous) has ratio 1 and no
// vector; detailVector's attached-shadow gate is applied first (its vector is 0 whatever
// the angles).
inline void detailCandidateElement(const glm::dvec3& n, const TangentEye& eye, const glm::dvec3& l,
                                   const LocalShapeReading& reading, float* ratio, glm::dvec2* vec) {
  if (glm::dot(n, n) == 0.0) {
    *ratio = 1.0f;
    *vec = glm::dvec2(0.0);
    return;
  }
  *ratio = kernels::detailCandidateRatio(n, l);
  if (reading.gate_attached_shadow && glm::dot(n, l) <= 0.0) {
    *vec = glm::dvec2(0.0);
    return;
  }
  *vec = detailVector(tangentAngles(n, l, eye), 1.0, reading);
}

// The fill stage's rounds and final state as its outcome (the "without" terms are set
// before the rounds).
inline void finishFillOutcome(const StageRounds& rounds, const FillState& state, FillOutcome& out) {
  out.fills = rounds.placed;
  out.stop = rounds.stop;
  out.rejected = rounds.rejected;
  out.ill_after = state.illAfter();
}

// Section 4.3's state between rounds: Eq. 15's scope and what the detail lights placed so
// far add.
struct DetailState {
  const DetailProblem& dp;
  std::vector<std::size_t> attached;   // Eq. 15's scope: ratio_key below the threshold
  std::vector<double> detail_sum;      // sum_d I_d ratio_d (only the attached elements are read)
  std::vector<glm::dvec2> detail_vec;  // sum_d I_d detailVector_d
  double detail_intensity = 0.0;

  DetailState(const DetailProblem& problem, const AccessoryOptions& options)
      : dp(problem), detail_sum(problem.normal.size(), 0.0), detail_vec(problem.normal.size(), glm::dvec2(0.0)) {
    for (std::size_t i = 0; i < dp.normal.size(); ++i)
      if (dp.ratio_key[i] < options.ratio_threshold) attached.push_back(i);
  }
  // Eq. 15's x (ratio_key) and weights over the scope.
  std::vector<double> strengthX() const {
    std::vector<double> x(attached.size());
    for (std::size_t j = 0; j < attached.size(); ++j) x[j] = dp.ratio_key[attached[j]];
    return x;
  }
  std::vector<double> strengthWeights() const {
    std::vector<double> w(attached.size());
    for (std::size_t j = 0; j < attached.size(); ++j) w[j] = dp.strength_weight[attached[j]];
    return w;
  }
  // ratio_key plus the details' ratios so far at the scope's element j (not yet normalised).
  double ratioBefore(std::size_t j) const { return dp.ratio_key[attached[j]] + detail_sum[attached[j]]; }
  // The key's plus the details' Eq. 16 vectors so far at element i.
  glm::dvec2 vectorBefore(std::size_t i) const { return dp.detail_key[i] + detail_vec[i]; }

  // Eq. 15's ratio_after over the scope with the candidate's ratio per scope element
  // (null: no candidate) at `intensity`.
  std::vector<double> ratioAfter(const float* candidate_ratio, double intensity, double total) const {
    std::vector<double> y(attached.size());
    for (std::size_t j = 0; j < attached.size(); ++j)
      y[j] = kernels::detailRatioAfter(ratioBefore(j), candidate_ratio ? intensity : 0.0,
                                       candidate_ratio ? candidate_ratio[j] : 0.0, total);
    return y;
  }
  // Eq. 16, P_detail with the candidate's unit vectors per element (null: no candidate)
  // at `intensity`, in element order.
  double perceptibility(const glm::dvec2* candidate_vec, double intensity, double total) const {
    double p = 0.0;
    for (std::size_t i = 0; i < dp.normal.size(); ++i) {
      const glm::dvec2 base = vectorBefore(i);
      const glm::dvec2 c = candidate_vec ? candidate_vec[i] : glm::dvec2(0.0);
      p += kernels::detailPerceptibilityTerm(dp.perceptibility_weight[i], base.x, base.y,
                                             candidate_vec ? intensity : 0.0, c.x, c.y, total);
    }
    return p;
  }

  // Places a detail light of ratio (per scope element) and unit vectors (per element) at
  // intensity I (relative to the key).
  void add(const float* ratio, const std::vector<glm::dvec2>& vec, double I) {
    for (std::size_t j = 0; j < attached.size(); ++j) detail_sum[attached[j]] += I * ratio[j];
    for (std::size_t i = 0; i < detail_vec.size(); ++i) detail_vec[i] += I * vec[i];
    detail_intensity += I;
  }
};

// The searches of the two stages, run on the problems planAccessoryLights*With build:
// the library's fast ones (fastStageSearches) or tests/support's reference.
struct StageSearches {
  FillOutcome (*fills)(const FillProblem& fp, const ElementIlluminance& source, const SphericalGrid& grid,
                       const AccessoryOptions& options, double key_intensity);
  std::vector<AccessoryStep> (*details)(const DetailProblem& dp, const ViewContext& view, const SphericalGrid& grid,
                                        const AccessoryOptions& options, double key_intensity, AccessoryTerms* without);
};
StageSearches fastStageSearches();

// planAccessoryLights and planAccessoryLightsSimplified (accessory_lights.h) with the
// given searches.
AccessoryResult planAccessoryLightsWith(const StageSearches& searches, const ViewContext& view, const Light& key,
                                        std::span<const float> key_ill, const IlluminanceSource& illuminance,
                                        const SphericalGrid& grid, const AccessoryOptions& options);
AccessoryResult planAccessoryLightsSimplifiedWith(const StageSearches& searches, const ViewContext& view,
                                                  const BasisIlluminance& basis, const Light& key,
                                                  const SphericalGrid& grid, const AccessoryOptions& options,
                                                  int normal_table_size);

}  // namespace keylight::accessory
