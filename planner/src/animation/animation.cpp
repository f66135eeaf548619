#include <keylight/camera_paths/json_file.h>
#include <keylight/planner/animation.h>
#include <keylight/planner/view_phases.h>

#include <keylight/dp/path_solver.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/atomic_file.h>
#include <keylight/render/image_io.h>
#include <keylight/render/renderer.h>
#include <keylight/render/volume_io.h>

#include <tbb/parallel_for.h>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace keylight {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
constexpr double kDeg = 180.0 / std::numbers::pi;

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// FNV-1a, 64 bit: a stable fingerprint of the inputs of a cached result (not a security
// hash; a collision would need adversarial inputs).
class Fingerprint {
 public:
  Fingerprint& bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      h_ ^= p[i];
      h_ *= 1099511628211ull;
    }
    return *this;
  }
  template <class T>
  Fingerprint& add(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    return bytes(&value, sizeof(T));
  }
  Fingerprint& add(const std::string& s) {
    add(s.size());
    return bytes(s.data(), s.size());
  }
  // A large buffer (a volume's samples): FNV-1a over 8-byte words in blocks of 1 MiB,
  // in parallel, the blocks' hashes then added in order (the same value for any thread
  // count; 8 bytes a step instead of one).
  Fingerprint& largeBytes(const void* data, std::size_t size) {
    constexpr std::size_t kBlock = std::size_t{1} << 20;
    const auto* p = static_cast<const unsigned char*>(data);
    const std::size_t blocks = (size + kBlock - 1) / kBlock;
    std::vector<std::uint64_t> hashes(blocks);
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
      const std::size_t begin = b * kBlock, end = std::min(size, begin + kBlock);
      std::uint64_t h = 1469598103934665603ull;
      std::size_t i = begin;
      for (; i + 8 <= end; i += 8) {
        std::uint64_t word;
        std::memcpy(&word, p + i, 8);
        h = (h ^ word) * 1099511628211ull;
      }
      for (; i < end; ++i) h = (h ^ p[i]) * 1099511628211ull;
      hashes[b] = h;
    });
    add(size);
    return bytes(hashes.data(), hashes.size() * sizeof(std::uint64_t));
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

std::string hex(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string frameName(int frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04d", frame);
  return buf;
}

void writeText(const fs::path& file, const std::string& text) {
  writeFileAtomically(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw std::runtime_error(file.string() + ": cannot write");
  });
}

// A cache entry that cannot be read is a miss, never an error: the work is redone.
std::optional<nlohmann::json> readJsonQuietly(const fs::path& file) {
  try {
    return readJsonFile(file, "cache entry");
  } catch (const std::runtime_error&) {
    return std::nullopt;
  }
}

// Every plan setting that changes a view's key landscape or its accessory lights, the
// objective's readings and the accessory searches' options resolved.
void addPlanSettings(Fingerprint& f, const PlanSettings& p) {
  f.add(static_cast<int>(p.mode)).add(p.key_n).add(p.accessory_n).add(p.coarse_n).add(p.whole_slice);
  f.add(static_cast<int>(p.basis_layout)).add(p.basis_aperture).add(p.accurate_check).add(p.accurate_climb);
  f.add(p.check_separation).add(p.check_rounds).add(p.view_size).add(p.phases).add(p.light_volume);
  f.add(p.check_on_basis_grid).add(p.normal_table_size).add(p.view_sample_step);
  f.add(static_cast<int>(p.accessory_mode.value_or(p.mode)));
  const KeyObjectiveOptions o = p.objectiveOptions();
  f.add(o.alpha).add(static_cast<int>(o.jnd)).add(o.local.gate_attached_shadow).add(o.local.tangent_plane);
  f.add(o.local.silhouette_min_cos)
      .add(o.contour_min_contrast)
      .add(o.min_shadow_length_px)
      .add(o.require_visible_caster);
  f.add(o.caster_depth_tolerance_voxels).add(o.caster_thickness_voxels).add(static_cast<int>(o.caster_search));
  f.add(o.fisher_guard).add(static_cast<int>(o.shadow_amount)).add(o.shadow_amount_n0_per_sqrt_px);
  f.add(o.aerial_clamp).add(o.aerial_translucent_only).add(o.aerial_fisher_guard);
  const AccessoryOptions& a = p.accessory_options;
  f.add(a.fill_intensities.size());
  for (double v : a.fill_intensities) f.add(v);
  f.add(a.detail_intensities.size());
  for (double v : a.detail_intensities) f.add(v);
  f.add(a.min_gain).add(a.min_strength).add(a.max_fill_lights).add(a.max_detail_lights).add(a.shadow_threshold);
  f.add(a.ratio_threshold).add(static_cast<int>(a.fill_perceptibility_scope));
}
std::string sliceKey(const SceneData& data, const AnimationSettings& s) {
  Fingerprint f;
  f.add(std::string("keylight-slice-v2")).add(kKeyObjectiveRevision).add(data.fingerprint);
  addPlanSettings(f, s.plan);
  return hex(f.value());
}
std::string accessoryKey(const SceneData& data, const AnimationSettings& s, const Light& key) {
  Fingerprint f;
  f.add(std::string("keylight-accessory-v3")).add(kKeyObjectiveRevision).add(data.fingerprint);
  addPlanSettings(f, s.plan);
  f.add(key.direction.lon).add(key.direction.lat).add(key.intensity);
  return hex(f.value());
}

std::optional<std::vector<float>> loadCachedSlice(const fs::path& dir, int frame, const std::string& key,
                                                  const Camera& camera, std::size_t nodes) {
  const auto header = readJsonQuietly(dir / (frameName(frame) + ".json"));
  if (!header || header->value("key", std::string()) != key || !header->contains("camera") ||
      (*header)["camera"] != cameraToJson(camera))
    return std::nullopt;
  std::vector<float> values(nodes);
  std::FILE* f = std::fopen((dir / (frameName(frame) + ".raw")).c_str(), "rb");
  if (!f) return std::nullopt;
  const std::size_t got = std::fread(values.data(), sizeof(float), nodes, f);
  const bool extra = std::fgetc(f) != EOF;
  std::fclose(f);
  if (got != nodes || extra) return std::nullopt;
  return values;
}

// Data first, header second: a header names a complete data file or none at all.
void storeCachedSlice(const fs::path& dir, int frame, const std::string& key, const Camera& camera,
                      const std::vector<float>& values) {
  const fs::path raw = dir / (frameName(frame) + ".raw");
  writeFileAtomically(raw, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    const bool ok = f && std::fwrite(values.data(), sizeof(float), values.size(), f) == values.size();
    if (f && std::fclose(f) != 0) throw std::runtime_error(raw.string() + ": cannot write");
    if (!ok) throw std::runtime_error(raw.string() + ": cannot write");
  });
  writeText(dir / (frameName(frame) + ".json"),
            nlohmann::json{{"key", key}, {"frame", frame}, {"camera", cameraToJson(camera)}}.dump() + "\n");
}

nlohmann::json accessoryToJson(const AccessoryResult& r) {
  auto steps = [](const std::vector<AccessoryStep>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& s : v) {
      nlohmann::json j = lightToJson(s.light);
      // Exact radians as well: the degrees of lightToJson would not round-trip bitwise.
      j["lon_rad"] = s.light.direction.lon;
      j["lat_rad"] = s.light.direction.lat;
      j["strength"] = s.terms.strength;
      j["perceptibility"] = s.terms.perceptibility;
      j["value"] = s.terms.value;
      a.push_back(std::move(j));
    }
    return a;
  };
  return {{"fills", steps(r.fills)}, {"details", steps(r.details)}};
}

AccessoryResult accessoryFromJson(const nlohmann::json& j) {
  auto steps = [](const nlohmann::json& a) {
    std::vector<AccessoryStep> v;
    for (const auto& e : a) {
      AccessoryStep s;
      s.light = lightFromJson(e, "accessory cache");
      s.light.direction = {e.at("lon_rad").get<double>(), e.at("lat_rad").get<double>()};
      s.terms.strength = e.at("strength").get<double>();
      s.terms.perceptibility = e.at("perceptibility").get<double>();
      s.terms.value = e.at("value").get<double>();
      v.push_back(s);
    }
    return v;
  };
  AccessoryResult r;
  r.fills = steps(j.at("fills"));
  r.details = steps(j.at("details"));
  return r;
}

PlannedLight planned(const AccessoryStep& s) { return PlannedLight{s.light, s.terms.strength, s.terms.perceptibility}; }

std::string continuityName(Continuity c) { return c == Continuity::C1 ? "c1" : "c2"; }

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

namespace {

using ReportFn = std::function<void(const char* stage, int done, int total, int reused)>;

// Stage 1: the search volume, one key-light landscape per frame. Exact landscapes at the
// keyframes (all frames unless slice_spacing_deg > 0), the others interpolated linearly by
// frame between the two keyframes around them: the eye-frame landscape changes with the
// camera's rotation, so a slowly turning camera needs few. Sets slice_exact per frame.
SearchVolume searchVolumeOf(const SceneData& data, const std::vector<AnimationFrame>& frames,
                            const AnimationSettings& s, const fs::path& cache_dir, const ReportFn& report,
                            AnimationRunStats& st, std::vector<bool>& slice_exact) {
  const int count = static_cast<int>(frames.size());
  const SphericalGrid grid = keyLightGrid(s.plan.key_n);
  SearchVolume volume;
  volume.grid = grid;
  volume.first_frame = frames.front().frame;
  volume.frame_count = count;
  volume.value.resize(static_cast<std::size_t>(count) * grid.size());
  const fs::path slice_dir = cache_dir.empty() ? fs::path() : cache_dir / "slices";
  if (!slice_dir.empty()) fs::create_directories(slice_dir);
  const std::string slice_key = sliceKey(data, s);
  const std::vector<int> keyframes = sliceKeyframes(frames, s.slice_spacing_deg / kDeg);
  const int key_count = static_cast<int>(keyframes.size());
  report("slices", 0, key_count, 0);
  for (int q = 0; q < key_count; ++q) {
    const int k = keyframes[q];
    std::optional<std::vector<float>> values;
    if (!slice_dir.empty())
      values = loadCachedSlice(slice_dir, frames[k].frame, slice_key, frames[k].camera, grid.size());
    if (values) {
      ++st.slices_reused;
    } else {
      values = keyLightLandscape(data, frames[k].camera, s);
      if (!slice_dir.empty()) storeCachedSlice(slice_dir, frames[k].frame, slice_key, frames[k].camera, *values);
      ++st.slices_computed;
    }
    std::copy(values->begin(), values->end(), volume.value.begin() + static_cast<std::ptrdiff_t>(k) * grid.size());
    report("slices", q + 1, key_count, st.slices_reused);
  }
  slice_exact.assign(count, false);
  for (int k : keyframes) slice_exact[k] = true;
  for (int q = 0; q + 1 < key_count; ++q) {
    const int a = keyframes[q], b = keyframes[q + 1];
    const float* va = volume.slice(a);
    const float* vb = volume.slice(b);
    for (int k = a + 1; k < b; ++k) {
      const float t = static_cast<float>(k - a) / static_cast<float>(b - a);
      float* out = volume.value.data() + static_cast<std::ptrdiff_t>(k) * grid.size();
      for (int i = 0; i < grid.size(); ++i) out[i] = (1.0f - t) * va[i] + t * vb[i];
      ++st.slices_interpolated;
    }
  }
  return volume;
}

// Stages 2 and 3: the key-light path by dynamic programming (dp/, docs/dp.md), smoothed in
// the frame the bounds apply in, as a LightPath with every frame's key and optimum.
LightPath keyPathOf(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                    const SearchVolume& volume, const std::vector<bool>& slice_exact, AnimationRunStats& st) {
  const int count = static_cast<int>(frames.size());
  const SphericalGrid& grid = volume.grid;
  const auto t0 = Clock::now();
  const PathProblem problem = keyPathProblem(volume, frames, s.bound_frame);
  const ChosenBounds bounds = chooseBounds(problem, frames, grid, s);
  const PathSolution solution = solvePath(problem, PathBounds{bounds.max_step_rad, bounds.max_turn_rad});
  st.dp_s = secondsSince(t0);

  std::vector<glm::dvec3> nodes(count);
  for (int k = 0; k < count; ++k) nodes[k] = problem.slices[k].direction[solution.node[k]];
  const std::vector<glm::dvec3> smooth = smoothKeyPath(nodes, s.continuity);

  LightPath path;
  path.scene = data.scene_file.string();
  path.fps = s.fps;
  path.continuity = continuityName(s.continuity);
  path.bound_frame = s.bound_frame == BoundFrame::World ? "world" : "eye";
  path.max_speed_deg_s = bounds.max_step_rad * kDeg * s.fps;
  path.max_accel_deg_s2 = bounds.max_turn_rad ? *bounds.max_turn_rad * kDeg * s.fps * s.fps : 0.0;
  path.bound_source = bounds.source;
  path.slowest_feasible_speed_deg_s = bounds.slowest_feasible_step_rad * kDeg * s.fps;
  path.search_mode = s.plan.mode == SearchMode::Simplified ? "simplified" : "accurate";
  path.slice_spacing_deg = s.slice_spacing_deg;
  path.grid = grid;
  path.total_value = solution.total_value;
  for (int k = 0; k < count; ++k) {
    LightPathFrame f;
    f.frame = frames[k].frame;
    f.time_s = frames[k].time_s;
    f.camera = frames[k].camera;
    const EyeFrame eye = eyeFrame(f.camera);
    const glm::dvec3 eye_vector = s.bound_frame == BoundFrame::World ? eyeFromWorld(eye, smooth[k]) : smooth[k];
    f.key = lonLatFromEyeVector(eye_vector);
    f.key_world = worldFromEye(eye, eye_vector);
    f.key_node = solution.node[k];
    f.key_node_direction = grid.node(f.key_node);
    const std::vector<float> slice(volume.slice(k), volume.slice(k) + grid.size());
    f.key_value = slice[f.key_node];
    // Outside the grid (the smoothing can leave it by a fraction of a step) the nearest
    // edge's value stands in: bilinear() clamps.
    f.key_value_smoothed = grid.bilinear(slice, f.key);
    const GridArgmax best = argmax(slice);
    f.optimum_node = best.index;
    f.optimum = grid.node(best.index);
    f.optimum_world = grid.worldVector(best.index, eye);
    f.optimum_value = best.value;
    f.slice_exact = slice_exact[k];
    path.independent_total_value += best.value;
    path.frames.push_back(std::move(f));
  }
  return path;
}

// One frame's accessory fit from the cache when its key and camera match.
std::optional<AccessoryResult> cachedAccessories(const fs::path& file, const std::string& key_text,
                                                 const Camera& camera) {
  if (file.empty()) return std::nullopt;
  const auto cached = readJsonQuietly(file);
  if (!cached || cached->value("key", std::string()) != key_text || !cached->contains("camera") ||
      (*cached)["camera"] != cameraToJson(camera))
    return std::nullopt;
  try {
    return accessoryFromJson(*cached);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

// Stage 4: fill and detail lights per frame, given the key light (section 4.4: only the
// key light is constrained).
void fitPathAccessories(const SceneData& data, const AnimationSettings& s, const fs::path& cache_dir,
                        const ReportFn& report, AnimationRunStats& st, LightPath& path) {
  const fs::path acc_dir = cache_dir.empty() ? fs::path() : cache_dir / "accessories";
  if (!acc_dir.empty()) fs::create_directories(acc_dir);
  const int count = static_cast<int>(path.frames.size());
  report("accessories", 0, count, 0);
  for (int k = 0; k < count; ++k) {
    LightPathFrame& f = path.frames[k];
    const Light key{f.key, 1.0, LightRole::Key};
    const std::string key_text = accessoryKey(data, s, key);
    const fs::path file = acc_dir.empty() ? fs::path() : acc_dir / (frameName(f.frame) + ".json");
    std::optional<AccessoryResult> result = cachedAccessories(file, key_text, f.camera);
    if (result) {
      ++st.accessories_reused;
    } else {
      result = fitAccessoryLights(data, f.camera, key, s);
      ++st.accessories_computed;
      if (!file.empty()) {
        nlohmann::json j = accessoryToJson(*result);
        j["key"] = key_text;
        j["camera"] = cameraToJson(f.camera);
        writeText(file, j.dump() + "\n");
      }
    }
    for (const auto& step : result->fills) f.fills.push_back(planned(step));
    for (const auto& step : result->details) f.details.push_back(planned(step));
    report("accessories", k + 1, count, st.accessories_reused);
  }
}

}  // namespace

LightPath planAnimation(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                        const fs::path& cache_dir, const AnimationProgress& progress, SearchVolume* volume_out,
                        AnimationRunStats* stats) {
  if (frames.empty()) throw std::invalid_argument("planAnimation: no frames");
  AnimationRunStats local_stats;
  AnimationRunStats& st = stats ? *stats : local_stats;
  const ReportFn report = [&](const char* stage, int done, int total, int reused) {
    if (progress.report) progress.report(stage, done, total, reused);
  };
  auto t0 = Clock::now();
  std::vector<bool> slice_exact;
  SearchVolume volume = searchVolumeOf(data, frames, s, cache_dir, report, st, slice_exact);
  st.slices_s = secondsSince(t0);
  LightPath path = keyPathOf(data, frames, s, volume, slice_exact, st);
  t0 = Clock::now();
  if (s.plan.accessories) fitPathAccessories(data, s, cache_dir, report, st, path);
  st.accessories_s = secondsSince(t0);
  if (volume_out) *volume_out = std::move(volume);
  return path;
}

void renderAnimationFrames(const SceneData& data, LightPath& path, const fs::path& out_dir, bool write_exr,
                           const AnimationProgress& progress, AnimationRunStats* stats) {
  AnimationRunStats local_stats;
  AnimationRunStats& st = stats ? *stats : local_stats;
  const auto t0 = Clock::now();
  const fs::path frame_dir = out_dir / "frames", stamp_dir = out_dir / "cache" / "frames";
  fs::create_directories(frame_dir);
  fs::create_directories(stamp_dir);
  const RayCastSettings& r = data.scene.render;
  const int count = static_cast<int>(path.frames.size());
  if (progress.report) progress.report("frames", 0, count, 0);
  for (int k = 0; k < count; ++k) {
    LightPathFrame& f = path.frames[k];
    const std::vector<Light> rig = frameRig(f);
    Fingerprint fp;
    fp.add(std::string("keylight-frame-v1")).add(data.fingerprint).add(r.width).add(r.height).add(r.background);
    fp.add(r.ambient).add(write_exr).add(cameraToJson(f.camera).dump());
    for (const Light& l : rig)
      fp.add(l.direction.lon).add(l.direction.lat).add(l.intensity).add(static_cast<int>(l.role));
    const std::string stamp = hex(fp.value());
    const fs::path png = frame_dir / (frameName(f.frame) + ".png");
    const fs::path exr = frame_dir / (frameName(f.frame) + ".exr");
    const fs::path stamp_file = stamp_dir / (frameName(f.frame) + ".stamp");
    f.image = (fs::path("frames") / png.filename()).string();

    std::string old_stamp;
    {
      std::ifstream in(stamp_file);
      std::getline(in, old_stamp);
    }
    if (old_stamp == stamp && fs::exists(png) && (!write_exr || fs::exists(exr))) {
      ++st.frames_reused;
    } else {
      removeQuietly(stamp_file);
      const RenderResult image = renderFrame(data.classified, data.extinction, f.camera, rig, r, data.scene.lighting);
      if (write_exr) writeExr(exr, image);
      writeImage8(png, image.width, image.height, 3, toSrgb8(image, r.background));
      writeText(stamp_file, stamp + "\n");
      ++st.frames_rendered;
    }
    if (progress.report) progress.report("frames", k + 1, count, st.frames_reused);
  }
  st.frames_s = secondsSince(t0);
}

}  // namespace keylight
