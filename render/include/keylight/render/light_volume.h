#pragma once
// Multidirectional occlusion (Soltészová et al. 2010, as used in section 3 of the paper):
// the illuminance Ill that a directional light delivers to every point of the volume,
// propagated slice by slice along the light through a cone of given aperture.

#include <keylight/render/classified_volume.h>
#include <keylight/render/sampling.h>

#include <glm/glm.hpp>

#include <vector>

namespace keylight {

// Extinction (per world unit) on the light-volume grid: nodes spanning the volume's
// bounds, at most `resolution` per axis and never more than the volume's own voxels.
// Built once per classified volume and grid; shared by every light direction.
struct ExtinctionGrid {
  glm::ivec3 dims{0};
  glm::dvec3 origin{0.0};   // world position of node (0, 0, 0) = volume bounds min
  glm::dvec3 spacing{1.0};  // world distance between nodes
  std::vector<float> tau;
};

// Each node averages the voxel extinctions within its cell (a tent filter one node
// spacing wide), so thin structures keep their optical depth when the grid is coarser.
ExtinctionGrid buildExtinctionGrid(const ClassifiedVolume& volume, int resolution);

// Illuminance in [0, 1] on the extinction grid's nodes for one directional light.
struct LightVolume {
  glm::ivec3 dims{0};
  glm::dvec3 origin{0.0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 to_light{0.0, 0.0, 1.0};  // world unit vector toward the light
  double aperture = 0.0;                // full cone angle, radians
  std::vector<float> ill;

  GridView<float> view() const { return {ill.data(), dims}; }
  // Grid coordinate of a world point.
  glm::dvec3 gridCoordinate(const glm::dvec3& world) const { return (world - origin) / spacing; }
  // Trilinear Ill at a world point; 1 outside the grid (nothing attenuates out there).
  float illuminanceAt(const glm::dvec3& world) const;
};

// Propagates light entering the grid's box along -to_light. Between consecutive slices
// perpendicular to the axis most aligned with the light, each node receives the
// previous slice's illuminance averaged over the cone's cross-section (a disk of radius
// ds * tan(aperture / 2) perpendicular to the light, around the upstream point ds away,
// which is followed to the nearest node Bresenham-style so that repeated resampling does
// not blur), attenuated by exp(-ds * tau) with tau averaged over the step (trapezoid
// rule). Aperture 0 is a Beer-Lambert march toward the light (a hard shadow). Because the
// spread is applied slice after slice, the penumbra grows like a diffusion with the
// distance to the occluder, monotonically with the aperture. Threads: rows of a slice.
LightVolume buildLightVolume(const ExtinctionGrid& extinction, const glm::dvec3& to_light,
                             double aperture);

}  // namespace keylight
