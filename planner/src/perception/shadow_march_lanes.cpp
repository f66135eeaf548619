// Highway's run-time dispatch: this file is compiled once per target by foreach_target.h.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "perception/shadow_march_lanes.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include "perception/shadow_march_lanes.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

#ifndef KEYLIGHT_SHADOW_MARCH_LANES_TABLE
#define KEYLIGHT_SHADOW_MARCH_LANES_TABLE
namespace keylight::kernels::detail {
// Refilling the lanes of a finished group: lane j of fill mask f takes the ray that is
// popcount(f & ((1 << j) - 1)) after the group's next one, so the refills read the rays in
// order. Per mask of up to eight lanes, each lane's offset; a table lookup of the eight
// rays loaded from `next` puts them there (an expanding load, which Highway 1.0 lacks).
constexpr std::array<std::array<std::int64_t, 8>, 256> makeRefillOffsets() {
  std::array<std::array<std::int64_t, 8>, 256> t{};
  for (unsigned f = 0; f < 256; ++f)
    for (unsigned j = 0; j < 8; ++j) t[f][j] = std::popcount(f & ((1u << j) - 1u));
  return t;
}
alignas(64) inline constexpr std::array<std::array<std::int64_t, 8>, 256> kRefillOffsets = makeRefillOffsets();
}  // namespace keylight::kernels::detail
#endif

HWY_BEFORE_NAMESPACE();
namespace keylight::kernels {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// Up to eight rays per vector (the refill table's width): eight on AVX-512, four on AVX2;
// narrower targets march ray by ray (ShadowMarchRaysInLanesImpl).
using D = hn::CappedTag<double, 8>;
using DI = hn::Rebind<std::int32_t, D>;
using DF = hn::Rebind<float, D>;
using V = hn::Vec<D>;
using M = hn::Mask<D>;

// One group of lanes: each lane one ray's state (position, step, steps taken, step count,
// wedge-map offset, id), the group's rays [next, end) still to start.
struct MarchLanes {
  V ex, ey, ez, dx, dy, dz, k, steps, wedge_offset, id;
  M active, left_surface, done;
  int next = 0, end = 0;
};

struct MarchConstants {
  V one, half, zero, w, h, sx, sy, near, tolerance, thickness;
  hn::Vec<DI> row;
};

HWY_INLINE unsigned bitsOf(D d, M m) {
  std::uint8_t bits[8] = {};
  hn::StoreMaskBits(d, m, bits);
  return bits[0];
}

HWY_INLINE M maskOf(D d, unsigned b) {
  const std::uint8_t bits[8] = {static_cast<std::uint8_t>(b)};
  return hn::LoadMaskBits(d, bits);
}

// One iteration of one group: refill its finished lanes, then one step of each (the loop
// body of kl_shadow_march). False when the group has no ray left.
HWY_INLINE bool MarchLanesStep(MarchLanes& g, const MarchConstants& c, const MarchRays& rays, const float* depth_buffer,
                               const float* wedge_min, MarchHits* hits) {
  const D d;
  const DI di;
  const DF df;
  unsigned fill = bitsOf(d, g.done);
  const int remaining = g.end - g.next;
  if (std::popcount(fill) > remaining) {  // the lowest `remaining` lanes of fill
    unsigned keep = 0;
    for (int taken = 0; taken < remaining; ++taken) keep |= fill & (0u - fill), fill &= fill - 1u;
    fill = keep;
  }
  const M m = maskOf(d, fill);
  g.active = hn::Or(hn::AndNot(g.done, g.active), m);
  if (hn::AllFalse(d, g.active)) return false;
  // The refill runs whether or not a lane finished (with an empty mask it changes
  // nothing): a lane finishes at about every other step, so a branch on it would be
  // mispredicted about as often.
  const auto offsets = hn::SetTableIndices(d, detail::kRefillOffsets[fill].data());
  const std::size_t at = static_cast<std::size_t>(g.next);  // the arrays are padded (MarchRays::kPadding)
  const auto refill = [&](V& lane, const std::vector<double>& from) HWY_ATTR {
    lane = hn::IfThenElse(m, hn::TableLookupLanes(hn::LoadU(d, from.data() + at), offsets), lane);
  };
  refill(g.ex, rays.ex), refill(g.ey, rays.ey), refill(g.ez, rays.ez);
  refill(g.dx, rays.dx), refill(g.dy, rays.dy), refill(g.dz, rays.dz);
  refill(g.steps, rays.steps), refill(g.wedge_offset, rays.wedge_offset), refill(g.id, rays.id);
  g.k = hn::IfThenElse(m, c.zero, g.k);
  g.left_surface = hn::AndNot(m, g.left_surface);
  g.next += std::popcount(fill);

  const V inv = hn::Div(c.one, g.ez);
  // (e.x * inv * sx + 1.0) * 0.5 * W and (1.0 - e.y * inv * sy) * 0.5 * H
  const V qx = hn::Mul(hn::Mul(hn::Add(hn::Mul(hn::Mul(g.ex, inv), c.sx), c.one), c.half), c.w);
  const V qy = hn::Mul(hn::Mul(hn::Sub(c.one, hn::Mul(hn::Mul(g.ey, inv), c.sy)), c.half), c.h);
  M valid = hn::And(g.active, hn::And(hn::Lt(g.k, g.steps), hn::Gt(g.ez, c.near)));
  valid = hn::And(valid,
                  hn::And(hn::And(hn::Ge(qx, c.zero), hn::Ge(qy, c.zero)), hn::And(hn::Lt(qx, c.w), hn::Lt(qy, c.h))));
  // The pixel (0 in the other lanes, whose positions may be anything).
  const hn::Vec<DI> ix = hn::DemoteTo(di, hn::IfThenElseZero(valid, qx));
  const hn::Vec<DI> iy = hn::DemoteTo(di, hn::IfThenElseZero(valid, qy));
  const hn::Vec<DI> qi = hn::Add(hn::Mul(iy, c.row), ix);
  const V seen = hn::PromoteTo(d, hn::GatherIndex(df, depth_buffer, qi));
  const V seen_front = hn::Sub(seen, c.tolerance);
  M go_on = valid;
  if (wedge_min) {
    const hn::Vec<DI> wi = hn::Add(hn::DemoteTo(di, hn::IfThenElseZero(valid, g.wedge_offset)), qi);
    const V wedge = hn::PromoteTo(d, hn::GatherIndex(df, wedge_min, wi));
    go_on = hn::AndNot(hn::Lt(g.ez, hn::Sub(wedge, c.tolerance)), valid);
  }
  const M leave = hn::And(hn::AndNot(g.left_surface, go_on), hn::Lt(g.ez, seen_front));
  const M hit = hn::And(hn::And(go_on, g.left_surface),
                        hn::And(hn::Ge(g.ez, seen_front), hn::Le(g.ez, hn::Add(seen, c.thickness))));
  if (!hn::AllFalse(d, hit)) {
    alignas(64) double qxa[8], qya[8], seena[8], ida[8];
    hn::Store(qx, d, qxa), hn::Store(qy, d, qya), hn::Store(seen, d, seena), hn::Store(g.id, d, ida);
    for (unsigned b = bitsOf(d, hit); b != 0u; b &= b - 1u) {
      const int j = std::countr_zero(b);
      const std::size_t r = static_cast<std::size_t>(ida[j]);
      hits->found[r] = 1;
      hits->q[r] = {qxa[j], qya[j], seena[j]};
    }
  }
  g.done = hn::AndNot(hn::AndNot(hit, go_on), g.active);  // stopped, left or hit
  g.left_surface = hn::Or(g.left_surface, leave);
  g.ex = hn::Add(g.ex, g.dx);
  g.ey = hn::Add(g.ey, g.dy);
  g.ez = hn::Add(g.ez, g.dz);
  g.k = hn::Add(g.k, c.one);
  return true;
}

// Four groups of lanes, each over its own quarter of the rays, run side by side, so that
// the processor overlaps their dependency chains (division, gathers).
void ShadowMarchRaysInLanesImpl(const MarchRays& rays, const float* depth_buffer, const float* wedge_maps, int W, int H,
                                double sx, double sy, double tolerance, double thickness, MarchHits* hits) {
  const D d;
  // Fewer than four lanes (SSE4 and narrower) cost more than the scalar march's loop
  // (docs/benchmarks.md, "The shadow march's lanes"): march ray by ray there.
  if (hn::Lanes(d) < 4) {
    shadowMarchRays(rays, depth_buffer, wedge_maps, W, H, sx, sy, tolerance, thickness, hits);
    return;
  }
  MarchConstants c;
  c.one = hn::Set(d, 1.0), c.half = hn::Set(d, 0.5), c.zero = hn::Zero(d);
  c.w = hn::Set(d, static_cast<double>(W)), c.h = hn::Set(d, static_cast<double>(H));
  c.sx = hn::Set(d, sx), c.sy = hn::Set(d, sy);
  c.near = hn::Set(d, 1e-9), c.tolerance = hn::Set(d, tolerance), c.thickness = hn::Set(d, thickness);
  c.row = hn::Set(DI(), W);
  constexpr int kGroups = 4;
  const int n = static_cast<int>(rays.size());
  MarchLanes g[kGroups];
  for (int i = 0; i < kGroups; ++i) {
    g[i].ex = g[i].ey = g[i].ez = g[i].dx = g[i].dy = g[i].dz = c.zero;
    g[i].k = g[i].steps = g[i].wedge_offset = g[i].id = c.zero;
    g[i].active = g[i].left_surface = hn::FirstN(d, 0);
    g[i].done = hn::FirstN(d, hn::Lanes(d));
    g[i].next = static_cast<int>(static_cast<long>(n) * i / kGroups);
    g[i].end = static_cast<int>(static_cast<long>(n) * (i + 1) / kGroups);
  }
  for (;;) {
    bool any = false;
#pragma GCC unroll 4
    for (int i = 0; i < kGroups; ++i) any |= MarchLanesStep(g[i], c, rays, depth_buffer, wedge_maps, hits);
    if (!any) break;
  }
}

// shadowContourRays in lanes: a foreground pixel per lane, the contour test and the ray's
// set-up (shadowRay, stepsInsideBox, marchOctant) with the same IEEE operations in the
// same order, and the contour pixels' rays packed into `rays` in scan order (compressed
// stores), without the scalar loop's branch per pixel. The box's exit distance is taken
// over the axes along which the light moves (the same for every ray of the direction),
// and the step count is kept in double: trunc(t / step) + 1, clamped at 0, which is the
// scalar int arithmetic wherever t / step is below 2^31.
void ShadowContourRaysInLanesImpl(const ForegroundPixels& fg, const float* grad_x, const float* grad_y,
                                  double min_contrast2, const ShadowMarchFrame& f, int pixels, MarchRays* rays,
                                  double* ray_pixel) {
  const D d;
  const DF df;
  const std::size_t N = hn::Lanes(d);
  // Narrower than eight doubles (AVX2 and below, whose compressed stores Highway emulates)
  // the lanes cost more than the scalar pass (docs/benchmarks.md, "The contour pass in
  // lanes"): the scalar pass there.
  if (N < 8) {
    shadowContourRays(fg, grad_x, grad_y, min_contrast2, f, pixels, rays, ray_pixel);
    return;
  }
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0), inf = hn::Set(d, HUGE_VAL);
  const V min_c2 = hn::Set(d, min_contrast2);
  const V eye_off[3] = {hn::Set(d, f.eye_offset.x), hn::Set(d, f.eye_offset.y), hn::Set(d, f.eye_offset.z)};
  const V world_off[3] = {hn::Set(d, f.world_offset.x), hn::Set(d, f.world_offset.y), hn::Set(d, f.world_offset.z)};
  const V lx = hn::Set(d, f.l_eye.x), ly = hn::Set(d, f.l_eye.y), lz = hn::Set(d, f.l_eye.z);
  const V sx = hn::Set(d, f.sx), sy = hn::Set(d, f.sy);
  const V w = hn::Set(d, static_cast<double>(f.W)), h = hn::Set(d, static_cast<double>(f.H));
  const V map_size = hn::Set(d, static_cast<double>(pixels));
  const V two = hn::Set(d, 2.0), four = hn::Set(d, 4.0);
  // The axes along which the ray leaves the box (kl_steps_inside_box): the bound it
  // meets, and the light's component, per axis; the others never bound it.
  int exit_axes = 0;
  int axis[3];
  V bound[3], dir[3];
  for (int a = 0; a < 3; ++a) {
    const double da = f.to_light[a];
    if (!(da > 1e-12) && !(da < -1e-12)) continue;
    axis[exit_axes] = a;
    bound[exit_axes] = hn::Set(d, da > 1e-12 ? f.box_hi[a] : f.box_lo[a]);
    dir[exit_axes] = hn::Set(d, da);
    ++exit_axes;
  }
  std::size_t out = rays->count;
  for (std::size_t i = 0; i < fg.count; i += N) {
    const V gx = hn::PromoteTo(d, hn::LoadU(df, grad_x + i));
    const V gy = hn::PromoteTo(d, hn::LoadU(df, grad_y + i));
    const M contour =
        hn::AndNot(hn::Lt(hn::Add(hn::Mul(gx, gx), hn::Mul(gy, gy)), min_c2), hn::FirstN(d, fg.count - i));
    if (hn::AllFalse(d, contour)) continue;
    const V step = hn::LoadU(d, fg.step + i);
    const V ex = hn::Add(hn::LoadU(d, fg.eye[0] + i), eye_off[0]);
    const V ey = hn::Add(hn::LoadU(d, fg.eye[1] + i), eye_off[1]);
    const V ez = hn::Add(hn::LoadU(d, fg.eye[2] + i), eye_off[2]);
    V t_exit = inf;
    for (int j = 0; j < exit_axes; ++j) {
      const V s = hn::Add(hn::LoadU(d, fg.world[axis[j]] + i), world_off[axis[j]]);
      const V t = hn::Div(hn::Sub(bound[j], s), dir[j]);
      t_exit = hn::IfThenElse(hn::Lt(t, t_exit), t, t_exit);
    }
    V steps = hn::Add(hn::Trunc(hn::Div(t_exit, step)), one);
    steps = hn::IfThenElseZero(hn::And(hn::Lt(t_exit, inf), hn::Gt(steps, zero)), steps);
    // kl_march_octant: (lx ez - ex lz) sx W and -(ly ez - ey lz) sy H.
    const V mx = hn::Mul(hn::Mul(hn::Sub(hn::Mul(lx, ez), hn::Mul(ex, lz)), sx), w);
    const V my = hn::Mul(hn::Mul(hn::Neg(hn::Sub(hn::Mul(ly, ez), hn::Mul(ey, lz))), sy), h);
    V octant = hn::IfThenElseZero(hn::Lt(mx, zero), one);
    octant = hn::Add(octant, hn::IfThenElseZero(hn::Lt(my, zero), two));
    octant = hn::Add(octant, hn::IfThenElseZero(hn::Gt(hn::Abs(my), hn::Abs(mx)), four));
    hn::CompressBlendedStore(ex, contour, d, rays->ex.data() + out);
    hn::CompressBlendedStore(ey, contour, d, rays->ey.data() + out);
    hn::CompressBlendedStore(ez, contour, d, rays->ez.data() + out);
    hn::CompressBlendedStore(hn::Mul(step, lx), contour, d, rays->dx.data() + out);
    hn::CompressBlendedStore(hn::Mul(step, ly), contour, d, rays->dy.data() + out);
    hn::CompressBlendedStore(hn::Mul(step, lz), contour, d, rays->dz.data() + out);
    hn::CompressBlendedStore(steps, contour, d, rays->steps.data() + out);
    hn::CompressBlendedStore(hn::Mul(octant, map_size), contour, d, rays->wedge_offset.data() + out);
    const V index = hn::Iota(d, static_cast<double>(i));
    out += hn::CompressBlendedStore(index, contour, d, ray_pixel + out);
  }
  for (std::size_t r = rays->count; r < out; ++r) rays->id[r] = static_cast<double>(r);
  rays->count = out;
}

}  // namespace HWY_NAMESPACE
}  // namespace keylight::kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace keylight::kernels {
HWY_EXPORT(ShadowMarchRaysInLanesImpl);
HWY_EXPORT(ShadowContourRaysInLanesImpl);

void shadowMarchRaysInLanes(const MarchRays& rays, const float* depth_buffer, const float* wedge_maps, int W, int H,
                            double sx, double sy, double tolerance, double thickness, MarchHits* hits) {
  HWY_DYNAMIC_DISPATCH(ShadowMarchRaysInLanesImpl)
  (rays, depth_buffer, wedge_maps, W, H, sx, sy, tolerance, thickness, hits);
}

void shadowContourRaysInLanes(const ForegroundPixels& fg, const float* grad_x, const float* grad_y,
                              double min_contrast2, const ShadowMarchFrame& f, int pixels, MarchRays* rays,
                              double* ray_pixel) {
  HWY_DYNAMIC_DISPATCH(ShadowContourRaysInLanesImpl)(fg, grad_x, grad_y, min_contrast2, f, pixels, rays, ray_pixel);
}
}  // namespace keylight::kernels
#endif  // HWY_ONCE
