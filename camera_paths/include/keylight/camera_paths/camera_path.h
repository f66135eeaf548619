#pragma once
// Camera animations: ParaView-style keyframes interpolated C1 (Keylight's Catmull-Rom or
// ParaView's own spline) or linearly, or an analytic orbit, sampled at a frame rate into
// per-frame cameras.

#include <keylight/camera_paths/camera.h>

#include <filesystem>
#include <optional>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace keylight {

// The most frames one path is sampled into: 9 h at 30 fps, a film's length several times
// over; beyond it the frame list alone would fill memory before any work starts.
inline constexpr long long kMaxPathFrames = 1'000'000;

// ParaView camera keyframe fields: KeyTime, Position, FocalPoint, ViewUp, ViewAngle.
struct CameraKeyframe {
  double time = 0.0;  // seconds
  Camera camera;
};

// Orbit around focal_point about axis: the eye sits at distance from the focal point,
// elevation_deg above the plane perpendicular to axis, at azimuth
// azimuth_start_deg + azimuth_sweep_deg * (t / duration_s), azimuth 0 being the
// direction `front` projected onto that plane. View-up is the axis.
struct OrbitSpec {
  glm::dvec3 focal_point{0.0};
  glm::dvec3 axis{0.0, 0.0, 1.0};
  glm::dvec3 front{0.0, -1.0, 0.0};
  double distance = 1.0;
  double elevation_deg = 0.0;
  double azimuth_start_deg = 0.0;
  double azimuth_sweep_deg = 360.0;
  double duration_s = 1.0;
  double view_angle_deg = 30.0;
};

// How a keyframed path moves between its keyframes. Each is applied to the position, focal
// point, view-up and view angle separately; the view-up is re-orthogonalised afterwards.
enum class KeyframeInterpolation {
  // Cubic Hermite with Catmull-Rom tangents for uneven key spacing (the slope between a
  // key's two neighbours), one-sided at the first and last key: C1, and two keys give a
  // straight line at constant speed. The keys' view-ups are orthogonalised first.
  CatmullRom,
  // ParaView's "Spline" camera interpolation (VTK's camera interpolator: a Kochanek spline
  // with zero tension, bias and continuity). Its interior tangents are CatmullRom's; at the
  // first and last key the velocity is zero, so the camera eases in and out. The keys'
  // view-ups are normalised but not orthogonalised, as VTK stores them.
  Spline,
  // ParaView's "Linear" camera interpolation: piecewise linear between keys (C0).
  Linear,
};

// "CatmullRom", "Spline", "Linear"; the parser throws std::invalid_argument for others.
const char* keyframeInterpolationName(KeyframeInterpolation interpolation);
KeyframeInterpolation parseKeyframeInterpolation(std::string_view name);

class CameraPath {
 public:
  // Keyframes sorted by time; a single keyframe gives a still camera. Throws
  // std::invalid_argument for an empty list, decreasing or duplicate key times, or an
  // invalid camera (see normalizedCamera). The path runs from the first key time to the
  // last, or, given an animation duration (ParaView's convention: the animation spans
  // [0, duration] whatever its keys cover), from 0 to that duration, the camera holding
  // still before the first key and after the last; then every key time must lie in
  // [0, duration].
  static CameraPath fromKeyframes(std::vector<CameraKeyframe> keyframes,
                                  KeyframeInterpolation interpolation = KeyframeInterpolation::CatmullRom,
                                  std::optional<double> animation_duration_s = std::nullopt);
  static CameraPath orbit(const OrbitSpec& spec);

  double startTime() const;
  double endTime() const;
  double duration() const { return endTime() - startTime(); }

  // Camera at time t (clamped to [startTime, endTime]); always a valid, normalised camera.
  Camera sample(double t) const;
  // Frame k at time startTime + k / fps, k = 0 .. floor(duration * fps + 1e-9); at least one.
  // Throws std::invalid_argument for a non-finite or non-positive fps and for more than
  // kMaxPathFrames frames.
  std::vector<Camera> sampleFrames(double fps) const;
  std::vector<double> frameTimes(double fps) const;

  bool isOrbit() const { return is_orbit_; }
  const std::vector<CameraKeyframe>& keyframes() const { return keyframes_; }
  KeyframeInterpolation interpolation() const { return interpolation_; }
  // The animation duration the keyframed path was given, if any.
  std::optional<double> animationDuration() const { return animation_duration_s_; }
  const OrbitSpec& orbitSpec() const { return orbit_; }

 private:
  bool is_orbit_ = false;
  std::vector<CameraKeyframe> keyframes_;
  KeyframeInterpolation interpolation_ = KeyframeInterpolation::CatmullRom;
  std::optional<double> animation_duration_s_;
  OrbitSpec orbit_;
};

// JSON format: docs/file-formats.md "Camera path". source_name names the file in errors.
CameraPath cameraPathFromJson(const nlohmann::json& json, std::string_view source_name);
nlohmann::json cameraPathToJson(const CameraPath& path);
Camera cameraFromJson(const nlohmann::json& json, std::string_view source_name);
nlohmann::json cameraToJson(const Camera& camera);
// Reads a camera path file; throws std::runtime_error "FILE: problem".
CameraPath loadCameraPath(const std::filesystem::path& file);

}  // namespace keylight
