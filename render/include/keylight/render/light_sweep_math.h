#ifndef KEYLIGHT_RENDER_LIGHT_SWEEP_MATH_H
#define KEYLIGHT_RENDER_LIGHT_SWEEP_MATH_H
// The per-node and per-sample math of the light volume (light_volume.h: the cone sweep of
// multidirectional occlusion and the trilinear lookup), written once in the common subset
// of C++ and OpenCL C, so that the CPU sweep (light_volume.cpp, cone_sweep_row.cpp) and the
// planner's OpenCL light sweep compute the same floats. The OpenCL program is this file
// followed by its kernel source (planner/src/slice_engine/light_sweep.cl).
//
// Rules of the subset (as planner/objective_math.h): scalars only, min, max and clamp as
// the comparisons std::min, std::max and std::clamp make, float where the C++ code
// computes in float. The code whose floats a device must match (the planner's sweeps:
// light_volume.cpp, cone_sweep_row.cpp) is compiled without multiply-add contraction
// (-ffp-contract=off, render/CMakeLists.txt), as is the OpenCL program (FP_CONTRACT OFF);
// the ray caster's lookups through light_volume.h need no such match.

#ifdef __OPENCL_C_VERSION__
#pragma OPENCL FP_CONTRACT OFF
#define KL_SWEEP_FN static inline
#define KL_SWEEP_GLOBAL __global
#define KL_SWEEP_CONSTANT __constant
#else
#include <cstring>
#define KL_SWEEP_FN inline
#define KL_SWEEP_GLOBAL
#define KL_SWEEP_CONSTANT inline constexpr
namespace keylight::light_sweep_math {
#endif

KL_SWEEP_FN float kl_sweep_clampf(float x, float lo, float hi) { return x < lo ? lo : (hi < x ? hi : x); }

// exp(x) for x <= 0 to a relative error below 2e-7, as plain arithmetic: x = n ln 2 + r,
// |r| <= ln 2 / 2, a degree-6 polynomial for e^r, and 2^n through the exponent bits.
// Underflows to 0 below -87. The cone sweep's attenuation exp(-ds tau) (Beer-Lambert over
// one slice step); cone_sweep_row.cpp evaluates the same operations in vector lanes.
KL_SWEEP_CONSTANT float kl_exp_floor = -87.0f;
KL_SWEEP_CONSTANT float kl_exp_log2e = 1.44269504088896341f;
// ln 2 in two parts: the high part has few enough mantissa bits that n x hi is exact.
KL_SWEEP_CONSTANT float kl_exp_ln2_hi = 0.693145751953125f;
KL_SWEEP_CONSTANT float kl_exp_ln2_lo = 1.42860682030941723212e-6f;
KL_SWEEP_FN float kl_exp_non_positive(float x) {
  x = x < kl_exp_floor ? kl_exp_floor : x;
  const int truncated = (int)(0.5f - x * kl_exp_log2e);  // rounds x log2(e) to nearest for x <= 0
  const float n = -(float)truncated;
  const float r = (x - n * kl_exp_ln2_hi) - n * kl_exp_ln2_lo;
  float p = 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const int bits = ((int)n + 127) << 23;
#ifdef __OPENCL_C_VERSION__
  return p * as_float(bits);
#else
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
#endif
}

// Bilinear illuminance in one slice of nb x nc nodes (rows row_stride floats apart) at
// in-slice grid position (ub, uc), clamped to the slice.
KL_SWEEP_FN float kl_sample_light_slice(KL_SWEEP_GLOBAL const float* slice, long row_stride, int nb, int nc, float ub,
                                        float uc) {
  ub = kl_sweep_clampf(ub, 0.0f, (float)(nb - 1));
  uc = kl_sweep_clampf(uc, 0.0f, (float)(nc - 1));
  const int ib_floor = (int)ub, ic_floor = (int)uc;
  const int ib = nb - 2 < ib_floor ? nb - 2 : ib_floor, ic = nc - 2 < ic_floor ? nc - 2 : ic_floor;
  const float fb = ub - (float)ib, fc = uc - (float)ic;
  KL_SWEEP_GLOBAL const float* p = slice + ib + ic * row_stride;
  const float r0 = p[0] + (p[1] - p[0]) * fb;
  const float r1 = p[row_stride] + (p[row_stride + 1] - p[row_stride]) * fb;
  return r0 + (r1 - r0) * fc;
}

// Trilinear illuminance of a light volume stored slice-major along its propagation axis a
// (LightVolumeView: node (ia, ib, ic) at (ia nc + ic) nb + ib), at the grid coordinate
// (ga, gb, gc) along (a, b, c), honouring the per-slice offsets (slice_offset[2 k], [2 k +
// 1]: slice k's in-slice displacement): bilinear in the two slices around ga, then linear
// between them.
KL_SWEEP_FN float kl_sample_light_volume(KL_SWEEP_GLOBAL const float* ill, KL_SWEEP_GLOBAL const float* slice_offset,
                                         int na, int nb, int nc, float ga, float gb, float gc) {
  const long stride_a = (long)nb * (long)nc;
  ga = kl_sweep_clampf(ga, 0.0f, (float)(na - 1));
  const int k_floor = (int)ga, k_last = na - 2 < 0 ? 0 : na - 2;
  const int k0 = k_last < k_floor ? k_last : k_floor;
  const float fa = ga - (float)k0;
  const float s0 =
      kl_sample_light_slice(ill + k0 * stride_a, nb, nb, nc, gb - slice_offset[2 * k0], gc - slice_offset[2 * k0 + 1]);
  if (!(na > 1)) return s0;
  const int k1 = k0 + 1;
  const float s1 =
      kl_sample_light_slice(ill + k1 * stride_a, nb, nb, nc, gb - slice_offset[2 * k1], gc - slice_offset[2 * k1 + 1]);
  return s0 + (s1 - s0) * fa;
}

#ifndef __OPENCL_C_VERSION__
}  // namespace keylight::light_sweep_math
#endif
#undef KL_SWEEP_FN
#undef KL_SWEEP_GLOBAL
#undef KL_SWEEP_CONSTANT
#endif
