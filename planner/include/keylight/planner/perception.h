#pragma once
// Per-sample perception terms of sections 3-4 of the paper (Eqs. 1, 2, 6 and the w_detail
// of Eq. 16), as plain inline functions over plain values; the scalar formulas the
// simplified objective shares with the OpenCL slice kernels are objective_math.h's. Readings of the ambiguous places are those of docs/objectives.md, "Readings
// of the paper"; each option is named in LocalShapeReading.

#include <keylight/planner/objective_math.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>

namespace keylight {

// Eq. 2: log(dL / L) = 1 - (3/8) log L, so dL = b L^(5/8) with b = 10 for base-10 logs
// (the base only scales b, which no objective depends on). L is the perceived
// luminance mapped to the 8-bit range and clamped to [1, 256] (docs/objectives.md,
// "Luminance scale of the JND").
inline double perceivedLuminance8(double luminance) { return objective_math::kl_perceived_luminance8(luminance); }
inline double justNoticeableDifference(double luminance8) {
  return objective_math::kl_just_noticeable_difference(luminance8);
}

// How Eq. 6 is read (docs/objectives.md, reading 2 (attached-shadow gate) and reading 3
// (tangent-plane weight)).
struct LocalShapeReading {
  // Reading 2: attached-shadow samples (n . l <= 0) have no diffuse gradient; w_l = 0.
  bool gate_attached_shadow = true;
  // Reading 3: measure the gradient on the tangent plane (w_l * |cos a_vn|), which
  // removes the 1 / cos a_vn blow-up at silhouettes.
  bool tangent_plane = true;
  // Literal reading only: cos a_vn is clamped to at least this at silhouettes (where the
  // surface is seen edge-on and 1 / cos a_vn diverges).
  double silhouette_min_cos = 0.05;
};

// Angles of Eq. 6 at one sample: unit normal n, unit vector toward the light l, unit
// vector toward the eye v. theta_l is the angle of the light's projection on the tangent
// plane measured from the projection of the eye ray (the polar axis of Fig. 3).
struct TangentAngles {
  double sin_ln;     // |sin a_ln|
  double cos_ln;     // cos a_ln = n . l
  double cos_vn;     // |cos a_vn| = |n . v|
  double sin_theta;  // sin theta_l
  double cos_theta;  // cos theta_l
};

// What tangentAngles() takes from the normal n and the eye v alone, so that a caller
// that tries many lights at one sample (the detail-light search) computes it once.
struct TangentEye {
  double cos_vn = 0.0;     // |cos a_vn| = |n . v|
  glm::dvec3 eu{0.0};      // the eye ray projected on the tangent plane, normalised (0 if degenerate)
  bool degenerate = true;  // eye along the normal: theta_l undefined
};

inline TangentEye tangentEye(const glm::dvec3& n, const glm::dvec3& v) {
  TangentEye e;
  e.cos_vn = std::abs(glm::dot(n, v));
  const glm::dvec3 es = v - glm::dot(n, v) * n;  // eye ray projected on the tangent plane
  const double le = glm::length(es);
  e.degenerate = le < 1e-12;
  e.eu = e.degenerate ? glm::dvec3(0.0) : es / le;
  return e;
}

inline TangentAngles tangentAngles(const glm::dvec3& n, const glm::dvec3& l, const TangentEye& e) {
  TangentAngles a{};
  a.cos_ln = glm::dot(n, l);
  a.sin_ln = std::sqrt(std::max(0.0, 1.0 - a.cos_ln * a.cos_ln));
  a.cos_vn = e.cos_vn;
  const glm::dvec3 ls = l - a.cos_ln * n;  // light projected on the tangent plane
  const double ll = glm::length(ls);
  if (ll < 1e-12 || e.degenerate) {
    // Light or eye along the normal: theta_l is undefined; take theta_l = 0 (the
    // factor is then 1 / cos a_vn, or 1 after reading 3, as for any theta when the
    // surface faces the eye).
    a.sin_theta = 0.0;
    a.cos_theta = 1.0;
    return a;
  }
  const glm::dvec3 lu = ls / ll;
  a.cos_theta = std::clamp(glm::dot(lu, e.eu), -1.0, 1.0);
  a.sin_theta = glm::length(glm::cross(e.eu, lu));
  return a;
}

inline TangentAngles tangentAngles(const glm::dvec3& n, const glm::dvec3& l, const glm::dvec3& v) {
  return tangentAngles(n, l, tangentEye(n, v));
}

// Eq. 6: w_l = |sin a_ln| sqrt(sin^2 th_l + cos^2 th_l / cos^2 a_vn), with the reading's
// gating and silhouette handling.
inline double localShapeWeight(const TangentAngles& a, const LocalShapeReading& r) {
  if (r.gate_attached_shadow && a.cos_ln <= 0.0) return 0.0;
  const double s2 = a.sin_theta * a.sin_theta, c2 = a.cos_theta * a.cos_theta;
  if (r.tangent_plane) {
    // |cos a_vn| * sqrt(sin^2 + cos^2 / cos^2 a_vn) = sqrt(sin^2 cos^2 a_vn + cos^2).
    return a.sin_ln * std::sqrt(s2 * a.cos_vn * a.cos_vn + c2);
  }
  const double cvn = std::max(a.cos_vn, r.silhouette_min_cos);
  return a.sin_ln * std::sqrt(s2 + c2 / (cvn * cvn));
}

// Eq. 6 in the eye frame with the eye ray along the view axis v = (0, 0, 1) (the normal
// table's approximation), in closed form: with c = n . l and A = l_z - c n_z, one finds
// |sin a_ln| cos th_l = A / sqrt(1 - n_z^2) and sin^2 a_ln = 1 - c^2, so that
//   tangent-plane reading: w_l^2 = (1 - c^2) n_z^2 + A^2,
//   literal reading:       w_l^2 = (1 - c^2) - A^2 / (1 - n_z^2) + A^2 / ((1 - n_z^2) cos^2 a_vn).
// No normalisation and no branch but the gate: the simplified planner's inner loop.
inline double localShapeWeightViewAxis(const glm::dvec3& n, const glm::dvec3& l, const LocalShapeReading& r) {
  return objective_math::kl_view_axis_weight(n.x, n.y, n.z, l.x, l.y, l.z, r.gate_attached_shadow, r.tangent_plane,
                                             r.silhouette_min_cos);
}

// The vector inside Eq. 16's w_detail for one light k, with the printed formula corrected
// (the second component carries cos th_l, by analogy with Eq. 6; docs/objectives.md,
// "Detail-light weight"):
// (sin a_ln sin th_l, sin a_ln cos th_l / cos a_vn), weighted by the light's intensity.
// The caller sums these over the key and detail lights and divides the length by the
// total intensity.
inline glm::dvec2 detailVector(const TangentAngles& a, double intensity, const LocalShapeReading& r) {
  if (r.gate_attached_shadow && a.cos_ln <= 0.0) return glm::dvec2(0.0);
  if (r.tangent_plane) return intensity * a.sin_ln * glm::dvec2(a.sin_theta * a.cos_vn, a.cos_theta);
  const double cvn = std::max(a.cos_vn, r.silhouette_min_cos);
  return intensity * a.sin_ln * glm::dvec2(a.sin_theta, a.cos_theta / cvn);
}

}  // namespace keylight
