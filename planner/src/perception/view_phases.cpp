#include <keylight/planner/view_phases.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace keylight {

std::vector<glm::dvec2> subpixelPhases(int m) {
  if (m < 1) throw std::invalid_argument("subpixelPhases: m must be at least 1");
  std::vector<glm::dvec2> phases;
  for (int b = 0; b < m; ++b)
    for (int a = 0; a < m; ++a) phases.push_back(glm::dvec2(a, b) / static_cast<double>(m));
  return phases;
}

Camera pannedCamera(const Camera& camera, glm::dvec2 pan_px, int image_height_px) {
  const EyeFrame frame = eyeFrame(camera);
  // The height of one pixel in world units at the focal distance.
  const double pixel = 2.0 * glm::length(camera.focal_point - camera.position) *
                       std::tan(0.5 * camera.view_angle_deg * std::numbers::pi / 180.0) /
                       static_cast<double>(image_height_px);
  const glm::dvec3 shift = pixel * (pan_px.x * frame.right + pan_px.y * frame.up);
  Camera moved = camera;
  moved.position += shift, moved.focal_point += shift;
  return moved;
}

std::vector<ViewContext> makePhaseViews(const ClassifiedVolume& volume, const Camera& camera,
                                        const ViewContextSettings& settings, int m) {
  std::vector<ViewContext> views;
  for (const glm::dvec2& phase : subpixelPhases(m))
    views.push_back(makeViewContext(
        volume, phase == glm::dvec2(0.0) ? camera : pannedCamera(camera, phase, settings.height), settings));
  return views;
}

bool shareEyeFrame(std::span<const ViewContext> views) {
  auto close = [](const glm::dvec3& a, const glm::dvec3& b) {
    const glm::dvec3 d = glm::abs(a - b);
    return d.x <= 1e-9 && d.y <= 1e-9 && d.z <= 1e-9;
  };
  for (const ViewContext& v : views)
    if (!close(v.frame.right, views[0].frame.right) || !close(v.frame.up, views[0].frame.up) ||
        !close(v.frame.back, views[0].frame.back))
      return false;
  return true;
}

}  // namespace keylight
