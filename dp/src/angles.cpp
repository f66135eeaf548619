#include <keylight/dp/path_problem.h>

#include <glm/geometric.hpp>

#include <cmath>

namespace keylight {

double stepAngle(const glm::dvec3& a, const glm::dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

glm::dvec3 predictedDirection(const glm::dvec3& a, const glm::dvec3& b) {
  // Rodrigues' rotation of b about k = (a x b) / sin(theta) by theta simplifies to
  // b cos(theta) + (cos(theta) b - a) = 2 (a . b) b - a, with no special case for
  // a == b (gives b) or a == -b (gives a, the same for every rotation axis).
  return 2.0 * glm::dot(a, b) * b - a;
}

double turnAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  return stepAngle(predictedDirection(a, b), c);
}

}  // namespace keylight
