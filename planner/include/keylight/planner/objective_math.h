#ifndef KEYLIGHT_PLANNER_OBJECTIVE_MATH_H
#define KEYLIGHT_PLANNER_OBJECTIVE_MATH_H
// The per-element math of the simplified key-light objective (Eqs. 2, 3, 6-10), written
// once in the common subset of C++ and OpenCL C, so that the CPU evaluators and the
// OpenCL slice kernels (planner/src/slice_engine/key_slice.cl) compute the same
// expressions in the same order. The C++ wrappers (perception.h, src/kernels/) call these
// functions; the OpenCL program is this file followed by the kernel source.
//
// Rules of the subset: scalars only (no vector types, no references, no templates), the
// same spelling of every operation in both languages (min and max as the comparisons
// std::min and std::max make, not fmin and fmax, which treat NaN differently), double
// where the C++ code computes in double and float where it computes in float. Every
// translation unit that includes this header is compiled without multiply-add
// contraction (-ffp-contract=off in C++; FP_CONTRACT OFF in the OpenCL program), so both
// round each operation the same way.

#ifdef __OPENCL_C_VERSION__
#pragma OPENCL FP_CONTRACT OFF
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define KL_FN static inline
#define KL_GLOBAL __global
#else
#include <cmath>
#define KL_FN inline
#define KL_GLOBAL
namespace keylight::objective_math {
using std::atanh;
using std::exp;
using std::fabs;
using std::log1p;
using std::pow;
using std::sqrt;
using std::tanh;
#endif

// std::min, std::max and std::clamp, as comparisons.
KL_FN double kl_mind(double a, double b) { return b < a ? b : a; }
KL_FN double kl_maxd(double a, double b) { return a < b ? b : a; }
KL_FN float kl_minf(float a, float b) { return b < a ? b : a; }
KL_FN float kl_maxf(float a, float b) { return a < b ? b : a; }
KL_FN double kl_clampd(double x, double lo, double hi) { return x < lo ? lo : (hi < x ? hi : x); }

// Eq. 2: dL = b L^(5/8), b = 10, L the perceived luminance on the 8-bit scale clamped to
// [1, 256] (docs/objectives.md, "Luminance scale of the JND").
KL_FN double kl_perceived_luminance8(double luminance) { return kl_clampd(255.0 * luminance, 1.0, 256.0); }
KL_FN double kl_just_noticeable_difference(double luminance8) {
  return 10.0 * pow(kl_clampd(luminance8, 1.0, 256.0), 5.0 / 8.0);
}

// Eq. 3 with section 5.3's weight: C_key = C_local (alpha C_shadow + (1 - alpha) C_aerial).
// (Names: `local` is an OpenCL keyword.)
KL_FN double kl_key_objective(double c_local, double c_shadow, double c_aerial, double alpha) {
  return c_local * (alpha * c_shadow + (1.0 - alpha) * c_aerial);
}

// Eq. 1's diffuse ratio max(0, n . l) of a sample with normal n; 1 for a zero normal (a
// homogeneous region, lit from everywhere). In float, as the samples hold their normals.
KL_FN float kl_diffuse_ratio(float nx, float ny, float nz, float lx, float ly, float lz) {
  const float nn = nx * nx + ny * ny + nz * nz;
  return nn > 0.0f ? kl_maxf(0.0f, nx * lx + ny * ly + nz * lz) : 1.0f;
}

// Eq. 10's logc of one pixel: log(1 + L_veil / (L_s T)), the surface term floored at 1e-6.
KL_FN double kl_aerial_log_contrast(double veil, double surface_ill, double ratio, double transmittance) {
  return log1p(veil / kl_maxd(surface_ill * ratio * transmittance, 1e-6));
}

// Eq. 6's w_l of a normal-table bin (eye-frame normal n, light l) with the eye ray along
// the view axis. Tangent-plane reading, in float: w_l^2 = (1 - c^2) n_z^2 + A^2 with
// c = n . l and A = l_z - c n_z; 0 on attached-shadow bins (c <= 0) when `gate`.
KL_FN float kl_view_axis_tangent_weight(float nx, float ny, float nz, float lx, float ly, float lz, int gate) {
  const float c = nx * lx + ny * ly + nz * lz;
  const float a = lz - c * nz;
  const float w = sqrt(kl_maxf(0.0f, 1.0f - c * c) * nz * nz + a * a);
  return (!gate || c > 0.0f) ? w : 0.0f;
}

// The same weight in double, in either reading (tangent_plane 0: the literal one, with
// cos a_vn clamped to silhouette_min_cos at silhouettes).
KL_FN double kl_view_axis_weight(double nx, double ny, double nz, double lx, double ly, double lz, int gate,
                                 int tangent_plane, double silhouette_min_cos) {
  const double c = nx * lx + ny * ly + nz * lz;
  if (gate && c <= 0.0) return 0.0;
  const double a = lz - c * nz;
  const double s2 = kl_maxd(0.0, 1.0 - c * c);
  if (tangent_plane) return sqrt(s2 * nz * nz + a * a);
  const double t2 = 1.0 - nz * nz;
  if (t2 < 1e-24) return sqrt(s2);
  const double cvn = kl_maxd(fabs(nz), silhouette_min_cos);
  return sqrt(kl_maxd(0.0, s2 - a * a / t2 + a * a / (t2 * cvn * cvn)));
}

// Reading 4's small-sample guard: the lower confidence bound (z standard errors of
// atanh r, 1 / sqrt(n_eff - 3)) of |r|, floored at 0; 0 for n_eff <= 3 or r NaN.
KL_FN double kl_fisher_lower_bound(double r, double n_eff, double z) {
  if (r != r || !(n_eff > 3.0)) return 0.0;
  const double a = kl_mind(fabs(r), 1.0);
  const double bound = tanh(atanh(a) - z / sqrt(n_eff - 3.0));
  return bound != bound ? 0.0 : kl_maxd(bound, 0.0);
}

// The end of the weighted Pearson correlation (weighted_stats.cpp): whether the largest
// deviation from the mean is rounding noise of values as large as abs_max (64 ulps: a
// constant column's computed mean can differ from the constant by an ulp, and correlating
// such residues would give an arbitrary r instead of 0) or not finite; and r from the centred sums (0 where a sum
// is empty or r is not finite), clamped to [-1, 1].
KL_FN int kl_pearson_spread_too_small(double deviation_max, double abs_max) {
  return deviation_max <= 64.0 * 2.220446049250313e-16 * abs_max || !(deviation_max < HUGE_VAL);
}
KL_FN double kl_pearson_of_sums(double sxx, double syy, double sxy) {
  if (!(sxx > 0.0) || !(syy > 0.0)) return 0.0;
  const double r = sxy / (sqrt(sxx) * sqrt(syy));
  if (!(fabs(r) < HUGE_VAL)) return 0.0;
  return kl_clampd(r, -1.0, 1.0);
}

// Reading 7's amount factor F = 1 - exp(-n / n0), n0 = n0_per_sqrt_px sqrt(foreground
// pixels); `mode` 0 is ShadowAmount::None (F = 1).
KL_FN double kl_shadow_amount_factor(double n, int foreground_pixels, int mode, double n0_per_sqrt_px) {
  if (mode == 0) return 1.0;
  if (!(n > 0.0)) return 0.0;
  const double n0 = n0_per_sqrt_px * sqrt((double)(foreground_pixels > 1 ? foreground_pixels : 1));
  return n0 > 0.0 ? 1.0 - exp(-n / n0) : 1.0;
}

// Eq. 8's w_shadow: the contrast of Ill in just-noticeable differences of the pixel's
// luminance, times the transmittance in front of its surface.
KL_FN double kl_shadow_pair_weight(double transmittance, double contrast, double luminance) {
  return transmittance * contrast / kl_just_noticeable_difference(kl_perceived_luminance8(luminance));
}

// The number of march steps of length `step` from `s` along the unit `dir` until the
// ray leaves the box [lo, hi] (nothing can occlude beyond it).
KL_FN int kl_steps_inside_box(double sx, double sy, double sz, double dx, double dy, double dz, double step, double lox,
                              double loy, double loz, double hix, double hiy, double hiz) {
  double t_exit = HUGE_VAL;
  const double s[3] = {sx, sy, sz}, d[3] = {dx, dy, dz}, lo[3] = {lox, loy, loz}, hi[3] = {hix, hiy, hiz};
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12)
      t_exit = kl_mind(t_exit, (hi[a] - s[a]) / d[a]);
    else if (d[a] < -1e-12)
      t_exit = kl_mind(t_exit, (lo[a] - s[a]) / d[a]);
  }
  if (!(t_exit < HUGE_VAL)) return 0;  // no exit (or NaN): std::isfinite's test
  const int n = (int)(t_exit / step) + 1;
  return n > 0 ? n : 0;
}

// The octant (0-7) of the image-space direction of the march from e along l_eye: bit 0
// x falls, bit 1 y (pixel rows, downward) falls, bit 2 y is the major axis.
KL_FN int kl_march_octant(double ex, double ey, double ez, double lx, double ly, double lz, double sx, double sy, int W,
                          int H) {
  const double mx = (lx * ez - ex * lz) * sx * W;
  const double my = -(ly * ez - ey * lz) * sy * H;
  return (mx < 0.0 ? 1 : 0) | (my < 0.0 ? 2 : 0) | (fabs(my) > fabs(mx) ? 4 : 0);
}

// Eq. 8's march of one contour pixel toward the light on the depth buffer (W x H, +inf
// where the ray meets nothing), in eye coordinates (right, up, depth): from e, `steps`
// steps of d, each projected onto the buffer (sx, sy the projection's scales). The ray
// must first leave the receiving surface (be in front of the buffer by `tolerance`); the
// first step then at or just behind the visible surface (within [seen - tolerance,
// seen + thickness]) is the caster: 1, with (pixel x, pixel y, seen depth) in q. 0 when
// the ray leaves the image, the box (`steps`) or the eye's side of the image plane first.
// wedge_min (0 for none; only with a falling depth, d_z < 0): the least depth ahead of
// each pixel, so the march stops once the ray is in front of all of it: the same result.
KL_FN int kl_shadow_march(double ex, double ey, double ez, double dx, double dy, double dz, int steps,
                          KL_GLOBAL const float* depth_buffer, KL_GLOBAL const float* wedge_min, int W, int H,
                          double sx, double sy, double tolerance, double thickness, double* qx, double* qy,
                          double* qz) {
  int left_surface = 0;
  if (!(dz < 0.0)) wedge_min = 0;
  for (int k = 0; k < steps; ++k, ex += dx, ey += dy, ez += dz) {
    if (ez <= 1e-9) break;
    const double inv = 1.0 / ez;
    const double qxf = (ex * inv * sx + 1.0) * 0.5 * W, qyf = (1.0 - ey * inv * sy) * 0.5 * H;
    if (qxf < 0.0 || qyf < 0.0 || qxf >= W || qyf >= H) break;
    const int qi = (int)qyf * W + (int)qxf;
    if (wedge_min && ez < (double)wedge_min[qi] - tolerance) break;
    const double seen = (double)depth_buffer[qi];
    if (!left_surface) {
      left_surface = ez < seen - tolerance;
      continue;
    }
    if (ez >= seen - tolerance && ez <= seen + thickness) {
      *qx = qxf, *qy = qyf, *qz = seen;
      return 1;
    }
  }
  return 0;
}

// Eq. 8's pair of contour pixel (x, y) of depth depth_p whose march met the caster q: d_s
// the image distance in pixels to the caster's projection, d_v the depth difference
// (receiver minus caster). 0 for a shadow shorter than min_length_px (a sliver).
KL_FN int kl_shadow_pair(double qx, double qy, double qz, int x, int y, double depth_p, double min_length_px,
                         double* ds, double* dv) {
  const double ux = qx - (x + 0.5), uy = qy - (y + 0.5);
  const double length = sqrt(ux * ux + uy * uy);
  if (length < min_length_px) return 0;
  *ds = length, *dv = depth_p - qz;
  return 1;
}

#ifndef __OPENCL_C_VERSION__
}  // namespace keylight::objective_math
#endif
#undef KL_FN
#undef KL_GLOBAL
#endif
