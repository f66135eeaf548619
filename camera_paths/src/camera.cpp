#include <keylight/camera_paths/camera.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>

#include "validation.h"

namespace keylight {
namespace {

using detail::formatNumber;
using detail::isFinite;

// Unit vector of v, computed on v scaled by its largest component so that very large or
// very small (but non-zero) vectors neither overflow nor underflow. v must be non-zero.
glm::dvec3 safeNormalize(const glm::dvec3& v) {
  const double scale = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
  return glm::normalize(v / scale);
}

// The world axis least aligned with dir (unit): the best-conditioned stand-in view-up.
glm::dvec3 leastAlignedAxis(const glm::dvec3& dir) {
  const glm::dvec3 a = glm::abs(dir);
  if (a.x <= a.y && a.x <= a.z) return {1.0, 0.0, 0.0};
  if (a.y <= a.z) return {0.0, 1.0, 0.0};
  return {0.0, 0.0, 1.0};
}

// Orthonormal (right, up) for a unit view direction and a desired view-up. Built from
// cross products rather than subtracting the projection: for a view-up nearly parallel
// to dir the subtraction cancels catastrophically, the cross products do not.
void rightAndUp(const glm::dvec3& dir, const glm::dvec3& view_up, glm::dvec3& right, glm::dvec3& up) {
  constexpr double kParallel = 1e-9;
  glm::dvec3 hint = view_up;
  const bool zero = hint == glm::dvec3(0.0);
  if (zero || glm::length(glm::cross(safeNormalize(hint), dir)) < kParallel) {
    hint = leastAlignedAxis(dir);
  }
  right = safeNormalize(glm::cross(dir, safeNormalize(hint)));
  up = glm::cross(right, dir);  // unit: right and dir are orthonormal
}

void validate(const Camera& camera) {
  if (!isFinite(camera.position) || !isFinite(camera.focal_point) || !isFinite(camera.view_up) ||
      !std::isfinite(camera.view_angle_deg)) {
    throw std::invalid_argument("camera has a non-finite field");
  }
  if (camera.position == camera.focal_point) {
    throw std::invalid_argument("camera position equals its focal point");
  }
  if (!(camera.view_angle_deg > 0.0 && camera.view_angle_deg < 180.0)) {
    throw std::invalid_argument("camera view angle " + formatNumber(camera.view_angle_deg) +
                                " deg is outside (0, 180)");
  }
}

// Unit view direction; the difference of two finite points can overflow, so scale first.
glm::dvec3 viewDirection(const Camera& camera) {
  const double scale =
      std::max({std::abs(camera.position.x), std::abs(camera.position.y), std::abs(camera.position.z),
                std::abs(camera.focal_point.x), std::abs(camera.focal_point.y), std::abs(camera.focal_point.z)});
  return safeNormalize(camera.focal_point / scale - camera.position / scale);
}

}  // namespace

Camera normalizedCamera(const Camera& camera) {
  validate(camera);
  glm::dvec3 right, up;
  rightAndUp(viewDirection(camera), camera.view_up, right, up);
  Camera result = camera;
  result.view_up = up;
  return result;
}

EyeFrame eyeFrame(const Camera& camera) {
  validate(camera);
  const glm::dvec3 dir = viewDirection(camera);
  EyeFrame frame;
  rightAndUp(dir, camera.view_up, frame.right, frame.up);
  frame.back = -dir;
  return frame;
}

glm::dvec3 eyeVectorFromLonLat(LonLat direction) {
  const double s = std::sin(direction.lat);
  return {s * std::cos(direction.lon), s * std::sin(direction.lon), std::cos(direction.lat)};
}

LonLat lonLatFromEyeVector(const glm::dvec3& eye_vector) {
  const double rho = std::hypot(eye_vector.x, eye_vector.y);
  LonLat result;
  result.lat = std::atan2(rho, eye_vector.z);
  // Within rounding of the axis counts as a pole: sin(pi) is 1.2e-16, not 0, and the
  // longitude of such a vector is noise.
  if (rho > 4.0 * std::numeric_limits<double>::epsilon() * std::abs(eye_vector.z)) {
    result.lon = std::atan2(eye_vector.y, eye_vector.x);
    // atan2 gives -pi for y = -0 and x < 0; the documented range is (-pi, pi].
    if (result.lon <= -std::numbers::pi) result.lon = std::numbers::pi;
  }
  return result;
}

glm::dvec3 worldFromEye(const EyeFrame& frame, const glm::dvec3& eye_vector) {
  return eye_vector.x * frame.right + eye_vector.y * frame.up + eye_vector.z * frame.back;
}

glm::dvec3 eyeFromWorld(const EyeFrame& frame, const glm::dvec3& world_vector) {
  return {glm::dot(frame.right, world_vector), glm::dot(frame.up, world_vector), glm::dot(frame.back, world_vector)};
}

}  // namespace keylight
