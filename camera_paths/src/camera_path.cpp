#include <keylight/camera_paths/camera_path.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>

#include "validation.h"

namespace keylight {
namespace {

using detail::formatNumber;
using detail::isFinite;

double maxAbs(const glm::dvec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

// --- Keyframes ---------------------------------------------------------------------

// Catmull-Rom tangent for non-uniform times: the slope between the neighbours of key i,
// one-sided at the ends. Shared by the two segments meeting at key i, hence C1 there.
template <class Get>
auto catmullRomTangent(const std::vector<CameraKeyframe>& keys, size_t i, Get get) {
  const size_t lo = i == 0 ? 0 : i - 1;
  const size_t hi = i + 1 == keys.size() ? i : i + 1;
  return (get(hi) - get(lo)) / (keys[hi].time - keys[lo].time);
}

// Cubic Hermite on segment [i, i+1] at s in [0, 1]; get(k) is the value at key k. The
// basis is exactly (1,0,0,0) at s = 0 and (0,0,1,0) at s = 1, so keyframe values are
// reproduced bit for bit.
template <class Get>
auto hermite(const std::vector<CameraKeyframe>& keys, size_t i, double s, Get get) {
  const double dt = keys[i + 1].time - keys[i].time;
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
  const double h10 = s3 - 2.0 * s2 + s;
  const double h01 = -2.0 * s3 + 3.0 * s2;
  const double h11 = s3 - s2;
  return h00 * get(i) + (h10 * dt) * catmullRomTangent(keys, i, get) + h01 * get(i + 1) +
         (h11 * dt) * catmullRomTangent(keys, i + 1, get);
}

// ParaView's spline (VTK's Kochanek spline at zero tension, bias and continuity) on
// segment [i, i+1] at s in [0, 1], in VTK's own form and order of operations so that the
// cameras agree with ParaView's to rounding. Its tangents are per segment: at an interior
// key the Catmull-Rom slope times the length of the segment it leaves (dd) or enters (ds);
// at the first and last key zero, VTK's default end constraint.
template <class Get>
auto paraViewSpline(const std::vector<CameraKeyframe>& keys, size_t i, double s, Get get) {
  const size_t last = keys.size() - 1;
  using Value = decltype(get(size_t{0}));
  const auto tangents = [&](size_t k, Value& ds, Value& dd) {
    ds = dd = Value(0.0);
    if (k == 0 || k == last) return;
    const Value chord_sum = (get(k) - get(k - 1)) / 2.0 + (get(k + 1) - get(k)) / 2.0;
    const double n0 = keys[k].time - keys[k - 1].time, n1 = keys[k + 1].time - keys[k].time;
    ds = chord_sum * (2 * n0 / (n0 + n1));
    dd = chord_sum * (2 * n1 / (n0 + n1));
  };
  Value ds_i, dd_i, ds_next, dd_next;
  tangents(i, ds_i, dd_i);
  tangents(i + 1, ds_next, dd_next);
  const Value y0 = get(i), y1 = get(i + 1);
  const Value c2 = (-3.0 * y0) + (3.0 * y1) + (-2.0 * dd_i) + (-1.0 * ds_next);
  const Value c3 = (2.0 * y0) + (-2.0 * y1) + (1.0 * dd_i) + (1.0 * ds_next);
  return s * (s * (s * c3 + c2) + dd_i) + y0;
}

template <class Get>
auto interpolateKeys(KeyframeInterpolation interpolation, const std::vector<CameraKeyframe>& keys, size_t i, double s,
                     Get get) {
  switch (interpolation) {
    case KeyframeInterpolation::Spline:
      return paraViewSpline(keys, i, s, get);
    case KeyframeInterpolation::Linear:
      return get(i) + s * (get(i + 1) - get(i));
    case KeyframeInterpolation::CatmullRom:
      break;
  }
  return hermite(keys, i, s, get);
}

// The view-up a key contributes: CatmullRom interpolates the orthogonalised one, so that
// [0,0,5] weighs like [0,0,1] and a key that is not orthogonal does not drag its
// neighbours' segments; ParaView's modes interpolate it as vtkCamera stores it, normalised
// only.
glm::dvec3 keyViewUp(KeyframeInterpolation interpolation, const Camera& key) {
  if (interpolation != KeyframeInterpolation::CatmullRom) {
    const double length = glm::length(key.view_up);
    if (length > 0.0 && std::isfinite(length)) return key.view_up / length;
  }
  return normalizedCamera(key).view_up;
}

Camera sampleKeyframes(const std::vector<CameraKeyframe>& keys, KeyframeInterpolation interpolation, double t) {
  if (keys.size() == 1) return normalizedCamera(keys.front().camera);
  t = std::clamp(t, keys.front().time, keys.back().time);
  // Segment i with keys[i].time <= t < keys[i+1].time; the last one includes its end.
  const auto after =
      std::upper_bound(keys.begin(), keys.end(), t, [](double v, const CameraKeyframe& k) { return v < k.time; });
  const size_t i = std::min<size_t>(after - keys.begin(), keys.size() - 1) - 1;
  const double s = (t - keys[i].time) / (keys[i + 1].time - keys[i].time);

  Camera c;
  c.position = interpolateKeys(interpolation, keys, i, s, [&](size_t k) { return keys[k].camera.position; });
  c.focal_point = interpolateKeys(interpolation, keys, i, s, [&](size_t k) { return keys[k].camera.focal_point; });
  c.view_up =
      interpolateKeys(interpolation, keys, i, s, [&](size_t k) { return keyViewUp(interpolation, keys[k].camera); });
  c.view_angle_deg =
      interpolateKeys(interpolation, keys, i, s, [&](size_t k) { return keys[k].camera.view_angle_deg; });

  // Hermite overshoot can leave the valid range between keys; keep the camera usable.
  c.view_angle_deg = std::clamp(c.view_angle_deg, 1e-6, 180.0 - 1e-6);
  if (c.position == c.focal_point) {
    // Eye and focal point cross (e.g. swapped between two keys): look the way the nearer
    // key looks rather than fail.
    const Camera& nearer = keys[s < 0.5 ? i : i + 1].camera;
    c.focal_point = c.position + (nearer.focal_point - nearer.position);
  }
  return normalizedCamera(c);
}

// --- Orbit -------------------------------------------------------------------------

// sin and cos of an angle in degrees, exact at multiples of 90 so that an elevation of
// +-90 puts the eye exactly on the axis and quarter turns land exactly on the basis.
void sinCosDeg(double deg, double& s, double& c) {
  const double r = std::fmod(deg, 360.0);  // exact
  const double quarter = r / 90.0;
  if (quarter == std::round(quarter)) {
    static constexpr double kSin[4] = {0.0, 1.0, 0.0, -1.0};
    static constexpr double kCos[4] = {1.0, 0.0, -1.0, 0.0};
    const int k = (static_cast<int>(quarter) % 4 + 4) % 4;
    s = kSin[k];
    c = kCos[k];
    return;
  }
  const double rad = r * (std::numbers::pi / 180.0);
  s = std::sin(rad);
  c = std::cos(rad);
}

// Right-handed orthonormal basis of the orbit: u = azimuth 0 (front projected onto the
// plane perpendicular to the axis), v = azimuth 90 = axis x u, a = axis.
struct OrbitBasis {
  glm::dvec3 u, v, a;
};

OrbitBasis orbitBasis(const OrbitSpec& spec) {
  OrbitBasis b;
  b.a = glm::normalize(spec.axis / maxAbs(spec.axis));
  glm::dvec3 front = spec.front == glm::dvec3(0.0) ? spec.front : spec.front / maxAbs(spec.front);
  glm::dvec3 u = front - glm::dot(front, b.a) * b.a;
  if (glm::length(u) < 1e-9 * glm::length(front) || front == glm::dvec3(0.0)) {
    // Front along the axis says nothing about azimuth 0: use the world axis least aligned
    // with the orbit axis instead, which is the best-conditioned choice.
    const glm::dvec3 m = glm::abs(b.a);
    front = m.x <= m.y && m.x <= m.z ? glm::dvec3(1, 0, 0) : m.y <= m.z ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
    u = front - glm::dot(front, b.a) * b.a;
  }
  b.u = glm::normalize(u);
  b.v = glm::cross(b.a, b.u);
  return b;
}

void validateOrbit(const OrbitSpec& spec) {
  if (!isFinite(spec.focal_point) || !isFinite(spec.axis) || !isFinite(spec.front) || !std::isfinite(spec.distance) ||
      !std::isfinite(spec.elevation_deg) || !std::isfinite(spec.azimuth_start_deg) ||
      !std::isfinite(spec.azimuth_sweep_deg) || !std::isfinite(spec.duration_s) ||
      !std::isfinite(spec.view_angle_deg)) {
    throw std::invalid_argument("orbit has a non-finite field");
  }
  if (!(spec.distance > 0.0)) {
    throw std::invalid_argument("orbit distance " + formatNumber(spec.distance) + " must be positive");
  }
  // A distance lost in the rounding of the focal point would put the eye on it.
  if (spec.distance <= 1e-12 * maxAbs(spec.focal_point)) {
    throw std::invalid_argument("orbit distance " + formatNumber(spec.distance) +
                                " is too small for the focal point's magnitude");
  }
  if (!(spec.duration_s > 0.0)) {
    throw std::invalid_argument("orbit duration " + formatNumber(spec.duration_s) + " s must be positive");
  }
  if (spec.axis == glm::dvec3(0.0)) throw std::invalid_argument("orbit axis is zero");
  if (!(spec.view_angle_deg > 0.0 && spec.view_angle_deg < 180.0)) {
    throw std::invalid_argument("orbit view angle " + formatNumber(spec.view_angle_deg) + " deg is outside (0, 180)");
  }
}

Camera sampleOrbit(const OrbitSpec& spec, double t) {
  const OrbitBasis b = orbitBasis(spec);
  t = std::clamp(t, 0.0, spec.duration_s);
  double sin_az, cos_az, sin_el, cos_el;
  sinCosDeg(spec.azimuth_start_deg + spec.azimuth_sweep_deg * (t / spec.duration_s), sin_az, cos_az);
  sinCosDeg(spec.elevation_deg, sin_el, cos_el);
  const glm::dvec3 horizontal = cos_az * b.u + sin_az * b.v;
  Camera c;
  c.focal_point = spec.focal_point;
  c.position = spec.focal_point + spec.distance * (cos_el * horizontal + sin_el * b.a);
  // The axis orthogonalised against the view direction, in closed form. At elevation
  // +-90 this is -+horizontal, the limit of the nearby elevations, so the image turns
  // smoothly with azimuth instead of snapping to an arbitrary world axis.
  c.view_up = cos_el * b.a - sin_el * horizontal;
  c.view_angle_deg = spec.view_angle_deg;
  return c;
}

}  // namespace

const char* keyframeInterpolationName(KeyframeInterpolation interpolation) {
  switch (interpolation) {
    case KeyframeInterpolation::Spline:
      return "Spline";
    case KeyframeInterpolation::Linear:
      return "Linear";
    case KeyframeInterpolation::CatmullRom:
      break;
  }
  return "CatmullRom";
}

KeyframeInterpolation parseKeyframeInterpolation(std::string_view name) {
  for (KeyframeInterpolation k :
       {KeyframeInterpolation::CatmullRom, KeyframeInterpolation::Spline, KeyframeInterpolation::Linear}) {
    if (name == keyframeInterpolationName(k)) return k;
  }
  throw std::invalid_argument("unknown interpolation \"" + std::string(name) +
                              "\" (expected \"CatmullRom\", \"Spline\" or \"Linear\")");
}

CameraPath CameraPath::fromKeyframes(std::vector<CameraKeyframe> keyframes, KeyframeInterpolation interpolation,
                                     std::optional<double> animation_duration_s) {
  if (keyframes.empty()) throw std::invalid_argument("camera path has no keyframes");
  for (const CameraKeyframe& k : keyframes) {
    if (!std::isfinite(k.time)) {
      throw std::invalid_argument("keyframe time " + formatNumber(k.time) + " is not finite");
    }
  }
  std::stable_sort(keyframes.begin(), keyframes.end(),
                   [](const CameraKeyframe& a, const CameraKeyframe& b) { return a.time < b.time; });
  for (size_t i = 1; i < keyframes.size(); ++i) {
    if (keyframes[i].time == keyframes[i - 1].time) {
      throw std::invalid_argument("two keyframes share the key time " + formatNumber(keyframes[i].time) + " s");
    }
  }
  for (const CameraKeyframe& k : keyframes) {
    try {
      normalizedCamera(k.camera);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("keyframe at " + formatNumber(k.time) + " s: " + e.what());
    }
  }
  if (animation_duration_s) {
    const double d = *animation_duration_s;
    if (!(d > 0.0) || !std::isfinite(d)) {
      throw std::invalid_argument("animation duration " + formatNumber(d) + " s must be positive and finite");
    }
    if (keyframes.front().time < 0.0 || keyframes.back().time > d) {
      throw std::invalid_argument("key times must lie within the animation's [0, " + formatNumber(d) + "] s");
    }
  }
  CameraPath path;
  path.keyframes_ = std::move(keyframes);
  path.interpolation_ = interpolation;
  path.animation_duration_s_ = animation_duration_s;
  return path;
}

CameraPath CameraPath::orbit(const OrbitSpec& spec) {
  validateOrbit(spec);
  CameraPath path;
  path.is_orbit_ = true;
  path.orbit_ = spec;
  return path;
}

double CameraPath::startTime() const { return is_orbit_ || animation_duration_s_ ? 0.0 : keyframes_.front().time; }

double CameraPath::endTime() const {
  if (is_orbit_) return orbit_.duration_s;
  return animation_duration_s_ ? *animation_duration_s_ : keyframes_.back().time;
}

Camera CameraPath::sample(double t) const {
  if (std::isnan(t)) throw std::invalid_argument("camera path sampled at time NaN");
  return is_orbit_ ? sampleOrbit(orbit_, t) : sampleKeyframes(keyframes_, interpolation_, t);
}

std::vector<double> CameraPath::frameTimes(double fps) const {
  if (!(fps > 0.0) || !std::isfinite(fps)) {
    throw std::invalid_argument("frame rate " + formatNumber(fps) + " must be a positive finite number");
  }
  // The 1e-9 keeps a last frame that lands on endTime up to rounding (e.g. 8 s * 30 fps).
  const double last = std::floor(duration() * fps + 1e-9);
  if (!(last < static_cast<double>(kMaxPathFrames))) {
    throw std::invalid_argument("frame rate " + formatNumber(fps) + " over the path's " + formatNumber(duration()) +
                                " s gives " + formatNumber(last + 1) + " frames, more than " +
                                std::to_string(kMaxPathFrames) + "; lower the frame rate or the duration");
  }
  std::vector<double> times(static_cast<size_t>(last) + 1);
  for (size_t k = 0; k < times.size(); ++k) {
    times[k] = std::min(startTime() + static_cast<double>(k) / fps, endTime());
  }
  return times;
}

std::vector<Camera> CameraPath::sampleFrames(double fps) const {
  std::vector<Camera> frames;
  for (double t : frameTimes(fps)) frames.push_back(sample(t));
  return frames;
}

}  // namespace keylight
