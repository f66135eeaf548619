#pragma once
// A perspective camera in ParaView's terms, its eye frame, and the longitude/latitude
// light directions of docs/objectives.md, "Coordinates of a light direction".

#include <glm/vec3.hpp>

namespace keylight {

// Camera pose with ParaView's fields. view_angle_deg is the full vertical view angle.
struct Camera {
  glm::dvec3 position{0.0, 0.0, 1.0};
  glm::dvec3 focal_point{0.0, 0.0, 0.0};
  glm::dvec3 view_up{0.0, 1.0, 0.0};
  double view_angle_deg = 30.0;
};

// Right-handed orthonormal basis of the camera: right = image +x, up = image +y,
// back = unit vector from the focal point toward the eye (so the view direction is -back).
struct EyeFrame {
  glm::dvec3 right{1.0, 0.0, 0.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  glm::dvec3 back{0.0, 0.0, 1.0};
};

// The camera with view_up orthogonalised against the view direction and normalised.
// Throws std::invalid_argument for a non-finite field, a position equal to the focal
// point, or a view angle outside (0, 180). A view_up parallel to the view direction is
// replaced by the world axis least aligned with the view direction (a sensible camera,
// never NaN).
Camera normalizedCamera(const Camera& camera);

// Eye frame of normalizedCamera(camera); same errors.
EyeFrame eyeFrame(const Camera& camera);

// Light direction as longitude/latitude (radians), docs/objectives.md, "Coordinates of a
// light direction":
// latitude = angle from the vector toward the eye (0 = headlight), longitude = angle of
// the projection in the image plane (0 = image +x, pi/2 = image up).
struct LonLat {
  double lon = 0.0;
  double lat = 0.0;
};

// Unit vector in eye coordinates (x = right, y = up, z = back) pointing toward the light.
glm::dvec3 eyeVectorFromLonLat(LonLat direction);
// Inverse of eyeVectorFromLonLat; lon in (-pi, pi], lat in [0, pi]; lon = 0 at the poles.
LonLat lonLatFromEyeVector(const glm::dvec3& eye_vector);

glm::dvec3 worldFromEye(const EyeFrame& frame, const glm::dvec3& eye_vector);
glm::dvec3 eyeFromWorld(const EyeFrame& frame, const glm::dvec3& world_vector);

}  // namespace keylight
