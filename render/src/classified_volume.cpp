#include <keylight/render/classified_volume.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace keylight {

float extinctionAt(const ClassifiedVolume& cv, const glm::dvec3& world) {
  const glm::dvec3 g = (world - cv.origin) / cv.spacing;
  const glm::dvec3 hi(cv.dims - 1);
  if (glm::any(glm::lessThan(g, glm::dvec3(0.0))) || glm::any(glm::greaterThan(g, hi))) return 0.0f;
  return dispatchScalarType(cv.volume.source_type, [&](auto tag) {
    return lookupTransfer(cv.transfer, sampleValue(cv.grid<decltype(tag)>(), glm::vec3(g))).w;
  });
}

double ClassifiedVolume::minSpacing() const { return std::min({spacing.x, spacing.y, spacing.z}); }

std::size_t ClassifiedVolume::overheadBytes() const {
  std::size_t table = transfer.entries.size() * sizeof(glm::vec4);
  for (const auto& level : transfer.range_max_tau) table += level.size() * sizeof(float);
  return table + extinction_of_value.size() * sizeof(float) + macrocell_empty_distance.size();
}

namespace {

// Marks the macrocells in which the transfer function gives some value tau > 0.
// Macrocell c covers grid coordinates [4c, 4c + 4]; a trilinear sample there reads voxels
// up to 4c + 4, so the range includes that far face.
template <class T>
void markVisibleMacrocells(const ClassifiedVolume& cv, std::vector<std::uint8_t>& dist) {
  const int m = ClassifiedVolume::kMacrocellSize;
  const glm::ivec3 d = cv.dims, md = cv.macrocell_dims;
  const GridView<T> grid = cv.grid<T>();
  tbb::parallel_for(0, md.z, [&](int cz) {
    // Per row of cells: the range of each cell, from one pass over the voxel rows.
    std::vector<T> lo(static_cast<std::size_t>(md.x)), hi(static_cast<std::size_t>(md.x));
    for (int cy = 0; cy < md.y; ++cy) {
      std::fill(lo.begin(), lo.end(), std::numeric_limits<T>::max());
      std::fill(hi.begin(), hi.end(), std::numeric_limits<T>::lowest());
      for (int z = cz * m; z <= std::min(cz * m + m, d.z - 1); ++z)
        for (int y = cy * m; y <= std::min(cy * m + m, d.y - 1); ++y) {
          const T* row = grid.data + grid.index(0, y, z);
          for (int cx = 0; cx < md.x; ++cx) {
            T l = lo[cx], h = hi[cx];
            for (int x = cx * m; x <= std::min(cx * m + m, d.x - 1); ++x) {
              l = std::min(l, row[x]);
              h = std::max(h, row[x]);
            }
            lo[cx] = l, hi[cx] = h;
          }
        }
      for (int cx = 0; cx < md.x; ++cx)
        if (maxExtinctionInRange(cv.transfer, static_cast<float>(lo[cx]), static_cast<float>(hi[cx])) > 0.0f)
          dist[(static_cast<std::size_t>(cz) * md.y + cy) * md.x + cx] = 0;
    }
  });
}

// Chebyshev distance transform of the macrocells: two raster passes over the
// 26-neighbourhood with unit weights are exact for the max-norm.
void chebyshevDistance(const glm::ivec3& md, std::vector<std::uint8_t>& dist) {
  auto cellIndex = [&](int cx, int cy, int cz) { return (static_cast<std::size_t>(cz) * md.y + cy) * md.x + cx; };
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
}

}  // namespace

ClassifiedVolume classifyVolume(const Volume& volume, const TransferFunction& tf) {
  if (volume.dims.x < 2 || volume.dims.y < 2 || volume.dims.z < 2) {
    throw std::invalid_argument("volume must have at least 2 voxels along each axis");
  }
  if (!samplesMatchDims(volume)) {
    throw std::invalid_argument("volume samples do not match its dimensions");
  }
  // Interpolation and gradients subtract samples in float: a range wider than the float
  // range would turn them into inf and NaN, and the image blank.
  if (!std::isfinite(volume.max_value - volume.min_value)) {
    char text[160];
    std::snprintf(text, sizeof text, "the samples span %g to %g, wider than float arithmetic holds: rescale the data",
                  volume.min_value, volume.max_value);
    throw std::invalid_argument(text);
  }
  ClassifiedVolume cv;
  cv.volume = volume;
  cv.dims = volume.dims;
  cv.spacing = volume.spacing;
  cv.origin = volume.origin;
  cv.min_value = volume.min_value;
  cv.max_value = volume.max_value;
  cv.transfer = buildTransferTable(tf, volume.min_value, volume.max_value);

  dispatchScalarType(volume.source_type, [&](auto tag) {
    using T = decltype(tag);
    if constexpr (!std::is_same_v<T, float>) {
      const int lowest = std::numeric_limits<T>::lowest(), highest = std::numeric_limits<T>::max();
      cv.value_index_offset = -lowest;
      cv.extinction_of_value.resize(static_cast<std::size_t>(highest - lowest + 1));
      for (int v = lowest; v <= highest; ++v)
        cv.extinction_of_value[static_cast<std::size_t>(v - lowest)] =
            lookupTransfer(cv.transfer, static_cast<float>(v)).w;
    }
  });

  const int m = ClassifiedVolume::kMacrocellSize;
  cv.macrocell_dims = (volume.dims - 2) / m + 1;
  const glm::ivec3 md = cv.macrocell_dims;
  cv.macrocell_empty_distance.assign(static_cast<std::size_t>(md.x) * md.y * md.z, 255);
  dispatchScalarType(volume.source_type,
                     [&](auto tag) { markVisibleMacrocells<decltype(tag)>(cv, cv.macrocell_empty_distance); });
  chebyshevDistance(md, cv.macrocell_empty_distance);
  return cv;
}

}  // namespace keylight
