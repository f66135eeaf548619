#pragma once
// The per-element formulas of the key light's objective that both evaluators (accurate,
// key_objective.cpp; simplified, simplified_evaluator.cpp) and the reference of
// tests/support compute: one definition each, so that the evaluators cannot drift apart.
// Internal to the planner (not under include/). Eq. 8's caster pair is in
// shadow_march.h; Eqs. 9 and 10's correlations are shadowTermOfPairs() and
// aerialTermOfPixels() (key_objective.h).
//
// Every translation unit that includes this header is compiled without multiply-add
// contraction (-ffp-contract=off), so every copy rounds the same way.

#include <keylight/planner/objective_math.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>

namespace keylight::kernels {

// Eq. 3 with section 5.3's weight: C_key = C_local (alpha C_shadow + (1 - alpha) C_aerial).
// The local shape term scales the global impression (shadow against aerial perspective,
// weighted by alpha), so a light that shows no shape scores nothing however good its
// shadows are.
inline double keyLightObjective(double local, double shadow, double aerial, double alpha) {
  return objective_math::kl_key_objective(local, shadow, aerial, alpha);
}

// Eq. 1's diffuse ratio of a sample with normal n (zero: a homogeneous region, shaded
// as lit from everywhere, ratio 1) under the light l: max(0, n . l), in float as the
// samples hold their normals.
inline float diffuseRatio(const glm::vec3& n, const glm::vec3& l) {
  return objective_math::kl_diffuse_ratio(n.x, n.y, n.z, l.x, l.y, l.z);
}

// Eq. 10's logc of one pixel: the loss of log luminance contrast of the surface seen
// through its translucent layer, log(1 + L_veil / (L_s T)), with L_s the surface's Ill
// times its diffuse ratio and T the layer's transmittance (the surface term floored at
// 1e-6, so an unlit surface does not divide by zero).
inline double aerialLogContrast(double veil, double surface_ill, double ratio, double transmittance) {
  return objective_math::kl_aerial_log_contrast(veil, surface_ill, ratio, transmittance);
}

// Eq. 6's w_l of one normal-table bin (eye-frame normal n, light l) in the tangent-plane
// reading with the eye ray along the view axis, in float: localShapeWeightViewAxis()'s
// closed form, w_l^2 = (1 - c^2) n_z^2 + A^2 with c = n . l and A = l_z - c n_z, gated
// to 0 on attached-shadow bins (c <= 0) when `gate`. The simplified C_local (Eq. 7) sums
// it over the bins; the float form keeps that loop vectorised.
inline float viewAxisTangentWeight(float nx, float ny, float nz, float lx, float ly, float lz, bool gate) {
  return objective_math::kl_view_axis_tangent_weight(nx, ny, nz, lx, ly, lz, gate);
}

}  // namespace keylight::kernels
