#pragma once
// The light volume's inner loops (light_volume.cpp): one slice row of the cone sweep
// (buildLightVolume), and the samples' trilinear lookups in one slab of the swept lookup
// (sweepShadingIlluminance), vectorised with Google Highway and dispatched at run time to
// the widest instruction set the machine has (AVX-512, AVX2, SSE4, or scalar).

#include <cstddef>

namespace keylight::detail {

// Bilinear taps at a fractional in-slice offset (relative to the node).
struct BilinearTaps {
  std::ptrdiff_t at[4];
  float w[4];
};

// The buffers may be read this many floats past n (they are padded for it).
inline constexpr int kConeRowOverrun = 16;

// out[i] = (sum_t weights[t] prev_ill[i + offsets[t]]) x exp(-half_ds (sum of the 4 + 4
// bilinear extinction taps of cur_tau at `here` and prev_tau at `there`)), i in [0, n).
// The taps are summed in a fixed order and nothing is fused into multiply-adds, so every
// instruction set gives the same floats (the file builds with -ffp-contract=off).
void coneSweepRow(const float* prev_ill, const std::ptrdiff_t* offsets, const float* weights, int taps,
                  const float* cur_tau, const float* prev_tau, const BilinearTaps& here, const BilinearTaps& there,
                  float half_ds, float* out, int n);

// Slab k0 of a swept lookup: its two slices as the sweep's padded buffers hold them (node
// (0, 0) of slice k0 at `lower`, of slice k0 + 1 at `upper`, rows row_stride floats
// apart), each slice's in-slice displacement, and the grid's node counts (na along the
// sweep axis a; nb, nc along b, c).
struct SweptSlab {
  const float *lower = nullptr, *upper = nullptr;
  int row_stride = 0, k0 = 0, na = 0, nb = 0, nc = 0;
  float lower_offset[2] = {0.0f, 0.0f}, upper_offset[2] = {0.0f, 0.0f};
};

// out[j] = the trilinear Ill at light-grid coordinate (ga[j], gb[j], gc[j]) (along a, b,
// c) of a sample in slab k0, j in [0, n): bilinear in each slice, then linear between
// them, light_sweep_math.h's kl_sample_light_volume operation for operation, so every
// instruction set gives its floats. The coordinates may be read past n (up to a vector;
// any finite values there); nothing is written past n.
void sweptSlabLookup(const float* ga, const float* gb, const float* gc, int n, const SweptSlab& slab, float* out);

}  // namespace keylight::detail
