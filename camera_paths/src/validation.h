#pragma once
// Helpers shared by the camera and camera-path sources (private to the library).

#include <charconv>
#include <cmath>
#include <string>

#include <glm/vec3.hpp>

namespace keylight::detail {

// Shortest round-trip spelling, so messages show the value the user wrote.
inline std::string formatNumber(double value) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, value).ptr;
  return std::string(buffer, end);
}

inline bool isFinite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace keylight::detail
