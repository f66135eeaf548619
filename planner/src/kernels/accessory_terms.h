#pragma once
// The formulas of the accessory lights' objectives (sections 4.2, 4.3; Eqs. 11-16), one
// definition each, called by the fast searches of accessory_lights.cpp (in their lane
// loops too) and by the straightforward reference of tests/support. Internal to the
// planner (not under include/).
//
// Every translation unit that includes this header is compiled as accessory_lights.cpp
// is, -fno-math-errno -ffp-contract=off (planner/CMakeLists.txt, tests/CMakeLists.txt):
// with no multiply-add contraction each copy, and each Highway target of the fast
// searches' lanes (accessories/intensity_lanes.cpp), rounds as the scalar code does.
//
// The correlations of Eqs. 12 and 15 are weightedPearson() (weighted_stats.h) in the
// reference and its restructuring PearsonAgainst (accessory_lights.cpp, the same sums in
// the same order) in the fast searches; what both correlate is computed here.

#include <keylight/planner/perception.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace keylight::kernels {

// The total intensity of a rig: the key (1), the accessory lights of the stage placed so
// far, and the candidate's. The renderer normalises by it, so Eqs. 12-13 and 15-16 read
// Ill and ratio after that division: a light that repeats the key changes nothing.
inline double rigIntensity(double placed, double candidate) { return 1.0 + placed + candidate; }

// Eq. 11: C_fill = S_fill P_fill. A fill must keep the key's shadow structure (S) while
// making the shadowed samples perceptible (P); either alone is worth nothing.
inline double fillObjective(double strength, double perceptibility) { return strength * perceptibility; }

// Eq. 12's Ill_after of one element: the key's and the fills' Ill so far (`before`), plus
// the candidate's Ill at `intensity`, over the rig's total intensity. S_fill is the
// correlation of Ill_key with it over the elements whose Ill_key is below the shadow
// threshold, weighted by visibility. No candidate: intensity and candidate_ill 0.
inline double fillIlluminanceAfter(double before, double intensity, double candidate_ill, double total) {
  return (before + intensity * candidate_ill) / total;
}

// Eq. 13's contrast_ill / dIll of one element: Ill in 8-bit units over its just-noticeable
// difference (Eq. 2 with Ill for L), which grows with Ill and saturates where the 8-bit
// range does.
// x8 / dL(x8) = x8^(3/8) / 10, tabulated over x8 in [1, 256] (the hot loop of the fill
// search evaluates it per element and candidate; linear interpolation between 2048
// entries is within 4e-4 relative of x^(3/8) / 10 just above the 8-bit floor x8 = 1,
// where the curve bends most, 1.1e-4 above x8 = 2 and 5e-6 above x8 = 10).
inline double illuminancePerceptibility(double ill) {
  static const std::vector<double> table = [] {
    std::vector<double> t(2049);
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double x = 1.0 + 255.0 * static_cast<double>(i) / 2048.0;
      t[i] = x / justNoticeableDifference(x);
    }
    return t;
  }();
  const double u = (perceivedLuminance8(ill) - 1.0) / 255.0 * 2048.0;
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(u), 2047);
  const double f = u - static_cast<double>(i);
  return table[i] + (table[i + 1] - table[i]) * f;
}

// Eq. 13's term of one element of visibility vis: vis contrast_ill(Ill_after) / dIll.
inline double fillPerceptibilityTerm(double vis, double ill_after) {
  return vis * illuminancePerceptibility(ill_after);
}

// Eq. 13: P_fill = sum vis contrast_ill / dIll over sum vis (0 over no visible element):
// the visibility-weighted mean perceptibility of the image as rendered.
inline double fillPerceptibility(double sum_terms, double sum_vis) { return sum_vis > 0.0 ? sum_terms / sum_vis : 0.0; }

// Eq. 14: C_detail = S_detail P_detail. A detail light must keep the key's attached
// shadows (S) while making the local shape perceptible (P).
inline double detailObjective(double strength, double perceptibility) { return strength * perceptibility; }

// Eq. 15's ratio_after of one element: the key's and the details' diffuse ratios so far
// (`before`), plus the candidate's ratio at `intensity`, over the rig's total intensity.
// S_detail is the correlation of ratio_key with it over the elements whose ratio_key is
// below the ratio threshold, weighted by vis Ill / dIll. No candidate: intensity and
// candidate_ratio 0.
inline double detailRatioAfter(double before, double intensity, double candidate_ratio, double total) {
  return (before + intensity * candidate_ratio) / total;
}

// A candidate detail light's diffuse ratio (Eq. 15) at an element with a normal n (the
// callers give an element without one, a homogeneous region, ratio 1 for every light).
inline float detailCandidateRatio(const glm::dvec3& n, const glm::dvec3& l) {
  return static_cast<float>(std::max(0.0, glm::dot(n, l)));
}

// Eq. 16's term of one element: pw |base + I vec| / total, with pw its weight (vis Ill /
// dL), base the sum of the key's and the details' detailVector()s so far, vec the
// candidate's at unit intensity (a zero vector for no candidate) and total the rig's
// intensity: the element's w_detail in the image as rendered. P_detail sums it over the
// elements in element order.
inline double detailPerceptibilityTerm(double pw, double base_x, double base_y, double intensity, double vec_x,
                                       double vec_y, double total) {
  const double vx = base_x + intensity * vec_x, vy = base_y + intensity * vec_y;
  return pw * std::sqrt(vx * vx + vy * vy) / total;  // glm::length(base + I vec)
}

}  // namespace keylight::kernels
