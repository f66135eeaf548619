#include <keylight/render/classified_volume.h>
#include <keylight/render/sampling.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace keylight {

float extinctionAt(const ClassifiedVolume& cv, const glm::dvec3& world) {
  const glm::dvec3 g = (world - cv.origin) / cv.spacing;
  const glm::dvec3 hi(cv.dims - 1);
  if (glm::any(glm::lessThan(g, glm::dvec3(0.0))) || glm::any(glm::greaterThan(g, hi))) return 0.0f;
  const float q = sampleTrilinear(GridView<std::uint16_t>{cv.quantized_values.data(), cv.dims}, glm::vec3(g));
  return lookupTransfer(cv.transfer, cv.min_value + q * cv.quantum).w;
}

double ClassifiedVolume::minSpacing() const { return std::min({spacing.x, spacing.y, spacing.z}); }

ClassifiedVolume classifyVolume(const Volume& volume, const TransferFunction& tf) {
  if (volume.dims.x < 2 || volume.dims.y < 2 || volume.dims.z < 2) {
    throw std::invalid_argument("volume must have at least 2 voxels along each axis");
  }
  if (volume.values.size() != volume.voxelCount()) {
    throw std::invalid_argument("volume values do not match its dimensions");
  }
  ClassifiedVolume cv;
  cv.dims = volume.dims;
  cv.spacing = volume.spacing;
  cv.origin = volume.origin;
  cv.min_value = volume.min_value;
  cv.max_value = volume.max_value;
  cv.transfer = buildTransferTable(tf, volume.min_value, volume.max_value);

  const glm::ivec3 d = volume.dims;
  const glm::vec3 inv_spacing = glm::vec3(1.0 / volume.spacing);
  cv.value_gradient.resize(volume.voxelCount());
  const double range = static_cast<double>(volume.max_value) - volume.min_value;
  cv.quantum = range > 0.0 ? static_cast<float>(range / 65535.0) : 1.0f;
  cv.quantized_values.resize(volume.voxelCount());
  for (std::size_t i = 0; i < volume.values.size(); ++i)
    cv.quantized_values[i] = static_cast<std::uint16_t>(
        std::lround(range > 0.0 ? (volume.values[i] - volume.min_value) / range * 65535.0 : 0.0));
  cv.voxel_extinction.resize(volume.voxelCount());
  tbb::parallel_for(0, d.z, [&](int z) {
    for (int y = 0; y < d.y; ++y) {
      for (int x = 0; x < d.x; ++x) {
        // Central differences, one-sided at the border; divided by the world distance.
        const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, d.x - 1);
        const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, d.y - 1);
        const int z0 = std::max(z - 1, 0), z1 = std::min(z + 1, d.z - 1);
        const glm::vec3 g((volume.at(x1, y, z) - volume.at(x0, y, z)) / static_cast<float>(x1 - x0),
                          (volume.at(x, y1, z) - volume.at(x, y0, z)) / static_cast<float>(y1 - y0),
                          (volume.at(x, y, z1) - volume.at(x, y, z0)) / static_cast<float>(z1 - z0));
        const std::size_t i = volume.index(x, y, z);
        const float v = volume.values[i];
        cv.value_gradient[i] = glm::vec4(v, g * inv_spacing);
        cv.voxel_extinction[i] = lookupTransfer(cv.transfer, v).w;
      }
    }
  });

  // Macrocell c covers grid coordinates [8c, 8c + 8]; a trilinear sample there reads
  // voxels up to 8c + 8, so the range includes that far face.
  const int m = ClassifiedVolume::kMacrocellSize;
  cv.macrocell_dims = (d - 2) / m + 1;
  const glm::ivec3 md = cv.macrocell_dims;
  auto cellIndex = [&](int cx, int cy, int cz) {
    return (static_cast<std::size_t>(cz) * md.y + cy) * md.x + cx;
  };
  std::vector<std::uint8_t>& dist = cv.macrocell_empty_distance;
  dist.assign(static_cast<std::size_t>(md.x) * md.y * md.z, 255);
  tbb::parallel_for(0, md.z, [&](int cz) {
    for (int cy = 0; cy < md.y; ++cy) {
      for (int cx = 0; cx < md.x; ++cx) {
        float lo = volume.max_value, hi = volume.min_value;
        for (int z = cz * m; z <= std::min(cz * m + m, d.z - 1); ++z)
          for (int y = cy * m; y <= std::min(cy * m + m, d.y - 1); ++y)
            for (int x = cx * m; x <= std::min(cx * m + m, d.x - 1); ++x) {
              const float v = volume.at(x, y, z);
              lo = std::min(lo, v);
              hi = std::max(hi, v);
            }
        if (maxExtinctionInRange(cv.transfer, lo, hi) > 0.0f) dist[cellIndex(cx, cy, cz)] = 0;
      }
    }
  });
  // Chebyshev distance transform: two raster passes over the 26-neighbourhood with unit
  // weights are exact for the max-norm.
  auto relax = [&](int cx, int cy, int cz, int sign) {
    int best = dist[cellIndex(cx, cy, cz)];
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          // Only neighbours already visited in this pass's raster order.
          const int order = (dz * 3 + dy) * 3 + dx;
          if (sign * order >= 0) continue;
          const int nx = cx + dx, ny = cy + dy, nz = cz + dz;
          if (nx < 0 || ny < 0 || nz < 0 || nx >= md.x || ny >= md.y || nz >= md.z) continue;
          best = std::min(best, dist[cellIndex(nx, ny, nz)] + 1);
        }
    dist[cellIndex(cx, cy, cz)] = static_cast<std::uint8_t>(std::min(best, 255));
  };
  for (int cz = 0; cz < md.z; ++cz)
    for (int cy = 0; cy < md.y; ++cy)
      for (int cx = 0; cx < md.x; ++cx) relax(cx, cy, cz, +1);
  for (int cz = md.z - 1; cz >= 0; --cz)
    for (int cy = md.y - 1; cy >= 0; --cy)
      for (int cx = md.x - 1; cx >= 0; --cx) relax(cx, cy, cz, -1);
  return cv;
}

}  // namespace keylight
