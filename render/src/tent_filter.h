#pragma once
// Resampling a grid axis to fewer nodes with the same end points: node i of n sits at
// source coordinate i * ratio, ratio = (voxels - 1) / (n - 1), and averages the source
// nodes within one node spacing of it with tent weights (a triangle of half-width
// max(ratio, 1)), so that thin structures keep their mass on the coarser grid. Ratio 1 is
// the identity. Shared by the light volumes' extinction grids and the volume levels.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace keylight::detail {

// Per output node, its (source index, weight) taps; the weights sum to 1.
using TentTaps = std::vector<std::vector<std::pair<int, double>>>;

inline TentTaps tentTaps(int n, int voxels) {
  const double r = n > 1 ? static_cast<double>(voxels - 1) / static_cast<double>(n - 1) : 1.0;
  TentTaps taps(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double c = i * r;
    const double half = std::max(r, 1.0);
    const int lo = std::max(0, static_cast<int>(std::ceil(c - half + 1e-9)));
    const int hi = std::min(voxels - 1, static_cast<int>(std::floor(c + half - 1e-9)));
    double total = 0.0;
    for (int v = lo; v <= hi; ++v) total += 1.0 - std::abs(v - c) / half;
    for (int v = lo; v <= hi; ++v) taps[i].push_back({v, (1.0 - std::abs(v - c) / half) / total});
    if (taps[i].empty()) taps[i].push_back({std::clamp(static_cast<int>(std::lround(c)), 0, voxels - 1), 1.0});
  }
  return taps;
}

// For each source index, the (output node, weight) pairs that read it: the transpose.
inline TentTaps transposeTaps(const TentTaps& taps, int voxels) {
  TentTaps readers(static_cast<std::size_t>(voxels));
  for (int i = 0; i < static_cast<int>(taps.size()); ++i)
    for (const auto& [v, w] : taps[i]) readers[static_cast<std::size_t>(v)].push_back({i, w});
  return readers;
}

// Resamples a grid of src_dims nodes to out_dims nodes over the same bounds with the
// tent weights above, separably: each source slice z is read once per block of output
// slices (source_row(z, y, row) writes the src_dims.x values of row y of slice z as
// doubles), filtered along x, then along y, then added into the output slices that read it
// with their z weights; emit(k, slab) receives output slice k (out_dims.x fastest) when it
// is complete. Blocks of output slices run in parallel; every sum is taken in source order
// whatever the block, so the result does not depend on the threads.
template <class SourceRow, class Emit>
void tentResample(const glm::ivec3& src_dims, const glm::ivec3& out_dims, SourceRow&& source_row, Emit&& emit) {
  const TentTaps taps_x = tentTaps(out_dims.x, src_dims.x);
  const TentTaps readers_y = transposeTaps(tentTaps(out_dims.y, src_dims.y), src_dims.y);
  const TentTaps taps_z = tentTaps(out_dims.z, src_dims.z);
  const std::size_t slab_nodes = static_cast<std::size_t>(out_dims.x) * static_cast<std::size_t>(out_dims.y);
  constexpr int kBlock = 8;  // output slices per task: a source slice is read about once
  tbb::parallel_for(tbb::blocked_range<int>(0, out_dims.z, kBlock), [&](const tbb::blocked_range<int>& block) {
    const int k0 = block.begin(), k1 = block.end();
    std::vector<double> acc(static_cast<std::size_t>(k1 - k0) * slab_nodes, 0.0), slab(slab_nodes);
    std::vector<double> row(static_cast<std::size_t>(src_dims.x)), filtered(static_cast<std::size_t>(out_dims.x));
    const int z_first = taps_z[static_cast<std::size_t>(k0)].front().first;
    const int z_last = taps_z[static_cast<std::size_t>(k1 - 1)].back().first;
    for (int z = z_first; z <= z_last; ++z) {
      std::fill(slab.begin(), slab.end(), 0.0);
      for (int y = 0; y < src_dims.y; ++y) {
        const auto& readers = readers_y[static_cast<std::size_t>(y)];
        if (readers.empty()) continue;
        source_row(z, y, row.data());
        for (int i = 0; i < out_dims.x; ++i) {
          double sum = 0.0;
          for (const auto& [x, wx] : taps_x[static_cast<std::size_t>(i)]) sum += wx * row[static_cast<std::size_t>(x)];
          filtered[static_cast<std::size_t>(i)] = sum;
        }
        for (const auto& [j, wy] : readers) {
          double* out = slab.data() + static_cast<std::size_t>(j) * out_dims.x;
          for (int i = 0; i < out_dims.x; ++i) out[i] += wy * filtered[static_cast<std::size_t>(i)];
        }
      }
      for (int k = k0; k < k1; ++k)
        for (const auto& [tz, wz] : taps_z[static_cast<std::size_t>(k)]) {
          if (tz != z) continue;
          double* out = acc.data() + static_cast<std::size_t>(k - k0) * slab_nodes;
          for (std::size_t i = 0; i < slab_nodes; ++i) out[i] += wz * slab[i];
        }
    }
    for (int k = k0; k < k1; ++k) emit(k, acc.data() + static_cast<std::size_t>(k - k0) * slab_nodes);
  });
}

}  // namespace keylight::detail
