#pragma once
// A volume prepared for rendering with one transfer function: the samples themselves (in
// their own type, shared with the Volume, never copied), the transfer table, the
// extinction of every integer sample value, and a min-max macrocell grid that tells the
// ray caster where the transfer function makes the volume empty. Gradients are not
// stored: the ray caster and the planner compute them where a sample is visible
// (sampleValueGradient), so a voxel costs its own bytes and nothing more
// (docs/rendering.md, "Volume representation").

#include <keylight/render/sampling.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume.h>

#include <cstdint>
#include <vector>

namespace keylight {

struct ClassifiedVolume {
  static constexpr int kMacrocellShift = 2;
  static constexpr int kMacrocellSize = 1 << kMacrocellShift;  // voxels per macrocell edge

  Volume volume;  // the samples, shared with the caller's Volume
  glm::ivec3 dims{0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 origin{0.0};
  float min_value = 0.0f;
  float max_value = 0.0f;
  TransferTable transfer;
  // For integer samples, lookupTransfer(transfer, v).w of every value v of the type,
  // indexed by v - lowest value of the type (256 or 65536 entries); empty for float
  // samples, whose extinction is looked up in the table.
  std::vector<float> extinction_of_value;
  int value_index_offset = 0;  // -lowest value of the type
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
  // The samples as a grid of their type.
  template <class T>
  GridView<T> grid() const {
    return {volume.samplesAs<T>(), dims};
  }
  // Extinction (per world unit) of sample value v of type T: the transfer function at v.
  template <class T>
  float extinctionOf(T v) const {
    if constexpr (std::is_same_v<T, float>) {
      return lookupTransfer(transfer, v).w;
    } else {
      return extinction_of_value[static_cast<std::size_t>(static_cast<int>(v) + value_index_offset)];
    }
  }
  // Bytes this classification adds to the samples' own (tables and macrocells).
  std::size_t overheadBytes() const;
};

// Extinction (per world unit) of the classified volume at a world point, 0 outside.
float extinctionAt(const ClassifiedVolume& volume, const glm::dvec3& world);

// Throws std::invalid_argument for a volume with fewer than 2 voxels along any axis
// (nothing to interpolate) or whose samples do not match its dims.
ClassifiedVolume classifyVolume(const Volume& volume, const TransferFunction& tf);

}  // namespace keylight
