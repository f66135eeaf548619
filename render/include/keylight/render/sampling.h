#pragma once
// Trilinear sampling of regular grids: plain inline functions over raw pointers so the
// same code serves the CPU ray caster and a future CUDA kernel.

#include <glm/glm.hpp>

#include <cmath>
#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace keylight {

// A read-only view of a dense grid with nodes at integer coordinates 0..dims-1, x fastest.
template <class T>
struct GridView {
  const T* data = nullptr;
  glm::ivec3 dims{0};

  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * dims.y + static_cast<std::size_t>(y)) * dims.x +
           static_cast<std::size_t>(x);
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

// Trilinear interpolation of a 16-bit grid, in float (same clipping contract).
inline float sampleTrilinear(const GridView<std::uint16_t>& grid, const glm::vec3& p) {
  const int x0 = std::min(static_cast<int>(p.x), grid.dims.x - 2);
  const int y0 = std::min(static_cast<int>(p.y), grid.dims.y - 2);
  const int z0 = std::min(static_cast<int>(p.z), grid.dims.z - 2);
  const float fx = p.x - static_cast<float>(x0);
  const float fy = p.y - static_cast<float>(y0);
  const float fz = p.z - static_cast<float>(z0);
  const std::size_t sy = static_cast<std::size_t>(grid.dims.x);
  const std::size_t sz = sy * static_cast<std::size_t>(grid.dims.y);
  const std::uint16_t* c = grid.data + grid.index(x0, y0, z0);
  auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
  const float c00 = lerp(c[0], c[1], fx), c10 = lerp(c[sy], c[sy + 1], fx);
  const float c01 = lerp(c[sz], c[sz + 1], fx), c11 = lerp(c[sz + sy], c[sz + sy + 1], fx);
  return lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
}

}  // namespace keylight
