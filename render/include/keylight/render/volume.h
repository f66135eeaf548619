#pragma once
// A scalar volume on a regular grid with (possibly anisotropic) spacing.

#include <glm/glm.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace keylight {

// On-disk sample type of a volume; values are held as float in memory, which is exact
// for every type here (integers up to 16 bits and float32).
enum class ScalarType { UInt8, Int8, UInt16, Int16, Float32 };

std::string scalarTypeName(ScalarType type);  // "uint8", "int16", "float", ...
std::size_t scalarTypeSize(ScalarType type);

// Voxel (i, j, k) has its centre at origin + (i, j, k) * spacing in world units; the
// sampled domain is the box [origin, origin + (dims - 1) * spacing] (ParaView's bounds).
struct Volume {
  glm::ivec3 dims{0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 origin{0.0};
  ScalarType source_type = ScalarType::Float32;
  std::vector<float> values;  // x fastest, then y, then z
  float min_value = 0.0f;
  float max_value = 0.0f;

  std::size_t voxelCount() const {
    return static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y) *
           static_cast<std::size_t>(dims.z);
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims.y) +
            static_cast<std::size_t>(y)) * static_cast<std::size_t>(dims.x) +
           static_cast<std::size_t>(x);
  }
  float at(int x, int y, int z) const { return values[index(x, y, z)]; }
  glm::dvec3 boundsMin() const { return origin; }
  glm::dvec3 boundsMax() const { return origin + glm::dvec3(dims - 1) * spacing; }
  glm::dvec3 center() const { return 0.5 * (boundsMin() + boundsMax()); }
};

// Recomputes min_value / max_value from values.
void updateValueRange(Volume& volume);

}  // namespace keylight
