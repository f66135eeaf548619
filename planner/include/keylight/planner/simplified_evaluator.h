#pragma once
// The simplified key-light evaluation of section 5: everything that does not depend on
// the candidate direction is gathered once per view, so that scoring a direction costs a
// pass over small tables instead of a rendering.
//
// - Global effects: the 13 light volumes of the 8 basis directions (global_effects.h),
//   reduced per pixel (visibility-weighted Ill of the pixel, Ill at its surface, the veil
//   of its translucent layer) and interpolated bilinearly for any direction.
// - C_local (Eq. 7): a 2D normal table (default 64 x 64 bins of the eye-frame normal in
//   spherical coordinates); bin b holds, per basis k, sum vis Ill_k / dL_k of its samples,
//   so C_local(l) = sum_b w_l(n_b, l, v) sum_k beta_k(l) T_k(b), with the eye ray taken as
//   the view axis (the table is built in one pass, regardless of the light direction).
// - C_shadow (Eqs. 8-9): on the depth buffer (the planner's image, default 128^2): contour
//   pixels from the interpolated Ill image; the occluder is found by marching toward the
//   light against the depth buffer (the first point at or behind the visible surface),
//   which is NOTES.md reading 4's "the caster is the visible surface at its projection"
//   (CasterSearch::DepthBuffer; the accurate evaluator applies the same rule with it).
//   Eq. 9 is then shadowTermOfPairs(): the guarded |corr| times the shadow-amount factor.
// - C_aerial (Eq. 10): per pixel with a translucent layer, dep and w_aerial are fixed; the
//   veil and the surface's Ill are interpolated from the basis.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace keylight {

// Per-pixel math of the simplified shadow term, as plain inline functions over plain
// values and pointers so that a CUDA kernel can call them too.
namespace simplified {

// The march of one contour pixel toward the light (Eqs. 8-9, NOTES.md reading 4), in eye
// coordinates (right, up, depth): from e, `steps` steps of de, each projected onto the
// depth buffer (W x H, +inf where the ray meets nothing; sx, sy the projection's scales).
// The ray must first leave the receiving surface (be in front of the depth buffer by
// `tolerance`); then the first step at or just behind the visible surface (within
// [seen - tolerance, seen + thickness]) is the caster, returned in *q as (pixel x,
// pixel y, seen depth). False when the ray leaves the image, the box (`steps`) or the
// eye's side of the image plane first.
//
// wedge_min (may be null): wedgeMinDepth() of the octant of the march's image-space
// direction. With it the march stops as soon as the ray (whose depth only falls, de.z
// < 0) is in front of every depth ahead of it by the tolerance: no later step can then
// meet a caster, so the result is the same as without it, bit for bit.
inline bool shadowMarch(glm::dvec3 e, const glm::dvec3& de, int steps, const float* depth_buffer,
                        const float* wedge_min, int W, int H, double sx, double sy, double tolerance,
                        double thickness, glm::dvec3* q) {
  bool left_surface = false;
  if (!(de.z < 0.0)) wedge_min = nullptr;  // the bound needs a falling depth
  for (int k = 0; k < steps; ++k, e += de) {
    if (e.z <= 1e-9) break;
    const double inv = 1.0 / e.z;
    const double qxf = (e.x * inv * sx + 1.0) * 0.5 * W, qyf = (1.0 - e.y * inv * sy) * 0.5 * H;
    if (qxf < 0.0 || qyf < 0.0 || qxf >= W || qyf >= H) break;
    const int qi = static_cast<int>(qyf) * W + static_cast<int>(qxf);
    // In front of everything ahead (wedge_min <= seen here and at every later step).
    if (wedge_min && e.z < static_cast<double>(wedge_min[qi]) - tolerance) break;
    const float seen = depth_buffer[qi];
    // The ray must first leave the receiving surface (be in free space in front of
    // the depth buffer) before meeting the visible surface again: otherwise a surface
    // facing the viewer would "occlude" itself within the tolerance.
    if (!left_surface) {
      left_surface = e.z < seen - tolerance;
      continue;
    }
    // At the visible surface, or just behind it: the caster. Far behind it the ray
    // passes under what the depth buffer shows (a height field has no back side),
    // which is not an occlusion (the usual thickness bound of screen-space shadows).
    if (e.z >= seen - tolerance && e.z <= seen + thickness) {
      *q = {qxf, qyf, seen};
      return true;
    }
  }
  return false;
}

// The number of march steps of length `step` from `start` along `dir` until the ray
// leaves the box [lo, hi] (nothing can occlude beyond it).
inline int stepsInsideBox(const glm::dvec3& start, const glm::dvec3& dir, double step, const glm::dvec3& lo,
                          const glm::dvec3& hi) {
  double t_exit = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (dir[a] > 1e-12) t_exit = std::min(t_exit, (hi[a] - start[a]) / dir[a]);
    else if (dir[a] < -1e-12) t_exit = std::min(t_exit, (lo[a] - start[a]) / dir[a]);
  }
  return std::isfinite(t_exit) ? std::max(0, static_cast<int>(t_exit / step) + 1) : 0;
}

// Many marches at once (structure of arrays, one entry per ray): each ray's first
// position and step in eye coordinates, its step count, the offset of its octant's
// wedgeMinDepth() map in an array of the eight maps one after the other, and its id (its
// index, unless the caller says otherwise). All doubles, so that vector lanes can load
// them alike.
struct MarchRays {
  std::vector<double> ex, ey, ez, dx, dy, dz, steps, wedge_offset, id;
  std::size_t count = 0;  // rays; the arrays hold at least kPadding more after them
  static constexpr std::size_t kPadding = 8;
  // Room for `capacity` rays (and the padding); drops the rays.
  void reset(std::size_t capacity) {
    for (auto* v : {&ex, &ey, &ez, &dx, &dy, &dz, &steps, &wedge_offset, &id})
      if (v->size() < capacity + kPadding) v->resize(capacity + kPadding, 0.0);
    count = 0;
  }
  void push(const glm::dvec3& e, const glm::dvec3& d, int step_count, int offset) {
    const std::size_t r = count++;
    id[r] = static_cast<double>(r);
    ex[r] = e.x, ey[r] = e.y, ez[r] = e.z;
    dx[r] = d.x, dy[r] = d.y, dz[r] = d.z;
    steps[r] = static_cast<double>(step_count);
    wedge_offset[r] = static_cast<double>(offset);
  }
  std::size_t size() const { return count; }
};
struct MarchHits {
  std::vector<std::uint8_t> found;  // per ray id
  std::vector<glm::dvec3> q;        // the caster, where found
};

// shadowMarch for every ray (wedge_maps null: no early stop), ray by ray.
inline void shadowMarchRays(const MarchRays& rays, const float* depth_buffer, const float* wedge_maps, int W, int H,
                            double sx, double sy, double tolerance, double thickness, MarchHits* hits) {
  for (std::size_t r = 0; r < rays.size(); ++r) {
    glm::dvec3 q;
    const float* wedge = wedge_maps ? wedge_maps + static_cast<std::size_t>(rays.wedge_offset[r]) : nullptr;
    if (shadowMarch({rays.ex[r], rays.ey[r], rays.ez[r]}, {rays.dx[r], rays.dy[r], rays.dz[r]},
                    static_cast<int>(rays.steps[r]), depth_buffer, wedge, W, H, sx, sy, tolerance, thickness, &q)) {
      const std::size_t id = static_cast<std::size_t>(rays.id[r]);
      hits->found[id] = 1;
      hits->q[id] = q;
    }
  }
}

// The octant (0-7) of the image-space direction in which the projection of the ray e + t
// l_eye moves (constant along the ray: the projection of a line is a line, traversed
// monotonically while the depth stays positive). bit 0: x falls; bit 1: y (pixel rows,
// downward) falls; bit 2: y is the major axis.
inline int marchOctant(const glm::dvec3& e, const glm::dvec3& l_eye, double sx, double sy, int W, int H) {
  const double mx = (l_eye.x * e.z - e.x * l_eye.z) * sx * W;
  const double my = -(l_eye.y * e.z - e.y * l_eye.z) * sy * H;
  return (mx < 0.0 ? 1 : 0) | (my < 0.0 ? 2 : 0) | (std::abs(my) > std::abs(mx) ? 4 : 0);
}

// Per pixel q, the least depth of `dilated` over q's wedge for one octant: the pixels
// reached from q by steps along the major axis and along the diagonal (both in the
// octant's signs), i.e. the 45-degree cone ahead of q. `dilated` is the depth buffer's
// 3 x 3 minimum, which covers the half-pixel on either side of the cone that a ray
// starting anywhere inside pixel q can touch, and rounding. out: W x H.
inline void wedgeMinDepth(const float* dilated, int W, int H, int octant, float* out) {
  const int sgx = (octant & 1) ? -1 : 1, sgy = (octant & 2) ? -1 : 1;
  const bool y_major = (octant & 4) != 0;
  const float inf = std::numeric_limits<float>::infinity();
  auto at = [&](int x, int y) { return (x >= 0 && y >= 0 && x < W && y < H) ? out[y * W + x] : inf; };
  if (!y_major) {
    for (int i = 0; i < W; ++i) {
      const int x = sgx > 0 ? W - 1 - i : i;  // from the far end of the major axis
      for (int y = 0; y < H; ++y)
        out[y * W + x] = std::min(dilated[y * W + x], std::min(at(x + sgx, y), at(x + sgx, y + sgy)));
    }
  } else {
    for (int i = 0; i < H; ++i) {
      const int y = sgy > 0 ? H - 1 - i : i;
      for (int x = 0; x < W; ++x)
        out[y * W + x] = std::min(dilated[y * W + x], std::min(at(x, y + sgy), at(x + sgx, y + sgy)));
    }
  }
}

}  // namespace simplified

struct SimplifiedSettings {
  int normal_table_size = 64;  // bins per axis
};

class SimplifiedEvaluator {
 public:
  SimplifiedEvaluator(const ViewContext& view, const LightingModel& model, const KeyObjectiveOptions& options,
                      const SimplifiedSettings& settings = {});
  // Reuses an existing basis (13 light volumes) of the same view and model; its layout
  // is the evaluator's.
  SimplifiedEvaluator(const ViewContext& view, const BasisIlluminance& basis, const KeyObjectiveOptions& options,
                      const SimplifiedSettings& settings = {});

  KeyLightTerms evaluate(LonLat direction) const;

  // The same terms by the straightforward evaluation (the shadow march over the whole
  // image, without the early stop): kept as
  // the reference that tests and `keylight_bench_plan_speed --check` compare evaluate()
  // against. evaluate() gives the same values bit for bit (docs/benchmarks.md).
  KeyLightTerms evaluateReference(LonLat direction) const;

  // Whether evaluate() marches eight rays at once in AVX-512 lanes (else ray by ray; the
  // same outcome). Settable for tests and benchmarks.
  bool vectorMarch() const { return vector_march_; }
  void setVectorMarch(bool on);

 private:
  void prepare(const BasisIlluminance& basis, const SimplifiedSettings& settings);
  void prepareShadow();
  double localTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& le) const;
  double aerialTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& l, int* pixels) const;

  const ViewContext* view_;
  KeyObjectiveOptions options_;
  BasisLayout layout_ = BasisLayout::PaperMean;
  int basis_count_ = 8;
  int pixels_ = 0;
  // Per pixel and basis: visibility-weighted Ill, and Eq. 1 luminance under that basis.
  std::array<std::vector<float>, kMaxBasisCount> pixel_ill_;
  std::array<std::vector<float>, kMaxBasisCount> pixel_luminance_;
  // Per pixel and basis: the image gradient of pixel_ill_ (foreground-aware).
  std::array<std::vector<float>, kMaxBasisCount> grad_x_, grad_y_;
  // Normal table: occupied bins, structure of arrays for the vectorised loop: the bin's
  // mean normal in the eye frame, and per basis the sums of vis Ill_k / dL_k.
  std::vector<float> bin_nx_, bin_ny_, bin_nz_;
  std::array<std::vector<float>, kMaxBasisCount> bin_sum_;
  // Aerial pixels: fixed dep, weight, transmittance, surface normal; per basis the veil
  // and the surface's Ill.
  struct AerialPixel {
    double dep, weight, transmittance;
    glm::vec3 surface_normal;
    std::array<float, kMaxBasisCount> veil, surface_ill;
  };
  std::vector<AerialPixel> aerial_;
  // Per pixel: the surface sample in eye coordinates (right, up, depth), and the depth
  // buffer (+inf where the ray meets nothing, so the march never stops there).
  std::vector<glm::vec3> surface_eye_, surface_world_;
  std::vector<float> depth_buffer_;

  // The fast shadow path (evaluate()): the foreground pixels in scan order, with what
  // the march needs per pixel gathered contiguously (structure of arrays).
  std::vector<int> fg_pixel_;
  std::array<std::vector<float>, kMaxBasisCount> fg_grad_x_, fg_grad_y_, fg_luminance_;
  std::vector<double> fg_step_;  // march step, world units
  std::vector<glm::dvec3> fg_eye_, fg_world_;
  // Early stop of the march (exact): per octant of the march's image-space direction, the
  // least depth over the 45-degree wedge of pixels ahead of each pixel, of the depth
  // buffer dilated by one pixel (see shadowMarch below). Once the ray, whose depth only falls,
  // is in front of that by the tolerance, no later step can meet a caster.
  bool vector_march_ = false;
  std::vector<float> wedge_min_depth_;  // the 8 octants' maps one after the other
};

}  // namespace keylight
