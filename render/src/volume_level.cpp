#include <keylight/render/volume_level.h>

#include "tent_filter.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace keylight {

glm::ivec3 levelDims(const glm::ivec3& dims, int max_voxels_per_axis) {
  if (max_voxels_per_axis < 2) throw std::invalid_argument("a volume level needs at least 2 voxels per axis");
  glm::ivec3 out = dims;
  for (int a = 0; a < 3; ++a)
    while (out[a] > max_voxels_per_axis) out[a] = (out[a] + 1) / 2;
  return out;
}

Volume resampleVolume(const Volume& volume, const glm::ivec3& dims) {
  if (glm::any(glm::lessThan(dims, glm::ivec3(2))) || glm::any(glm::greaterThan(dims, volume.dims)))
    throw std::invalid_argument("a volume level has 2 to the volume's voxels per axis");
  if (!samplesMatchDims(volume)) throw std::invalid_argument("volume samples do not match its dimensions");
  if (dims == volume.dims) return volume;
  Volume level = allocateVolume(dims, volume.source_type,
                                (volume.boundsMax() - volume.boundsMin()) / glm::dvec3(dims - 1), volume.origin);
  const std::size_t slab_nodes = static_cast<std::size_t>(dims.x) * dims.y;
  dispatchScalarType(volume.source_type, [&](auto tag) {
    using T = decltype(tag);
    const T* samples = volume.samplesAs<T>();
    T* out = level.writableSamples<T>().data();
    detail::tentResample(
        volume.dims, dims,
        [&](int z, int y, double* row) {
          const T* voxels = samples + volume.index(0, y, z);
          for (int x = 0; x < volume.dims.x; ++x) row[x] = static_cast<double>(voxels[x]);
        },
        [&](int k, const double* slab) {
          T* dst = out + static_cast<std::size_t>(k) * slab_nodes;
          for (std::size_t i = 0; i < slab_nodes; ++i) {
            if constexpr (std::is_same_v<T, float>) {
              dst[i] = static_cast<float>(slab[i]);
            } else {
              // A mean of values of the type lies in its range; the clamp only guards rounding.
              const double v = std::nearbyint(slab[i]);
              dst[i] = static_cast<T>(std::clamp(v, static_cast<double>(std::numeric_limits<T>::lowest()),
                                                 static_cast<double>(std::numeric_limits<T>::max())));
            }
          }
        });
  });
  updateValueRange(level);
  return level;
}

Volume volumeLevel(const Volume& volume, int max_voxels_per_axis) {
  return resampleVolume(volume, levelDims(volume.dims, max_voxels_per_axis));
}

}  // namespace keylight
