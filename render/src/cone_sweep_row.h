#pragma once
// The light volume's inner loop (light_volume.cpp, buildLightVolume): one slice row of the
// cone sweep, vectorised with Google Highway and dispatched at run time to the widest
// instruction set the machine has (AVX-512, AVX2, SSE4, or scalar).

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

}  // namespace keylight::detail
