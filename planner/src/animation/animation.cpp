#include <keylight/dp/path_solver.h>
#include <keylight/planner/animation.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/render/volume_io.h>

#include "animation/animation_cache.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

namespace keylight {
namespace {

namespace fs = std::filesystem;
using animation_cache::Fingerprint;
constexpr double kDeg = 180.0 / std::numbers::pi;

}  // namespace

PlannerScene SceneData::planner() const {
  PlannerScene p(scene, plannerVolume(), planner_grids);
  if (!planner_level && !extinction.tau_by_axis[0].empty())
    p.shareExtinction(scene.lighting.light_volume_resolution, extinction);
  return p;
}

SceneData loadSceneData(const fs::path& scene_file, int view_size, bool render_frames,
                        const SceneLoadOptions& options) {
  SceneData data;
  data.scene_file = scene_file;
  data.scene = loadScene(scene_file, options);
  data.volume = readVolume(data.scene.volume_path);
  checkSampling(data.volume, data.scene.render, scene_file.string());
  const int resolution = data.scene.lighting.light_volume_resolution;
  const Volume level = plannerVolumeLevel(data.volume, view_size);
  const bool own_level = level.dims != data.volume.dims;
  MemoryEstimate need;
  need.add("volume samples", data.volume.sampleBytes()).add("planner level", own_level ? level.sampleBytes() : 0);
  if (render_frames || !own_level) need.add("extinction grid", extinctionGridBytes(data.volume.dims, resolution));
  // The planner's own grids from its level: the basis and, for a level, the check's.
  need.add("planner extinction grids",
           extinctionGridBytes(level.dims, std::min(resolution, kMaxBasisLightVolume)) +
               (own_level ? extinctionGridBytes(level.dims, checkLightVolumeResolution(resolution)) : 0));
  if (render_frames)
    need.add("frame light volumes", 3 * lightVolumeBytes(data.volume.dims, resolution))
        .add("frame buffers", frameBufferBytes(data.scene.render.width, data.scene.render.height));
  checkMemory(scene_file.string(), need, "lower the scene's light_volume.resolution or image size");
  try {
    if (render_frames || !own_level) {
      data.classified = classifyVolume(data.volume, data.scene.transfer_function);
      data.extinction = buildExtinctionGrid(data.classified, resolution);
    }
    if (own_level) data.planner_level = classifyVolume(level, data.scene.transfer_function);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(data.scene.volume_path.string() + ": " + e.what());
  }

  Fingerprint f;
  const Volume& v = data.volume;
  f.add(level.dims);
  f.add(v.dims)
      .add(v.spacing)
      .add(v.origin)
      .add(static_cast<int>(v.source_type))
      .largeBytes(v.samples.data(), v.samples.size());
  const TransferFunction& tf = data.scene.transfer_function;
  f.add(static_cast<int>(tf.color_space)).add(tf.opacity_unit_distance).add(tf.color.size()).add(tf.opacity.size());
  for (const auto& c : tf.color) f.add(c.x).add(c.rgb);
  for (const auto& o : tf.opacity) f.add(o.x).add(o.opacity).add(o.midpoint).add(o.sharpness);
  const RayCastSettings& r = data.scene.render;
  const LightingSettings& l = data.scene.lighting;
  // The order of the fields is the cache's key format: keep it.
  f.add(r.sample_step).add(r.early_termination).add(l.lookup_offset_cells).add(r.min_sample_visibility);
  f.add(l.light_volume_resolution).add(l.cone_aperture);
  data.fingerprint = f.value();
  return data;
}

std::vector<AnimationFrame> animationFrames(const CameraPath& path, double fps, int first_frame, int last_frame) {
  if (!std::isfinite(fps) || fps <= 0.0 || fps > 1000.0)
    throw std::invalid_argument("fps must be in (0, 1000], got " + std::to_string(fps));
  const std::vector<Camera> cameras = path.sampleFrames(fps);
  const std::vector<double> times = path.frameTimes(fps);
  const int count = static_cast<int>(cameras.size());
  const int last = last_frame < 0 ? count - 1 : last_frame;
  if (first_frame < 0 || first_frame > last || last >= count)
    throw std::invalid_argument("frame range " + std::to_string(first_frame) + "-" + std::to_string(last) +
                                " is outside the path's frames 0-" + std::to_string(count - 1));
  std::vector<AnimationFrame> frames;
  for (int k = first_frame; k <= last; ++k) frames.push_back({k, times[k], cameras[k]});
  return frames;
}

std::vector<float> keyLightLandscape(const SceneData& data, const Camera& camera, const AnimationSettings& s) {
  PlanSettings settings = s.plan;
  settings.accessories = false;
  return checkedLandscape(planView(data.planner(), camera, settings).slice);
}

PathProblem keyPathProblem(const SearchVolume& volume, const std::vector<AnimationFrame>& frames, BoundFrame bound) {
  if (static_cast<int>(frames.size()) != volume.frame_count)
    throw std::invalid_argument("keyPathProblem: " + std::to_string(frames.size()) + " frames for a search volume of " +
                                std::to_string(volume.frame_count));
  const SphericalGrid& grid = volume.grid;
  PathProblem problem;
  problem.slices.resize(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    PathSlice& slice = problem.slices[k];
    slice.value.assign(volume.slice(static_cast<int>(k)), volume.slice(static_cast<int>(k)) + grid.size());
    slice.direction.resize(grid.size());
    const EyeFrame frame = eyeFrame(frames[k].camera);
    for (int i = 0; i < grid.size(); ++i)
      slice.direction[i] = bound == BoundFrame::World ? grid.worldVector(i, frame) : grid.eyeVector(i);
  }
  return problem;
}

double eyeRotationAngle(const Camera& camera_a, const Camera& camera_b) {
  const EyeFrame a = eyeFrame(camera_a), b = eyeFrame(camera_b);
  // R = sum_i b_i a_i^T takes frame a to frame b; its angle from the trace.
  const double trace = glm::dot(a.right, b.right) + glm::dot(a.up, b.up) + glm::dot(a.back, b.back);
  return std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0));
}

double cameraPeakStep(const std::vector<AnimationFrame>& frames) {
  double peak = 0.0;
  for (std::size_t k = 1; k < frames.size(); ++k)
    peak = std::max(peak, eyeRotationAngle(frames[k - 1].camera, frames[k].camera));
  return peak;
}

std::vector<int> sliceKeyframes(const std::vector<AnimationFrame>& frames, double spacing_rad) {
  const int count = static_cast<int>(frames.size());
  std::vector<int> keys;
  if (count == 0) return keys;
  keys.push_back(0);
  for (int k = 1; k < count; ++k) {
    const bool last = k == count - 1;
    const bool next_too_far = !last && eyeRotationAngle(frames[keys.back()].camera, frames[k + 1].camera) > spacing_rad;
    if (spacing_rad <= 0.0 || last || next_too_far) keys.push_back(k);
  }
  return keys;
}

namespace {

std::string infeasibleSpeedText(double speed, double slowest, double camera_speed, BoundFrame frame) {
  char msg[512];
  std::snprintf(msg, sizeof msg,
                "a speed bound of %.6g deg/s leaves no feasible key-light path in the %s frame: the slowest "
                "feasible speed is %.6g deg/s (the camera turns up to %.4g deg/s; the key light must stay in the "
                "eye-frame search region)",
                speed, frame == BoundFrame::World ? "world" : "eye", slowest, camera_speed);
  return msg;
}

}  // namespace

InfeasibleSpeedBound::InfeasibleSpeedBound(double speed, double slowest, double camera_speed, BoundFrame frame)
    : std::runtime_error(infeasibleSpeedText(speed, slowest, camera_speed, frame)),
      speed_deg_s(speed),
      slowest_feasible_deg_s(slowest),
      camera_speed_deg_s(camera_speed),
      bound_frame(frame) {}

ChosenBounds chooseBounds(const PathProblem& problem, const std::vector<AnimationFrame>& frames,
                          const SphericalGrid& grid, const AnimationSettings& s) {
  ChosenBounds b;
  b.slowest_feasible_step_rad = slowestFeasibleStep(problem);
  if (!std::isfinite(b.slowest_feasible_step_rad))
    throw std::runtime_error("no key-light path exists: some frame has no allowed light direction");
  const double fps = s.fps;
  if (s.max_speed_deg_s) {
    const double speed = *s.max_speed_deg_s;
    if (!std::isfinite(speed) || speed <= 0.0)
      throw std::invalid_argument("max_speed_deg_s must be a positive number of deg/s");
    b.max_step_rad = speed / kDeg / fps;
    b.source = "user";
    if (b.max_step_rad < b.slowest_feasible_step_rad) {
      const double slowest = b.slowest_feasible_step_rad * kDeg * fps;
      if (!s.relax_infeasible)
        throw InfeasibleSpeedBound(speed, slowest, cameraPeakStep(frames) * kDeg * fps, s.bound_frame);
      b.max_step_rad = b.slowest_feasible_step_rad;
      b.source = "relaxed";
    }
  } else {
    b.max_step_rad = std::sqrt(2.0) * grid.step + (s.bound_frame == BoundFrame::World ? cameraPeakStep(frames) : 0.0);
    b.max_step_rad = std::max(b.max_step_rad, b.slowest_feasible_step_rad);
    b.source = "default";
  }
  if (s.continuity == Continuity::C2) {
    if (s.max_accel_deg_s2) {
      const double accel = *s.max_accel_deg_s2;
      if (!std::isfinite(accel) || accel <= 0.0)
        throw std::invalid_argument("max_accel_deg_s2 must be a positive number of deg/s^2");
      b.max_turn_rad = accel / kDeg / (fps * fps);
    } else {
      b.max_turn_rad = grid.step;
    }
  }
  return b;
}

std::vector<glm::dvec3> smoothKeyPath(const std::vector<glm::dvec3>& p, Continuity continuity) {
  const std::size_t n = p.size();
  if (n < 3) return p;
  // Uniform B-spline with the path's directions as control points, evaluated at the
  // parameter of each control point: quadratic (C1) weights 1/8, 6/8, 1/8; cubic (C2)
  // 1/6, 4/6, 1/6. The ends take the mirror control point 2 p0 - p1, which keeps the
  // end directions and a linear start or finish exactly.
  const double side = continuity == Continuity::C1 ? 1.0 / 8.0 : 1.0 / 6.0;
  const double centre = 1.0 - 2.0 * side;
  std::vector<glm::dvec3> out(n);
  for (std::size_t t = 0; t < n; ++t) {
    const glm::dvec3 prev = t == 0 ? 2.0 * p[0] - p[1] : p[t - 1];
    const glm::dvec3 next = t + 1 == n ? 2.0 * p[n - 1] - p[n - 2] : p[t + 1];
    const glm::dvec3 s = side * prev + centre * p[t] + side * next;
    const double len = glm::length(s);
    out[t] = len > 1e-12 ? s / len : p[t];
  }
  return out;
}

AccessoryResult fitAccessoryLights(const SceneData& data, const Camera& camera, const Light& key,
                                   const AnimationSettings& s) {
  return planAccessoriesForKey(data.planner(), camera, key, s.plan);
}

std::vector<Light> frameRig(const LightPathFrame& frame) {
  std::vector<Light> rig{Light{frame.key, 1.0, LightRole::Key}};
  for (const auto& f : frame.fills) rig.push_back(f.light);
  for (const auto& d : frame.details) rig.push_back(d.light);
  return rig;
}

}  // namespace keylight
