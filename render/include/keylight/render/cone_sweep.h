#pragma once
// The cone sweep of buildLightVolume (light_volume.h), as a plan and its steps, for a
// backend that runs the sweep elsewhere (the planner's OpenCL light sweep): every
// decision that depends on the light and the grid but not on the nodes is made here,
// once, and both the CPU sweep (light_volume.cpp) and the other backends read it, so they
// walk the same slices with the same taps. The per-node arithmetic is
// light_sweep_math.h's.

#include <keylight/render/light_volume.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <vector>

namespace keylight {

// The sweep of one light through one extinction grid. Slices are perpendicular to the
// propagation axis a (b = a + 1, c = a + 2 mod 3); `first` is the face slice that sees the
// light (Ill = 1), and slice first + k step is computed from slice first + (k - 1) step.
struct ConeSweepPlan {
  glm::dvec3 to_light{0.0};  // unit vector toward the light
  int a = 0, b = 1, c = 2;
  int na = 0, nb = 0, nc = 0;
  int first = 0, step = 1;
  double ds = 0.0;        // path length between slices (world units)
  glm::dvec2 shift{0.0};  // in-slice shift of the upstream point per slice (grid units)
  // The cone's cross-section on the previous slice as a weighted gather from integer
  // (b, c) offsets around the upstream node (weights sum to 1); reach is the largest
  // |offset| component.
  std::vector<glm::ivec2> spread_offsets;
  std::vector<float> spread_weights;
  int spread_reach = 0;
  std::vector<glm::vec2> slice_offset;  // per slice (LightVolumeView::slice_offset)
};

// Throws std::invalid_argument for a zero or non-finite direction, an aperture outside
// [0, pi), or a grid built without the light's sweep axis.
ConeSweepPlan planConeSweep(const ExtinctionGrid& extinction, const glm::dvec3& to_light, double aperture);

// Bilinear taps at a fractional in-slice position: nodes (b0, c0), (b0 + 1, c0), (b0,
// c0 + 1), (b0 + 1, c0 + 1) relative to the node, with these weights.
struct SliceTaps {
  int b0 = 0, c0 = 0;
  float w[4] = {0.0f, 0.0f, 0.0f, 0.0f};
};

// Step k (1 to na - 1) of the sweep: slice first + k step reads the previous slice's Ill
// around its upstream node (the node offset by `upstream`, followed Bresenham-style so
// that Ill is never resampled between slices), and extinction on the exact light ray,
// bilinear in this slice (`here`) and in the previous one (`there`).
struct ConeSweepStep {
  int slice = 0;
  glm::ivec2 upstream{0};
  SliceTaps here, there;
};
ConeSweepStep coneSweepStep(const ConeSweepPlan& plan, int k);

// Where LightVolume::shadingIlluminanceAt reads a sample: `offset_cells` light-grid cells
// (the largest node spacing) toward the light from its position (world units).
glm::dvec3 shadingLookupOffset(const ExtinctionGrid& extinction, const ConeSweepPlan& plan, double offset_cells);
// A sample's light-grid coordinate as shadingIlluminanceAt computes it (in double, then
// float) and the slab k0 its trilinear lookup reads (slices k0 and k0 + 1); false for a
// sample outside the grid, whose Ill is 1.
// (Inline: it runs once per sample and sweep.)
inline bool shadingLookupSlab(const ExtinctionGrid& extinction, const ConeSweepPlan& plan, const glm::dvec3& offset,
                              const glm::vec3& position, glm::vec3* grid_coordinate, int* slab) {
  const glm::dvec3 gd = (glm::dvec3(position) + offset - extinction.origin) / extinction.spacing;
  if (glm::any(glm::lessThan(gd, glm::dvec3(0.0))) || glm::any(glm::greaterThan(gd, glm::dvec3(extinction.dims - 1))))
    return false;
  *grid_coordinate = glm::vec3(gd);
  const float ga = std::clamp((*grid_coordinate)[plan.a], 0.0f, static_cast<float>(plan.na - 1));
  *slab = std::min(static_cast<int>(ga), plan.na - 2);
  return true;
}
// The sweep steps after the face slice that compute both slices of slab k0: light
// travels one way, so a sweep that stops there gives every sample of the slabs before it
// what the whole sweep gives.
inline int sweepStepsThroughSlab(const ConeSweepPlan& plan, int slab) {
  return plan.step > 0 ? slab + 1 : plan.first - slab;
}

}  // namespace keylight
