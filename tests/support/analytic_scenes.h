#pragma once
// Small analytic volumes built in code, where the right answer is known exactly.

#include <keylight/camera_paths/camera.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume.h>

#include <glm/glm.hpp>

#include <functional>

namespace keylight::test {

// A volume whose voxel (i, j, k) holds f(world position of its centre).
inline Volume makeVolume(glm::ivec3 dims, glm::dvec3 spacing, const std::function<float(const glm::dvec3&)>& f) {
  Volume v = allocateVolume(dims, ScalarType::Float32, spacing);
  const std::span<float> values = v.writableSamples<float>();
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) values[v.index(x, y, z)] = f(glm::dvec3(x, y, z) * spacing);
  updateValueRange(v);
  return v;
}

// Transfer function with constant colour and opacity `opacity_at_one` for value 1,
// opacity 0 for value 0, linear in between; so value 1 has extinction
// -ln(1 - opacity_at_one) per world unit.
inline TransferFunction stepTransferFunction(double opacity_at_one, glm::dvec3 color = glm::dvec3(1.0)) {
  TransferFunction tf;
  tf.name = "test";
  tf.color = {{0.0, color}, {1.0, color}};
  tf.opacity = {{0.0, 0.0, 0.5, 0.0}, {1.0, opacity_at_one, 0.5, 0.0}};
  return tf;
}

// Opaque sphere (value 1) of `radius` centred at `center` above an opaque slab
// occupying z < plane_top, both inside a box of `dims` voxels with unit spacing.
inline Volume sphereAbovePlane(glm::ivec3 dims, glm::dvec3 center, double radius, double plane_top) {
  return makeVolume(dims, glm::dvec3(1.0), [&](const glm::dvec3& p) {
    const bool in_sphere = glm::length(p - center) <= radius;
    const bool in_plane = p.z <= plane_top;
    return (in_sphere || in_plane) ? 1.0f : 0.0f;
  });
}

// The camera of the planner tests' sphere-over-plane scene (sphereAbovePlane({64, 64, 48},
// {32, 32, 26}, 8, 8)): obliquely from above and in front, 20 degree view angle, so a cast
// shadow on the plane shows only when the light comes from the side.
inline Camera obliqueShadowSceneCamera() {
  Camera camera;
  camera.focal_point = {32.0, 32.0, 16.0};
  camera.position = camera.focal_point + 220.0 * glm::normalize(glm::dvec3(0.0, -0.6, 1.0));
  camera.view_up = {0.0, 0.0, 1.0};
  camera.view_angle_deg = 20.0;
  return camera;
}

}  // namespace keylight::test
