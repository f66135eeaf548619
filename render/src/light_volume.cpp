#include <keylight/render/light_volume.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <cmath>
#include <map>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace keylight {
namespace {

// A weighted gather from integer offsets of the previous slice.
struct SliceKernel {
  std::vector<std::pair<int, int>> offsets;  // (db, dc) in nodes
  std::vector<float> weights;                // sums to 1
  int reach = 0;                             // max |offset| component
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
    k.offsets.push_back(offset);
    k.weights.push_back(static_cast<float>(weight));
    k.reach = std::max({k.reach, std::abs(offset.first), std::abs(offset.second)});
  }
  float total = 0.0f;
  for (float x : k.weights) total += x;
  for (float& x : k.weights) x /= total;
  return k;
}

// exp(x) for x <= 0 to a relative error below 2e-7, as plain arithmetic that the
// compiler vectorises (std::exp does not): x = n ln 2 + r, |r| <= ln 2 / 2, a degree-6
// polynomial for e^r, and 2^n through the exponent bits. Underflows to 0 below -87.
inline float expNonPositive(float x) {
  x = std::max(x, -87.0f);
  // Round to nearest for y <= 0 with one truncating conversion (no libm call).
  const float n = -static_cast<float>(static_cast<int>(0.5f - x * 1.44269504088896341f));
  const float r = x - n * 0.693145751953125f - n * 1.42860682030941723212e-6f;
  float p = 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const std::int32_t bits = (static_cast<std::int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

constexpr int kMaxRow = 256;  // row chunk of the sweep's inner loops

}  // namespace

ExtinctionGrid buildExtinctionGrid(const ClassifiedVolume& volume, int resolution) {
  if (resolution < 2) throw std::invalid_argument("light-volume resolution must be at least 2");
  ExtinctionGrid grid;
  grid.dims = glm::min(volume.dims, glm::ivec3(resolution));
  grid.origin = volume.boundsMin();
  grid.spacing = (volume.boundsMax() - volume.boundsMin()) / glm::dvec3(grid.dims - 1);
  grid.tau.resize(static_cast<std::size_t>(grid.dims.x) * grid.dims.y * grid.dims.z);

  // Node n sits at voxel coordinate n * ratio; it averages the voxels within one node
  // spacing with tent weights (separable), which for ratio 1 is the voxel itself.
  const glm::dvec3 ratio = glm::dvec3(volume.dims - 1) / glm::dvec3(grid.dims - 1);
  auto tentTaps = [](int n, double r, int voxels) {
    std::vector<std::vector<std::pair<int, float>>> taps(n);
    for (int i = 0; i < n; ++i) {
      const double c = i * r;
      const double half = std::max(r, 1.0);
      const int lo = std::max(0, static_cast<int>(std::ceil(c - half + 1e-9)));
      const int hi = std::min(voxels - 1, static_cast<int>(std::floor(c + half - 1e-9)));
      double total = 0.0;
      for (int v = lo; v <= hi; ++v) total += 1.0 - std::abs(v - c) / half;
      for (int v = lo; v <= hi; ++v)
        taps[i].push_back({v, static_cast<float>((1.0 - std::abs(v - c) / half) / total)});
      if (taps[i].empty()) taps[i].push_back({std::clamp(static_cast<int>(std::lround(c)), 0, voxels - 1), 1.0f});
    }
    return taps;
  };
  const auto tx = tentTaps(grid.dims.x, ratio.x, volume.dims.x);
  const auto ty = tentTaps(grid.dims.y, ratio.y, volume.dims.y);
  const auto tz = tentTaps(grid.dims.z, ratio.z, volume.dims.z);
  const auto voxel = [&](int x, int y, int z) {
    return volume.voxel_extinction[(static_cast<std::size_t>(z) * volume.dims.y + y) * volume.dims.x + x];
  };
  tbb::parallel_for(0, grid.dims.z, [&](int k) {
    for (int j = 0; j < grid.dims.y; ++j) {
      for (int i = 0; i < grid.dims.x; ++i) {
        double sum = 0.0;
        for (const auto& [z, wz] : tz[k])
          for (const auto& [y, wy] : ty[j])
            for (const auto& [x, wx] : tx[i]) sum += static_cast<double>(wx * wy * wz) * voxel(x, y, z);
        grid.tau[(static_cast<std::size_t>(k) * grid.dims.y + j) * grid.dims.x + i] = static_cast<float>(sum);
      }
    }
  });
  // The same values slice-major along each axis, so that a sweep reads whole rows.
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const std::size_t stride[3] = {1, static_cast<std::size_t>(grid.dims.x),
                                   static_cast<std::size_t>(grid.dims.x) * grid.dims.y};
    auto& out = grid.tau_by_axis[a];
    out.resize(grid.tau.size());
    tbb::parallel_for(0, grid.dims[a], [&](int s) {
      for (int ic = 0; ic < grid.dims[c]; ++ic)
        for (int ib = 0; ib < grid.dims[b]; ++ib)
          out[(static_cast<std::size_t>(s) * grid.dims[c] + ic) * grid.dims[b] + ib] =
              grid.tau[s * stride[a] + ib * stride[b] + ic * stride[c]];
    });
  }
  return grid;
}

float LightVolume::illuminanceAt(const glm::dvec3& world) const {
  const glm::dvec3 g = gridCoordinate(world);
  if (glm::any(glm::lessThan(g, glm::dvec3(0.0))) || glm::any(glm::greaterThan(g, glm::dvec3(dims - 1))))
    return 1.0f;
  return sampleLightVolume(view(), glm::vec3(g));
}

LightVolume buildLightVolume(const ExtinctionGrid& extinction, const glm::dvec3& to_light_in,
                             double aperture) {
  const double length = glm::length(to_light_in);
  if (!(length > 0.0) || !std::isfinite(length)) throw std::invalid_argument("light direction must be a non-zero vector");
  if (!(aperture >= 0.0) || aperture >= std::numbers::pi) throw std::invalid_argument("cone aperture must lie in [0, pi)");
  const glm::dvec3 l = to_light_in / length;

  LightVolume lv;
  lv.dims = extinction.dims;
  lv.origin = extinction.origin;
  lv.spacing = extinction.spacing;
  lv.to_light = l;
  lv.aperture = aperture;
  lv.ill.assign(extinction.tau.size(), 1.0f);

  // Sweep along the axis most aligned with the light, from the face that sees it.
  const glm::dvec3 al = glm::abs(l);
  const int a = (al.x >= al.y && al.x >= al.z) ? 0 : (al.y >= al.z ? 1 : 2);
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  const int na = lv.dims[a], nb = lv.dims[b], nc = lv.dims[c];
  const int first = l[a] > 0.0 ? na - 1 : 0;
  const int step = l[a] > 0.0 ? -1 : 1;

  // Upstream point one slice toward the light: path length ds, in-slice shift (grid units).
  const double ds = lv.spacing[a] / al[a];
  const glm::dvec2 shift(l[b] * ds / lv.spacing[b], l[c] * ds / lv.spacing[c]);

  // Cone cross-section: a disk of radius ds tan(aperture/2) perpendicular to the light,
  // sampled on a sunflower pattern (uniform in area) and projected along the light onto
  // the previous slice, around the upstream node.
  std::vector<glm::dvec2> cone_points;
  const double radius = ds * std::tan(0.5 * aperture);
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
      cone_points.push_back(glm::dvec2((o[b] + l[b] * t) / lv.spacing[b], (o[c] + l[c] * t) / lv.spacing[c]));
    }
  }
  const SliceKernel spread = kernelFromPoints(cone_points);

  // The upstream point is followed Bresenham-style: slice k reads the node at the
  // rounded accumulated shift, so illuminance is never resampled between slices and a
  // hard shadow (aperture 0) is not blurred by repeated bilinear interpolation
  // (numerical diffusion).
  const int max_step_b = static_cast<int>(std::ceil(std::abs(shift.x))) + 1;
  const int max_step_c = static_cast<int>(std::ceil(std::abs(shift.y))) + 1;
  const int pad = spread.reach + std::max(max_step_b, max_step_c) + 2;
  const int pb = nb + 2 * pad, pc = nc + 2 * pad;
  // Padded slice buffers: outside the grid Ill = 1 and tau = 0 (empty space), so the
  // inner loop needs no bounds checks.
  std::vector<float> prev_ill(static_cast<std::size_t>(pb) * pc, 1.0f), cur_ill = prev_ill;
  std::vector<float> prev_tau(static_cast<std::size_t>(pb) * pc, 0.0f), cur_tau = prev_tau;
  auto padded = [&](int ib, int ic) { return static_cast<std::size_t>(ic + pad) * pb + (ib + pad); };
  const std::vector<float>& tau_sweep = extinction.tau_by_axis[a];
  auto gatherTau = [&](int s, std::vector<float>& out) {
    for (int ic = 0; ic < nc; ++ic)
      std::memcpy(&out[padded(0, ic)], &tau_sweep[(static_cast<std::size_t>(s) * nc + ic) * nb], sizeof(float) * nb);
  };

  // The chain of rounded reads from node p at step k is the exact light ray through
  // p + eps_k, eps_k = round(k shift) - k shift, as long as extinction is read on that
  // ray (below); lookups undo the per-slice offset eps_k, which would otherwise show as
  // slice-periodic stripes on thin layers.
  lv.axis = a;
  lv.slice_offset.assign(na, glm::vec2(0.0f));
  for (int k = 0; k < na; ++k) {
    const int s = first + k * step;
    lv.slice_offset[s] = glm::vec2(static_cast<float>(std::lround(k * shift.x) - k * shift.x),
                                   static_cast<float>(std::lround(k * shift.y) - k * shift.y));
  }

  gatherTau(first, prev_tau);  // the face slice receives Ill = 1 (already set)
  const float half_ds = static_cast<float>(0.5 * ds);
  std::vector<std::ptrdiff_t> offsets(spread.offsets.size());
  // Bilinear taps at a fractional in-slice offset (relative to the node).
  struct Taps {
    std::ptrdiff_t at[4];
    float w[4];
  };
  auto bilinearTaps = [&](glm::dvec2 o) {
    const double fb = std::floor(o.x), fc = std::floor(o.y);
    const float tb = static_cast<float>(o.x - fb), tc = static_cast<float>(o.y - fc);
    const std::ptrdiff_t base = static_cast<std::ptrdiff_t>(fc) * pb + static_cast<std::ptrdiff_t>(fb);
    return Taps{{base, base + 1, base + pb, base + pb + 1},
                {(1 - tb) * (1 - tc), tb * (1 - tc), (1 - tb) * tc, tb * tc}};
  };
  int k = 1;
  for (int s = first + step; s >= 0 && s < na; s += step, ++k) {
    const int db = static_cast<int>(std::lround(k * shift.x) - std::lround((k - 1) * shift.x));
    const int dc = static_cast<int>(std::lround(k * shift.y) - std::lround((k - 1) * shift.y));
    const std::ptrdiff_t upstream = static_cast<std::ptrdiff_t>(dc) * pb + db;
    for (std::size_t t = 0; t < offsets.size(); ++t)
      offsets[t] = upstream + static_cast<std::ptrdiff_t>(spread.offsets[t].second) * pb + spread.offsets[t].first;
    // Extinction is read on the exact light ray (bilinear), which passes this slice at
    // p + eps_k and the previous one at p + eps_k + shift.
    const glm::dvec2 eps(std::lround(k * shift.x) - k * shift.x, std::lround(k * shift.y) - k * shift.y);
    const Taps here = bilinearTaps(eps), there = bilinearTaps(eps + shift);
    gatherTau(s, cur_tau);
    tbb::parallel_for(0, nc, [&](int ic) {
      // One row at a time, tap by tap, so that every inner loop runs over contiguous
      // floats and vectorises.
      const std::size_t row = padded(0, ic);
      float* out = cur_ill.data() + row;
      float tau[kMaxRow];
      for (int ib0 = 0; ib0 < nb; ib0 += kMaxRow) {
        const int n = std::min(kMaxRow, nb - ib0);
        float* o = out + ib0;
        for (int ib = 0; ib < n; ++ib) o[ib] = 0.0f, tau[ib] = 0.0f;
        for (std::size_t t = 0; t < offsets.size(); ++t) {
          const float w = spread.weights[t];
          const float* src = prev_ill.data() + row + ib0 + offsets[t];
          for (int ib = 0; ib < n; ++ib) o[ib] += w * src[ib];
        }
        for (int t = 0; t < 4; ++t) {
          const float wh = here.w[t], wt = there.w[t];
          const float* h = cur_tau.data() + row + ib0 + here.at[t];
          const float* u = prev_tau.data() + row + ib0 + there.at[t];
          for (int ib = 0; ib < n; ++ib) tau[ib] += wh * h[ib] + wt * u[ib];
        }
        for (int ib = 0; ib < n; ++ib) o[ib] *= expNonPositive(-half_ds * tau[ib]);
      }
      std::memcpy(lv.ill.data() + (static_cast<std::size_t>(s) * nc + ic) * nb, out, sizeof(float) * nb);
    });
    std::swap(prev_ill, cur_ill);
    std::swap(prev_tau, cur_tau);
  }
  return lv;
}

}  // namespace keylight
