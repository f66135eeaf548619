#pragma once
// Eq. 8's caster pair on the depth buffer (CasterSearch::DepthBuffer): the one definition
// of the march toward the light and of the pair (d_s, d_v, w_shadow) it yields, used by
// the accurate evaluator (key_objective.cpp), the simplified one (simplified_evaluator.cpp,
// ray by ray and, in vector lanes (perception/shadow_march_lanes.h), step for step the same) and the reference of
// tests/support. Internal to the planner (not under include/).
//
// The glm wrappers of objective_math.h's march and pair, which the OpenCL slice kernels
// call as they are (key_slice.cl). Every translation unit that includes this header is compiled without
// multiply-add contraction (-ffp-contract=off, planner/CMakeLists.txt and
// tests/CMakeLists.txt), so every copy rounds the same way.

#include <keylight/planner/key_objective.h>
#include <keylight/planner/objective_math.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/view_context.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace keylight::kernels {

// The march of one contour pixel toward the light (Eqs. 8-9; docs/objectives.md,
// reading 4 (perceived shadow pairs)), in eye coordinates (right, up, depth): from e, `steps` steps of de, each
// projected onto the depth buffer (W x H, +inf where the ray meets nothing; sx, sy the projection's scales). The ray
// must first leave the receiving surface (be in front of the depth buffer by `tolerance`); then the first step at or
// just behind the visible surface (within [seen - tolerance, seen + thickness]) is the caster, returned in *q as (pixel
// x, pixel y, seen depth). False when the ray leaves the image, the box (`steps`) or the eye's side of the image plane
// first.
//
// wedge_min (may be null): wedgeMinDepth() of the octant of the march's image-space
// direction. With it the march stops as soon as the ray (whose depth only falls, de.z
// < 0) is in front of every depth ahead of it by the tolerance: no later step can then
// meet a caster, so the result is the same as without it, bit for bit.
inline bool shadowMarch(glm::dvec3 e, const glm::dvec3& de, int steps, const float* depth_buffer,
                        const float* wedge_min, int W, int H, double sx, double sy, double tolerance, double thickness,
                        glm::dvec3* q) {
  return objective_math::kl_shadow_march(e.x, e.y, e.z, de.x, de.y, de.z, steps, depth_buffer, wedge_min, W, H, sx, sy,
                                         tolerance, thickness, &q->x, &q->y, &q->z) != 0;
}

// The number of march steps of length `step` from `start` along `dir` until the ray
// leaves the box [lo, hi] (nothing can occlude beyond it).
inline int stepsInsideBox(const glm::dvec3& start, const glm::dvec3& dir, double step, const glm::dvec3& lo,
                          const glm::dvec3& hi) {
  return objective_math::kl_steps_inside_box(start.x, start.y, start.z, dir.x, dir.y, dir.z, step, lo.x, lo.y, lo.z,
                                             hi.x, hi.y, hi.z);
}

// A surface sample's position in eye coordinates (right, up, depth), in float as the
// depth-buffer view of both evaluators holds it: where the march of its pixel starts.
inline glm::vec3 surfaceEye(const ViewContext& view, const glm::vec3& position) {
  const glm::dvec3 e = glm::dvec3(position) - view.camera.position;
  return glm::vec3(glm::dot(e, view.frame.right), glm::dot(e, view.frame.up), -glm::dot(e, view.frame.back));
}

// The march step at a pixel of depth `depth`: one pixel's footprint there (twice the half
// pixel, so that a step crosses about one pixel of the depth buffer), at least half a
// voxel. A function of the view alone, so the simplified evaluator keeps it per pixel.
inline double shadowMarchStep(double voxel, double depth, double tan_half, int H) {
  return std::max(0.5 * voxel, 2.0 * depth * tan_half / H);
}

// What every march of one view and one light direction shares: the light in world and eye
// coordinates, the projection's scales, the caster window of the options (tolerance in
// front of, thickness behind the depth buffer), the volume's box (nothing occludes beyond
// it) and the two voxels toward the light by which a march first leaves its surface.
struct ShadowMarchFrame {
  glm::dvec3 to_light, l_eye;
  double sx = 0.0, sy = 0.0, tolerance = 0.0, thickness = 0.0;
  int W = 0, H = 0;
  glm::dvec3 box_lo, box_hi;
  glm::dvec3 world_offset, eye_offset;  // 2 voxels toward the light, world and eye
};

inline ShadowMarchFrame shadowMarchFrame(const ViewContext& view, const glm::dvec3& to_light,
                                         const KeyObjectiveOptions& options) {
  ShadowMarchFrame f;
  const double voxel = view.volume->minSpacing();
  f.W = view.width, f.H = view.height;
  f.to_light = to_light;
  f.l_eye = glm::dvec3(glm::dot(to_light, view.frame.right), glm::dot(to_light, view.frame.up),
                       -glm::dot(to_light, view.frame.back));
  f.sx = 1.0 / (view.tan_half * static_cast<double>(f.W) / f.H), f.sy = 1.0 / view.tan_half;
  f.tolerance = options.caster_depth_tolerance_voxels * voxel;
  f.thickness = options.caster_thickness_voxels * voxel;
  f.box_lo = view.volume->boundsMin(), f.box_hi = view.volume->boundsMax();
  f.world_offset = 2.0 * voxel * to_light;
  f.eye_offset = 2.0 * voxel * f.l_eye;
  return f;
}

// The march of one contour pixel (Eq. 8's search for the occluder): from its surface
// (eye and world coordinates) two voxels toward the light, `step` long steps until the
// volume's box is left.
struct ShadowRay {
  glm::dvec3 e, de;
  int steps = 0;
};
inline ShadowRay shadowRay(const ShadowMarchFrame& f, const glm::dvec3& surface_eye, const glm::dvec3& surface_world,
                           double step) {
  return {surface_eye + f.eye_offset, step * f.l_eye,
          stepsInsideBox(surface_world + f.world_offset, f.to_light, step, f.box_lo, f.box_hi)};
}

// Eq. 8's pair of a contour pixel (x, y) of depth depth_p whose march met the caster at
// q (pixel x, pixel y, seen depth): d_s, the image distance in pixels from the pixel's
// centre to the caster's projection, and d_v, the depth difference the depth buffer
// shows (receiver minus caster: perceived depths). False for a shadow shorter than
// min_length_px, a sliver that is not perceived.
struct ShadowPair {
  double ds = 0.0, dv = 0.0;
};
inline bool shadowPairAt(const glm::dvec3& q, int x, int y, double depth_p, double min_length_px, ShadowPair* pair) {
  return objective_math::kl_shadow_pair(q.x, q.y, q.z, x, y, depth_p, min_length_px, &pair->ds, &pair->dv) != 0;
}

// Eq. 8's w_shadow of a contour pixel: the contrast of Ill there in just-noticeable
// differences of the pixel's luminance (Eq. 2), times the transmittance in front of its
// surface (a shadow behind a translucent layer is seen through it).
inline double shadowPairWeight(double transmittance, double contrast, double luminance) {
  return objective_math::kl_shadow_pair_weight(transmittance, contrast, luminance);
}

// The whole of Eq. 8's depth-buffer pair for one contour pixel, march included (no early
// stop): the accurate evaluator's CasterSearch::DepthBuffer and the reference of the
// simplified one. False when the march meets no caster or the shadow is a sliver.
inline bool depthBufferShadowPair(const ShadowMarchFrame& f, const float* depth_buffer, const glm::dvec3& surface_eye,
                                  const glm::dvec3& surface_world, double depth_p, double step, int x, int y,
                                  double min_length_px, ShadowPair* pair) {
  const ShadowRay ray = shadowRay(f, surface_eye, surface_world, step);
  glm::dvec3 q;
  if (!shadowMarch(ray.e, ray.de, ray.steps, depth_buffer, nullptr, f.W, f.H, f.sx, f.sy, f.tolerance, f.thickness, &q))
    return false;
  return shadowPairAt(q, x, y, depth_p, min_length_px, pair);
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

// The foreground pixels of a view as the simplified evaluator's contour pass reads them
// (structure of arrays, scan order): each pixel's surface in eye coordinates (right, up,
// depth) and in world coordinates, and its march step (shadowMarchStep). Every array
// holds MarchRays::kPadding entries more than `count`, so that vector lanes can load past
// the last pixel.
struct ForegroundPixels {
  const double *eye[3] = {}, *world[3] = {}, *step = nullptr;
  std::size_t count = 0;
  glm::dvec3 eyeAt(std::size_t i) const { return {eye[0][i], eye[1][i], eye[2][i]}; }
  glm::dvec3 worldAt(std::size_t i) const { return {world[0][i], world[1][i], world[2][i]}; }
};

// The octant (0-7) of the image-space direction in which the projection of the ray e + t
// l_eye moves (constant along the ray: the projection of a line is a line, traversed
// monotonically while the depth stays positive). bit 0: x falls; bit 1: y (pixel rows,
// downward) falls; bit 2: y is the major axis.
inline int marchOctant(const glm::dvec3& e, const glm::dvec3& l_eye, double sx, double sy, int W, int H) {
  return objective_math::kl_march_octant(e.x, e.y, e.z, l_eye.x, l_eye.y, l_eye.z, sx, sy, W, H);
}

// Eq. 8's receivers for one light direction: the foreground pixels whose image gradient
// of Ill (grad_x, grad_y: the direction's, per foreground pixel) reaches the contour
// contrast (|grad Ill|^2 >= min_contrast2), and for each the march toward the light
// (shadowRay) with its octant's wedge map (marchOctant; `pixels` per map), appended to
// `rays` in scan order. ray_pixel[r]: the foreground index of ray r (room for fg.count
// + MarchRays::kPadding). The ray-by-ray form; shadowContourRaysInLanes
// (perception/shadow_march_lanes.h) gives the same rays bit for bit.
inline void shadowContourRays(const ForegroundPixels& fg, const float* grad_x, const float* grad_y,
                              double min_contrast2, const ShadowMarchFrame& f, int pixels, MarchRays* rays,
                              double* ray_pixel) {
  for (std::size_t i = 0; i < fg.count; ++i) {
    const double gx = grad_x[i], gy = grad_y[i];
    if (gx * gx + gy * gy < min_contrast2) continue;
    const ShadowRay ray = shadowRay(f, fg.eyeAt(i), fg.worldAt(i), fg.step[i]);
    const int octant = marchOctant(ray.e, f.l_eye, f.sx, f.sy, f.W, f.H);
    ray_pixel[rays->size()] = static_cast<double>(i);
    rays->push(ray.e, ray.de, ray.steps, octant * pixels);
  }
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

}  // namespace keylight::kernels
