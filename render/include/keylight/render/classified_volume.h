#pragma once
// A volume prepared for rendering with one transfer function: value and world-space
// gradient packed per voxel, the transfer table, and a min-max macrocell grid that
// tells the ray caster where the transfer function makes the volume empty.

#include <keylight/render/transfer_function.h>
#include <keylight/render/volume.h>


#include <cstdint>
#include <vector>

namespace keylight {

struct ClassifiedVolume {
  static constexpr int kMacrocellShift = 2;
  static constexpr int kMacrocellSize = 1 << kMacrocellShift;  // voxels per macrocell edge

  glm::ivec3 dims{0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 origin{0.0};
  float min_value = 0.0f;
  float max_value = 0.0f;
  // (value, d/dx, d/dy, d/dz) per voxel: central differences in world units (spacing
  // included), one-sided at the border. Interpolating one vec4 gives value and gradient
  // in a single trilinear fetch.
  std::vector<glm::vec4> value_gradient;
  // The values alone, quantised to 16 bits over [min_value, max_value] (exact for the
  // 8- and 16-bit sources): the ray caster classifies a sample from this compact copy,
  // which stays in cache far better than the vec4 grid, and reads the gradient only
  // where the sample is visible.
  std::vector<std::uint16_t> quantized_values;
  float quantum = 1.0f;  // value = min_value + q * quantum
  // Per-voxel extinction of the transfer function (per world unit), used to build the
  // light volumes' extinction grids.
  std::vector<float> voxel_extinction;
  TransferTable transfer;
  glm::ivec3 macrocell_dims{0};
  // Per macrocell, the Chebyshev distance (in cells, capped at 255) to the nearest cell
  // in which some value has tau > 0: 0 for such a visible cell; D > 0 means every cell
  // within D - 1 of this one is empty too, so a ray may jump across that whole cube.
  std::vector<std::uint8_t> macrocell_empty_distance;

  glm::dvec3 boundsMin() const { return origin; }
  glm::dvec3 boundsMax() const { return origin + glm::dvec3(dims - 1) * spacing; }
  double minSpacing() const;
  int emptyDistance(int cx, int cy, int cz) const {
    return macrocell_empty_distance[(static_cast<std::size_t>(cz) * macrocell_dims.y + cy) * macrocell_dims.x + cx];
  }
};

// Extinction (per world unit) of the classified volume at a world point, 0 outside.
float extinctionAt(const ClassifiedVolume& volume, const glm::dvec3& world);

// Throws std::invalid_argument for a volume with fewer than 2 voxels along any axis
// (nothing to interpolate) or whose values do not match its dims.
ClassifiedVolume classifyVolume(const Volume& volume, const TransferFunction& tf);

}  // namespace keylight
