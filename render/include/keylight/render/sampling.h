#pragma once
// Trilinear sampling of regular grids: plain inline functions over raw pointers so the
// same code serves the CPU ray caster and a future CUDA kernel.

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace keylight {

// A read-only view of a dense grid with nodes at integer coordinates 0..dims-1, x fastest.
template <class T>
struct GridView {
  const T* data = nullptr;
  glm::ivec3 dims{0};

  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * dims.y + static_cast<std::size_t>(y)) * dims.x + static_cast<std::size_t>(x);
  }
};

// Trilinear interpolation at grid coordinate p, which the caller guarantees lies in
// [0, dims - 1] on every axis (the ray caster clips rays to that box). Works for float
// and glm::vec4 payloads.
template <class T>
inline T sampleTrilinear(const GridView<T>& grid, const glm::vec3& p) {
  const int x0 = std::min(static_cast<int>(p.x), grid.dims.x - 2 < 0 ? 0 : grid.dims.x - 2);
  const int y0 = std::min(static_cast<int>(p.y), grid.dims.y - 2 < 0 ? 0 : grid.dims.y - 2);
  const int z0 = std::min(static_cast<int>(p.z), grid.dims.z - 2 < 0 ? 0 : grid.dims.z - 2);
  const float fx = p.x - static_cast<float>(x0);
  const float fy = p.y - static_cast<float>(y0);
  const float fz = p.z - static_cast<float>(z0);
  // Grids with a single node along an axis sample that node.
  const std::size_t sx = grid.dims.x > 1 ? 1 : 0;
  const std::size_t sy = grid.dims.y > 1 ? static_cast<std::size_t>(grid.dims.x) : 0;
  const std::size_t sz =
      grid.dims.z > 1 ? static_cast<std::size_t>(grid.dims.x) * static_cast<std::size_t>(grid.dims.y) : 0;
  const T* c = grid.data + grid.index(x0, y0, z0);
  const T c00 = c[0] + (c[sx] - c[0]) * fx;
  const T c10 = c[sy] + (c[sy + sx] - c[sy]) * fx;
  const T c01 = c[sz] + (c[sz + sx] - c[sz]) * fx;
  const T c11 = c[sz + sy] + (c[sz + sy + sx] - c[sz + sy]) * fx;
  const T c0 = c00 + (c10 - c00) * fy;
  const T c1 = c01 + (c11 - c01) * fy;
  return c0 + (c1 - c0) * fz;
}

// Trilinear interpolation of a grid of samples of any type, in float (same clipping
// contract; dims >= 2 on every axis).
template <class T>
inline float sampleValue(const GridView<T>& grid, const glm::vec3& p) {
  const int x0 = std::min(static_cast<int>(p.x), grid.dims.x - 2);
  const int y0 = std::min(static_cast<int>(p.y), grid.dims.y - 2);
  const int z0 = std::min(static_cast<int>(p.z), grid.dims.z - 2);
  const float fx = p.x - static_cast<float>(x0);
  const float fy = p.y - static_cast<float>(y0);
  const float fz = p.z - static_cast<float>(z0);
  const std::size_t sy = static_cast<std::size_t>(grid.dims.x);
  const std::size_t sz = sy * static_cast<std::size_t>(grid.dims.y);
  const T* c = grid.data + grid.index(x0, y0, z0);
  auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
  auto f = [](T v) { return static_cast<float>(v); };
  const float c00 = lerp(f(c[0]), f(c[1]), fx), c10 = lerp(f(c[sy]), f(c[sy + 1]), fx);
  const float c01 = lerp(f(c[sz]), f(c[sz + 1]), fx), c11 = lerp(f(c[sz + sy]), f(c[sz + sy + 1]), fx);
  return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
}

// Value and gradient (d/dx, d/dy, d/dz in grid units: divide by the spacing for world
// units) at grid coordinate p: the trilinear interpolation of the per-voxel central
// differences, one-sided at the border, exactly what interpolating a stored gradient
// grid gives, computed from the 32 voxels around p's cell instead of stored (a gradient
// grid costs 12 bytes a voxel; docs/rendering.md "Volume representation"). Same clipping
// contract as sampleValue.
template <class T>
inline glm::vec4 sampleValueGradient(const GridView<T>& grid, const glm::vec3& p) {
  const glm::ivec3 d = grid.dims;
  const int x0 = std::min(static_cast<int>(p.x), d.x - 2);
  const int y0 = std::min(static_cast<int>(p.y), d.y - 2);
  const int z0 = std::min(static_cast<int>(p.z), d.z - 2);
  const float fx = p.x - static_cast<float>(x0);
  const float fy = p.y - static_cast<float>(y0);
  const float fz = p.z - static_cast<float>(z0);
  const std::ptrdiff_t sy = d.x, sz = static_cast<std::ptrdiff_t>(d.x) * d.y;
  const T* c = grid.data + grid.index(x0, y0, z0);
  // Along each axis the cell's two corners are 0 and 1; their central differences read
  // -1 and 2, clamped to the grid (then the difference is one-sided: divided by 1).
  const std::ptrdiff_t xm = x0 > 0 ? -1 : 0, xp = x0 + 2 < d.x ? 2 : 1;
  const std::ptrdiff_t ym = y0 > 0 ? -sy : 0, yp = y0 + 2 < d.y ? 2 * sy : sy;
  const std::ptrdiff_t zm = z0 > 0 ? -sz : 0, zp = z0 + 2 < d.z ? 2 * sz : sz;
  // 1 / the differences' lengths (2 voxels, or 1 at the border): powers of two, so the
  // products are the quotients exactly.
  const float wx0 = x0 > 0 ? 0.5f : 1.0f, wx1 = x0 + 2 < d.x ? 0.5f : 1.0f;
  const float wy0 = y0 > 0 ? 0.5f : 1.0f, wy1 = y0 + 2 < d.y ? 0.5f : 1.0f;
  const float wz0 = z0 > 0 ? 0.5f : 1.0f, wz1 = z0 + 2 < d.z ? 0.5f : 1.0f;
  // The 32 voxels, all loaded before anything is computed (for 8-bit samples a store
  // could alias them, so loads interleaved with arithmetic would be repeated):
  // ax[k][j][0..3]: the x row through corner (j, k) from x0 - 1 to x0 + 2; ay[k][i]: the
  // y neighbours y0 - 1 and y0 + 2 of column (i, k); az[j][i]: the z neighbours of (i, j).
  float ax[2][2][4], ay[2][2][2], az[2][2][2];
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j) {
      const T* r = c + j * sy + k * sz;
      ax[k][j][0] = static_cast<float>(r[xm]), ax[k][j][1] = static_cast<float>(r[0]);
      ax[k][j][2] = static_cast<float>(r[1]), ax[k][j][3] = static_cast<float>(r[xp]);
    }
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 2; ++i) {
      const T* r = c + i + k * sz;
      ay[k][i][0] = static_cast<float>(r[ym]), ay[k][i][1] = static_cast<float>(r[yp]);
    }
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const T* r = c + i + j * sy;
      az[j][i][0] = static_cast<float>(r[zm]), az[j][i][1] = static_cast<float>(r[zp]);
    }
  glm::vec4 corner[8];  // (value, gradient) at corner i + 2 j + 4 k
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) {
        const float v = ax[k][j][1 + i];
        const float gx = i == 0 ? (ax[k][j][2] - ax[k][j][0]) * wx0 : (ax[k][j][3] - ax[k][j][1]) * wx1;
        const float gy = j == 0 ? (ax[k][1][1 + i] - ay[k][i][0]) * wy0 : (ay[k][i][1] - ax[k][0][1 + i]) * wy1;
        const float gz = k == 0 ? (ax[1][j][1 + i] - az[j][i][0]) * wz0 : (az[j][i][1] - ax[0][j][1 + i]) * wz1;
        corner[i + 2 * j + 4 * k] = glm::vec4(v, gx, gy, gz);
      }
  // The same order of operations as sampleTrilinear.
  const glm::vec4 c00 = corner[0] + (corner[1] - corner[0]) * fx;
  const glm::vec4 c10 = corner[2] + (corner[3] - corner[2]) * fx;
  const glm::vec4 c01 = corner[4] + (corner[5] - corner[4]) * fx;
  const glm::vec4 c11 = corner[6] + (corner[7] - corner[6]) * fx;
  const glm::vec4 c0 = c00 + (c10 - c00) * fy;
  const glm::vec4 c1 = c01 + (c11 - c01) * fy;
  return c0 + (c1 - c0) * fz;
}

}  // namespace keylight
