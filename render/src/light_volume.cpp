#include <keylight/render/cone_sweep.h>
#include <keylight/render/light_volume.h>

#include "cone_sweep_row.h"
#include "tent_filter.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numbers>
#include <stdexcept>
#include <utility>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace keylight {
namespace {

// A weighted gather from integer offsets of the previous slice.
struct SliceKernel {
  std::vector<glm::ivec2> offsets;  // (db, dc) in nodes
  std::vector<float> weights;       // sums to 1
  int reach = 0;                    // max |offset| component
};

// Bilinear splat of points (in slice grid units) into integer-offset weights.
SliceKernel kernelFromPoints(const std::vector<glm::dvec2>& points) {
  std::map<std::pair<int, int>, double> w;
  const double each = 1.0 / static_cast<double>(points.size());
  for (const auto& p : points) {
    const double fb = std::floor(p.x), fc = std::floor(p.y);
    const double tb = p.x - fb, tc = p.y - fc;
    const int ib = static_cast<int>(fb), ic = static_cast<int>(fc);
    w[{ib, ic}] += each * (1 - tb) * (1 - tc);
    w[{ib + 1, ic}] += each * tb * (1 - tc);
    w[{ib, ic + 1}] += each * (1 - tb) * tc;
    w[{ib + 1, ic + 1}] += each * tb * tc;
  }
  SliceKernel k;
  for (const auto& [offset, weight] : w) {
    if (weight <= 1e-9) continue;
    k.offsets.push_back(glm::ivec2(offset.first, offset.second));
    k.weights.push_back(static_cast<float>(weight));
    k.reach = std::max({k.reach, std::abs(offset.first), std::abs(offset.second)});
  }
  float total = 0.0f;
  for (float x : k.weights) total += x;
  for (float& x : k.weights) x /= total;
  return k;
}

}  // namespace

int lightSweepAxis(const glm::dvec3& to_light) {
  const glm::dvec3 al = glm::abs(to_light);
  return (al.x >= al.y && al.x >= al.z) ? 0 : (al.y >= al.z ? 1 : 2);
}

SweepAxes sweepAxesOf(const std::vector<glm::dvec3>& to_lights) {
  SweepAxes axes{false, false, false};
  for (const glm::dvec3& l : to_lights) axes[static_cast<std::size_t>(lightSweepAxis(l))] = true;
  return axes;
}

ExtinctionGrid buildExtinctionGrid(const ClassifiedVolume& volume, int resolution, SweepAxes axes) {
  if (resolution < 2) throw std::invalid_argument("light-volume resolution must be at least 2");
  ExtinctionGrid grid;
  grid.dims = glm::min(volume.dims, glm::ivec3(resolution));
  grid.origin = volume.boundsMin();
  grid.spacing = (volume.boundsMax() - volume.boundsMin()) / glm::dvec3(grid.dims - 1);
  std::vector<float>& tau = grid.tau_by_axis[2];  // x fastest: slice-major along z
  tau.resize(grid.nodeCount());

  // Node n sits at voxel coordinate n * ratio and averages the voxel extinctions within
  // one node spacing with tent weights (tent_filter.h).
  const std::size_t slab_nodes = static_cast<std::size_t>(grid.dims.x) * grid.dims.y;
  dispatchScalarType(volume.volume.source_type, [&](auto tag) {
    using T = decltype(tag);
    const GridView<T> samples = volume.grid<T>();
    detail::tentResample(
        volume.dims, grid.dims,
        [&](int z, int y, double* row) {
          const T* voxels = samples.data + samples.index(0, y, z);
          for (int x = 0; x < volume.dims.x; ++x) row[x] = static_cast<double>(volume.extinctionOf(voxels[x]));
        },
        [&](int k, const double* slab) {
          float* out = tau.data() + static_cast<std::size_t>(k) * slab_nodes;
          for (std::size_t i = 0; i < slab_nodes; ++i) out[i] = static_cast<float>(slab[i]);
        });
  });
  // The same values slice-major along the other two axes, so that a sweep reads whole rows.
  for (int a = 0; a < 2; ++a) {
    if (!axes[static_cast<std::size_t>(a)]) continue;
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const std::size_t stride[3] = {1, static_cast<std::size_t>(grid.dims.x),
                                   static_cast<std::size_t>(grid.dims.x) * grid.dims.y};
    auto& out = grid.tau_by_axis[a];
    out.resize(tau.size());
    tbb::parallel_for(0, grid.dims[a], [&](int s) {
      for (int ic = 0; ic < grid.dims[c]; ++ic)
        for (int ib = 0; ib < grid.dims[b]; ++ib)
          out[(static_cast<std::size_t>(s) * grid.dims[c] + ic) * grid.dims[b] + ib] =
              tau[s * stride[a] + ib * stride[b] + ic * stride[c]];
    });
  }
  // Along z the copy is tau itself, which the other copies were made from.
  if (!axes[2]) std::vector<float>().swap(tau);
  return grid;
}

float LightVolume::illuminanceAt(const glm::dvec3& world) const {
  const glm::dvec3 g = gridCoordinate(world);
  if (glm::any(glm::lessThan(g, glm::dvec3(0.0))) || glm::any(glm::greaterThan(g, glm::dvec3(dims - 1)))) return 1.0f;
  return sampleLightVolume(view(), glm::vec3(g));
}

ConeSweepPlan planConeSweep(const ExtinctionGrid& extinction, const glm::dvec3& to_light_in, double aperture) {
  const double length = glm::length(to_light_in);
  if (!(length > 0.0) || !std::isfinite(length))
    throw std::invalid_argument("light direction must be a non-zero vector");
  if (!(aperture >= 0.0) || aperture >= std::numbers::pi)
    throw std::invalid_argument("cone aperture must lie in [0, pi)");
  ConeSweepPlan w;
  w.to_light = to_light_in / length;
  const glm::dvec3& l = w.to_light;
  const glm::dvec3& spacing = extinction.spacing;

  // Sweep along the axis most aligned with the light, from the face that sees it.
  const glm::dvec3 al = glm::abs(l);
  w.a = lightSweepAxis(l);
  if (extinction.tau_by_axis[static_cast<std::size_t>(w.a)].size() != extinction.nodeCount())
    throw std::invalid_argument("the extinction grid was built without the light's sweep axis");
  w.b = (w.a + 1) % 3, w.c = (w.a + 2) % 3;
  const int a = w.a, b = w.b, c = w.c;
  w.na = extinction.dims[a], w.nb = extinction.dims[b], w.nc = extinction.dims[c];
  w.first = l[a] > 0.0 ? w.na - 1 : 0;
  w.step = l[a] > 0.0 ? -1 : 1;

  // Upstream point one slice toward the light: path length ds, in-slice shift (grid units).
  w.ds = spacing[a] / al[a];
  w.shift = glm::dvec2(l[b] * w.ds / spacing[b], l[c] * w.ds / spacing[c]);

  // Cone cross-section: a disk of radius ds tan(aperture/2) perpendicular to the light,
  // sampled on a sunflower pattern (uniform in area) and projected along the light onto
  // the previous slice, around the upstream node.
  std::vector<glm::dvec2> cone_points;
  const double radius = w.ds * std::tan(0.5 * aperture);
  if (radius <= 0.0) {
    cone_points.push_back(glm::dvec2(0.0));
  } else {
    const glm::dvec3 helper = std::abs(l.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 u = glm::normalize(glm::cross(l, helper));
    const glm::dvec3 v = glm::cross(l, u);
    const int n = 96;
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    for (int k = 0; k < n; ++k) {
      const double rho = radius * std::sqrt((k + 0.5) / n);
      const double phi = k * golden;
      const glm::dvec3 o = rho * (std::cos(phi) * u + std::sin(phi) * v);
      const double t = -o[a] / l[a];  // slide along the light back onto the slice plane
      cone_points.push_back(glm::dvec2((o[b] + l[b] * t) / spacing[b], (o[c] + l[c] * t) / spacing[c]));
    }
  }
  const SliceKernel spread = kernelFromPoints(cone_points);
  w.spread_offsets = spread.offsets;
  w.spread_weights = spread.weights;
  w.spread_reach = spread.reach;

  // The chain of rounded reads from node p at step k is the exact light ray through
  // p + eps_k, eps_k = round(k shift) - k shift, as long as extinction is read on that
  // ray (runConeSweep); lookups undo the per-slice offset eps_k, which would otherwise
  // show as slice-periodic stripes on thin layers.
  w.slice_offset.assign(w.na, glm::vec2(0.0f));
  for (int k = 0; k < w.na; ++k) {
    const int s = w.first + k * w.step;
    w.slice_offset[s] = glm::vec2(static_cast<float>(std::lround(k * w.shift.x) - k * w.shift.x),
                                  static_cast<float>(std::lround(k * w.shift.y) - k * w.shift.y));
  }
  return w;
}

ConeSweepStep coneSweepStep(const ConeSweepPlan& w, int k) {
  ConeSweepStep step;
  step.slice = w.first + k * w.step;
  step.upstream = glm::ivec2(static_cast<int>(std::lround(k * w.shift.x) - std::lround((k - 1) * w.shift.x)),
                             static_cast<int>(std::lround(k * w.shift.y) - std::lround((k - 1) * w.shift.y)));
  // The exact light ray passes this slice at p + eps_k and the previous one at p + eps_k +
  // shift (eps_k = round(k shift) - k shift, planConeSweep's slice offset).
  auto taps = [](glm::dvec2 o) {
    const double fb = std::floor(o.x), fc = std::floor(o.y);
    const float tb = static_cast<float>(o.x - fb), tc = static_cast<float>(o.y - fc);
    SliceTaps t;
    t.b0 = static_cast<int>(fb), t.c0 = static_cast<int>(fc);
    t.w[0] = (1 - tb) * (1 - tc), t.w[1] = tb * (1 - tc), t.w[2] = (1 - tb) * tc, t.w[3] = tb * tc;
    return t;
  };
  const glm::dvec2 eps(std::lround(k * w.shift.x) - k * w.shift.x, std::lround(k * w.shift.y) - k * w.shift.y);
  step.here = taps(eps);
  step.there = taps(eps + w.shift);
  return step;
}

glm::dvec3 shadingLookupOffset(const ExtinctionGrid& extinction, const ConeSweepPlan& plan, double offset_cells) {
  const double cell = std::max({extinction.spacing.x, extinction.spacing.y, extinction.spacing.z});
  return offset_cells * cell * plan.to_light;
}

namespace {

using detail::BilinearTaps;
using detail::coneSweepRow;
constexpr int kRowBlock = detail::kConeRowOverrun;

// The CPU sweep's padded slice buffers: `pad` nodes of empty space (Ill = 1, tau = 0)
// around each slice, enough for every tap of the plan, so that the row kernel needs no
// bounds checks; node (ib, ic) of a slice is at (ic + pad) * pb + ib + pad.
struct PaddedSlices {
  int pad = 0, pb = 0, pc = 0;
  explicit PaddedSlices(const ConeSweepPlan& w) {
    const int max_step_b = static_cast<int>(std::ceil(std::abs(w.shift.x))) + 1;
    const int max_step_c = static_cast<int>(std::ceil(std::abs(w.shift.y))) + 1;
    pad = w.spread_reach + std::max(max_step_b, max_step_c) + 2;
    pb = w.nb + 2 * pad, pc = w.nc + 2 * pad;
  }
  std::size_t at(int ib, int ic) const { return static_cast<std::size_t>(ic + pad) * pb + (ib + pad); }
};

// Runs the sweep. After each slice s but the face slice, on_slice(s, cur, prev) gets the
// padded buffers (PaddedSlices) of slice s and of the slice before it in travel (s -
// step). The face slice receives Ill = 1.
// `steps`: how many slices after the face slice to sweep (at most na - 1, the default);
// light travels one way, so a slice never depends on those after it and a shorter sweep
// gives the same values up to where it stops.
template <class OnSlice>
void runConeSweep(const ExtinctionGrid& extinction, const ConeSweepPlan& w, const PaddedSlices& padded,
                  OnSlice&& on_slice, int steps = -1) {
  if (steps < 0 || steps > w.na - 1) steps = w.na - 1;
  if (steps == 0) return;
  const int nb = w.nb, nc = w.nc, pb = padded.pb;
  // kRowBlock more at the end for the row kernel's overrun.
  const std::size_t buffer = static_cast<std::size_t>(pb) * padded.pc + kRowBlock;
  std::vector<float> prev_ill(buffer, 1.0f), cur_ill = prev_ill;
  std::vector<float> prev_tau(buffer, 0.0f), cur_tau = prev_tau;
  const std::vector<float>& tau_sweep = extinction.tau_by_axis[w.a];
  auto gatherTau = [&](int s, std::vector<float>& out) {
    for (int ic = 0; ic < nc; ++ic)
      std::memcpy(&out[padded.at(0, ic)], &tau_sweep[(static_cast<std::size_t>(s) * nc + ic) * nb], sizeof(float) * nb);
  };
  auto bilinearTaps = [&](const SliceTaps& t) {
    const std::ptrdiff_t base = static_cast<std::ptrdiff_t>(t.c0) * pb + t.b0;
    return BilinearTaps{{base, base + 1, base + pb, base + pb + 1}, {t.w[0], t.w[1], t.w[2], t.w[3]}};
  };

  gatherTau(w.first, prev_tau);
  const float half_ds = static_cast<float>(0.5 * w.ds);
  std::vector<std::ptrdiff_t> offsets(w.spread_offsets.size());
  for (int k = 1; k <= steps; ++k) {
    const ConeSweepStep step = coneSweepStep(w, k);
    const std::ptrdiff_t upstream = static_cast<std::ptrdiff_t>(step.upstream.y) * pb + step.upstream.x;
    for (std::size_t t = 0; t < offsets.size(); ++t)
      offsets[t] = upstream + static_cast<std::ptrdiff_t>(w.spread_offsets[t].y) * pb + w.spread_offsets[t].x;
    const BilinearTaps here = bilinearTaps(step.here), there = bilinearTaps(step.there);
    gatherTau(step.slice, cur_tau);
    tbb::parallel_for(0, nc, [&](int ic) {
      const std::size_t row = padded.at(0, ic);
      coneSweepRow(prev_ill.data() + row, offsets.data(), w.spread_weights.data(), static_cast<int>(offsets.size()),
                   cur_tau.data() + row, prev_tau.data() + row, here, there, half_ds, cur_ill.data() + row, nb);
    });
    on_slice(step.slice, static_cast<const float*>(cur_ill.data()), static_cast<const float*>(prev_ill.data()));
    std::swap(prev_ill, cur_ill);
    std::swap(prev_tau, cur_tau);
  }
}

}  // namespace

void* allocateLightVolumeBytes(std::size_t bytes) {
  constexpr std::size_t kHugePage = std::size_t{2} << 20;
  if (bytes < kHugePage) {
    void* p = std::malloc(bytes > 0 ? bytes : 1);
    if (!p) throw std::bad_alloc();
    return p;
  }
  const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (!p) throw std::bad_alloc();
#if defined(__linux__)
  madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without huge pages nothing changes
#endif
  return p;
}

LightVolume buildLightVolume(const ExtinctionGrid& extinction, const glm::dvec3& to_light, double aperture) {
  const ConeSweepPlan w = planConeSweep(extinction, to_light, aperture);
  const PaddedSlices padded(w);
  LightVolume lv;
  lv.dims = extinction.dims;
  lv.origin = extinction.origin;
  lv.spacing = extinction.spacing;
  lv.to_light = w.to_light;
  lv.aperture = aperture;
  lv.axis = w.a;
  lv.slice_offset = w.slice_offset;
  lv.ill.resize(extinction.nodeCount());
  const std::size_t slice_size = static_cast<std::size_t>(w.nb) * w.nc;
  std::fill_n(lv.ill.begin() + static_cast<std::ptrdiff_t>(w.first * slice_size), slice_size, 1.0f);
  runConeSweep(extinction, w, padded, [&](int s, const float* cur, const float*) {
    for (int ic = 0; ic < w.nc; ++ic)
      std::memcpy(lv.ill.data() + (static_cast<std::size_t>(s) * w.nc + ic) * w.nb, cur + padded.at(0, ic),
                  sizeof(float) * w.nb);
  });
  return lv;
}

std::vector<float> sweepShadingIlluminance(const ExtinctionGrid& extinction, const glm::dvec3& to_light,
                                           double aperture, double offset_cells, std::span<const ViewSample> samples) {
  const ConeSweepPlan w = planConeSweep(extinction, to_light, aperture);
  const PaddedSlices padded(w);
  std::vector<float> ill(samples.size(), 1.0f);
  const int a = w.a, b = w.b, c = w.c, na = w.na, nb = w.nb, nc = w.nc;
  if (na < 2 || nb < 2 || nc < 2) {  // no slab to sweep through: the stored volume's lookup
    const LightVolume lv = buildLightVolume(extinction, to_light, aperture);
    tbb::parallel_for(std::size_t{0}, samples.size(), [&](std::size_t i) {
      ill[i] = lv.shadingIlluminanceAt(glm::dvec3(samples[i].position), offset_cells);
    });
    return ill;
  }
  // Each sample's light-grid coordinate and the slab of its trilinear lookup
  // (shadingLookupSlab); the samples are bucketed by slab so that each is read while its
  // two slices are in the sweep's buffers. Samples outside the grid keep Ill = 1.
  const glm::dvec3 toward = shadingLookupOffset(extinction, w, offset_cells);
  std::vector<glm::vec3> g(samples.size());
  std::vector<int> slab(samples.size(), -1);
  tbb::parallel_for(std::size_t{0}, samples.size(), [&](std::size_t i) {
    shadingLookupSlab(extinction, w, toward, samples[i].position, &g[i], &slab[i]);
  });
  std::vector<std::size_t> begin(na + 1, 0);
  for (const int k0 : slab)
    if (k0 >= 0) ++begin[k0 + 1];
  for (int k = 0; k < na; ++k) begin[k + 1] += begin[k];
  // The samples in slab order, each slab's coordinates contiguous (along a, b, c), so
  // that the lookups run in vector lanes over them; padded by a vector of zeros, which
  // detail::sweptSlabLookup may read.
  const std::size_t in_grid = begin[na];
  std::vector<std::uint32_t> order(in_grid);
  std::vector<float> ga(in_grid + kRowBlock, 0.0f), gb(in_grid + kRowBlock, 0.0f), gc(in_grid + kRowBlock, 0.0f);
  {
    std::vector<std::size_t> next(begin.begin(), begin.end() - 1);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (slab[i] < 0) continue;
      const std::size_t at = next[slab[i]]++;
      order[at] = static_cast<std::uint32_t>(i);
      ga[at] = g[i][a], gb[at] = g[i][b], gc[at] = g[i][c];
    }
  }
  std::vector<float> ill_in_order(in_grid, 1.0f);
  // sampleLightVolume's lookup of slab k0's samples, slices k0 and k0 + 1 read from their
  // padded sweep buffers.
  auto readSlab = [&](int k0, const float* lower, const float* upper) {
    detail::SweptSlab s;
    s.lower = lower + padded.at(0, 0), s.upper = upper + padded.at(0, 0);
    s.row_stride = padded.pb, s.k0 = k0, s.na = na, s.nb = nb, s.nc = nc;
    s.lower_offset[0] = w.slice_offset[k0].x, s.lower_offset[1] = w.slice_offset[k0].y;
    s.upper_offset[0] = w.slice_offset[k0 + 1].x, s.upper_offset[1] = w.slice_offset[k0 + 1].y;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(begin[k0], begin[k0 + 1], 512), [&](const auto& r) {
      detail::sweptSlabLookup(ga.data() + r.begin(), gb.data() + r.begin(), gc.data() + r.begin(),
                              static_cast<int>(r.size()), s, ill_in_order.data() + r.begin());
    });
  };
  // The sweep stops at the last slab that holds a sample (in travel order). A planner
  // view's samples are the surfaces facing the viewer: for a light near the view axis
  // the far part of the box holds none; for oblique lights they span most of the sweep
  // axis, and the stop saves little (docs/benchmarks.md). Slab k0 is read at slice
  // k0 + 1 (travelling up) or k0 (travelling down).
  int steps = 0;
  for (int k0 = 0; k0 < na - 1; ++k0)
    if (begin[k0 + 1] > begin[k0]) steps = std::max(steps, sweepStepsThroughSlab(w, k0));
  runConeSweep(
      extinction, w, padded,
      [&](int s, const float* cur, const float* prev) {
        // cur is slice s, prev slice s - step: the slab between them is k0 = min(s, s - step).
        if (w.step < 0)
          readSlab(s, cur, prev);
        else
          readSlab(s - 1, prev, cur);
      },
      steps);
  tbb::parallel_for(std::size_t{0}, in_grid, [&](std::size_t j) { ill[order[j]] = ill_in_order[j]; });
  return ill;
}

}  // namespace keylight
