// The animation's stages (animation.h): the per-frame ones handed out through a
// WorkGroup, each item reading and writing the cache, so that the same code runs in one
// process, across MPI ranks, and as batch stages of a job queue, with the same output.

#include <keylight/camera_paths/json_file.h>
#include <keylight/dp/path_solver.h>
#include <keylight/planner/animation.h>
#include <keylight/render/atomic_file.h>
#include <keylight/render/image_io.h>
#include <keylight/render/renderer.h>

#include "animation/animation_cache.h"

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

namespace fs = std::filesystem;
using namespace animation_cache;
using Clock = std::chrono::steady_clock;
constexpr double kDeg = 180.0 / std::numbers::pi;

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The group's progress for one stage, reported on rank 0.
std::function<void(int, int)> stageProgress(const AnimationProgress& progress, const WorkGroup& group,
                                            const char* stage, int total) {
  if (!progress.report || group.rank() != 0) return {};
  return [&progress, stage, total](int done, int reused) { progress.report(stage, done, total, reused); };
}
void startStage(const AnimationProgress& progress, const WorkGroup& group, const char* stage, int total) {
  if (progress.report && group.rank() == 0) progress.report(stage, 0, total, 0);
}

// Sums a stage's counters over the group, so that every process holds the job's.
void sumCounts(WorkGroup& group, std::initializer_list<int*> counts) {
  if (group.size() == 1) return;
  std::vector<double> values;
  for (int* c : counts) values.push_back(*c);
  group.sum(values);
  std::size_t i = 0;
  for (int* c : counts) *c = static_cast<int>(values[i++]);
}

// Runs a shared stage: work(item) timed into busy_s.
void shareTimed(WorkGroup& group, int count, const std::function<bool(int)>& work,
                const std::function<void(int, int)>& progress, double& busy_s) {
  group.share(
      count,
      [&](int item) {
        const auto t0 = Clock::now();
        const bool reused = work(item);
        busy_s += secondsSince(t0);
        return reused;
      },
      progress);
}

// "3, 7-9, 12": frame numbers as ranges, for messages.
std::string frameList(const std::vector<int>& frames) {
  std::string out;
  for (std::size_t i = 0; i < frames.size();) {
    std::size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (!out.empty()) out += ", ";
    out += std::to_string(frames[i]);
    if (j > i) out += "-" + std::to_string(frames[j]);
    i = j + 1;
  }
  return out;
}

SearchVolume emptySearchVolume(const std::vector<AnimationFrame>& frames, const AnimationSettings& s) {
  SearchVolume volume;
  volume.grid = keyLightGrid(s.plan.key_n);
  volume.first_frame = frames.front().frame;
  volume.frame_count = static_cast<int>(frames.size());
  volume.value.resize(static_cast<std::size_t>(volume.frame_count) * volume.grid.size());
  return volume;
}

void putSlice(SearchVolume& volume, int k, const std::vector<float>& values) {
  std::copy(values.begin(), values.end(), volume.value.begin() + static_cast<std::ptrdiff_t>(k) * volume.grid.size());
}

// The slices between two keyframes, interpolated linearly by frame: the eye-frame
// landscape changes with the camera's rotation, so a slowly turning camera needs few.
void interpolateBetweenKeyframes(SearchVolume& volume, const std::vector<int>& keyframes, AnimationRunStats& st,
                                 std::vector<bool>& slice_exact) {
  const int n = volume.grid.size();
  slice_exact.assign(volume.frame_count, false);
  for (int k : keyframes) slice_exact[k] = true;
  for (std::size_t q = 0; q + 1 < keyframes.size(); ++q) {
    const int a = keyframes[q], b = keyframes[q + 1];
    const float* va = volume.slice(a);
    const float* vb = volume.slice(b);
    for (int k = a + 1; k < b; ++k) {
      const float t = static_cast<float>(k - a) / static_cast<float>(b - a);
      float* out = volume.value.data() + static_cast<std::ptrdiff_t>(k) * n;
      for (int i = 0; i < n; ++i) out[i] = (1.0f - t) * va[i] + t * vb[i];
      ++st.slices_interpolated;
    }
  }
}

// Stage 1 over the keyframes in range: each item's slice found in the cache or computed
// and stored there; with volume given, also copied into it (have[k] set).
void sliceStage(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                const fs::path& cache_dir, WorkGroup& group, FrameRange range, const AnimationProgress& progress,
                AnimationRunStats& st, SearchVolume* volume, std::vector<bool>* have) {
  if (cache_dir.empty() && group.size() > 1)
    throw std::invalid_argument("a group of several processes shares its slices through a cache folder");
  const fs::path slice_dir = cache_dir.empty() ? fs::path() : cache_dir / "slices";
  if (!slice_dir.empty()) fs::create_directories(slice_dir);
  const std::string slice_key = sliceKey(data, s);
  const std::size_t nodes = static_cast<std::size_t>(keyLightGrid(s.plan.key_n).size());
  std::vector<int> items;
  for (int k : sliceKeyframes(frames, s.slice_spacing_deg / kDeg))
    if (range.contains(frames[k].frame)) items.push_back(k);
  const int count = static_cast<int>(items.size());
  startStage(progress, group, "slices", count);
  int computed = 0, reused = 0;
  shareTimed(
      group, count,
      [&](int item) {
        const int k = items[item];
        std::optional<std::vector<float>> values;
        if (!slice_dir.empty())
          values = loadCachedSlice(slice_dir, frames[k].frame, slice_key, frames[k].camera, nodes);
        const bool found = values.has_value();
        if (!found) {
          values = keyLightLandscape(data, frames[k].camera, s);
          if (!slice_dir.empty()) storeCachedSlice(slice_dir, frames[k].frame, slice_key, frames[k].camera, *values);
        }
        ++(found ? reused : computed);
        if (volume) {
          putSlice(*volume, k, *values);
          (*have)[k] = true;
        }
        return found;
      },
      stageProgress(progress, group, "slices", count), st.busy_s);
  sumCounts(group, {&computed, &reused});
  st.slices_computed += computed;
  st.slices_reused += reused;
}

// Stage 2-3 of planAnimation on rank 0: the search volume completed from the cache (the
// slices the other processes computed) and interpolated.
void completeFromCache(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                       const fs::path& cache_dir, SearchVolume& volume, const std::vector<bool>& have,
                       const std::vector<int>& keyframes) {
  const std::string slice_key = sliceKey(data, s);
  std::vector<int> missing;
  for (int k : keyframes) {
    if (have[k]) continue;
    const auto values =
        loadCachedSlice(cache_dir / "slices", frames[k].frame, slice_key, frames[k].camera, volume.grid.size());
    if (values)
      putSlice(volume, k, *values);
    else
      missing.push_back(frames[k].frame);
  }
  if (!missing.empty()) throw MissingKeySlices(cache_dir, missing);
}

// Job identity for the key path: everything that decides the keys.
std::string jobKey(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s) {
  Fingerprint f;
  f.add(std::string("keylight-key-path-v1")).add(sliceKey(data, s));
  f.add(s.fps).add(static_cast<int>(s.continuity)).add(static_cast<int>(s.bound_frame)).add(s.relax_infeasible);
  f.add(s.max_speed_deg_s.has_value()).add(s.max_speed_deg_s.value_or(0.0));
  f.add(s.max_accel_deg_s2.has_value()).add(s.max_accel_deg_s2.value_or(0.0)).add(s.slice_spacing_deg);
  f.add(frames.size());
  for (const AnimationFrame& a : frames) f.add(a.frame).add(a.time_s).add(cameraToJson(a.camera).dump());
  return hex(f.value());
}

// One frame's image stamp: everything its pixels depend on.
std::string frameStamp(const SceneData& data, const LightPathFrame& f, const std::vector<Light>& rig, bool write_exr) {
  const RayCastSettings& r = data.scene.render;
  Fingerprint fp;
  fp.add(std::string("keylight-frame-v1")).add(data.fingerprint).add(r.width).add(r.height).add(r.background);
  fp.add(r.ambient).add(write_exr).add(cameraToJson(f.camera).dump());
  for (const Light& l : rig)
    fp.add(l.direction.lon).add(l.direction.lat).add(l.intensity).add(static_cast<int>(l.role));
  return hex(fp.value());
}

}  // namespace

MissingKeySlices::MissingKeySlices(const fs::path& cache_dir, std::vector<int> missing)
    : std::runtime_error((cache_dir / "slices").string() + ": no key-light slice of this job for frame" +
                         (missing.size() == 1 ? " " : "s ") + frameList(missing)),
      frames(std::move(missing)) {}

void computeKeySlices(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                      const fs::path& cache_dir, WorkGroup& group, FrameRange range, const AnimationProgress& progress,
                      AnimationRunStats* stats) {
  if (frames.empty()) throw std::invalid_argument("computeKeySlices: no frames");
  AnimationRunStats local;
  AnimationRunStats& st = stats ? *stats : local;
  const auto t0 = Clock::now();
  sliceStage(data, frames, s, cache_dir, group, range, progress, st, nullptr, nullptr);
  st.slices_s = secondsSince(t0);
}

SearchVolume searchVolumeFromCache(const SceneData& data, const std::vector<AnimationFrame>& frames,
                                   const AnimationSettings& s, const fs::path& cache_dir,
                                   std::vector<bool>& slice_exact, AnimationRunStats* stats) {
  if (frames.empty()) throw std::invalid_argument("searchVolumeFromCache: no frames");
  AnimationRunStats local;
  AnimationRunStats& st = stats ? *stats : local;
  SearchVolume volume = emptySearchVolume(frames, s);
  const std::vector<int> keyframes = sliceKeyframes(frames, s.slice_spacing_deg / kDeg);
  completeFromCache(data, frames, s, cache_dir, volume, std::vector<bool>(frames.size(), false), keyframes);
  st.slices_reused += static_cast<int>(keyframes.size());
  interpolateBetweenKeyframes(volume, keyframes, st, slice_exact);
  return volume;
}

LightPath solveKeyLightPath(const SceneData& data, const std::vector<AnimationFrame>& frames,
                            const AnimationSettings& s, const SearchVolume& volume,
                            const std::vector<bool>& slice_exact, AnimationRunStats* stats) {
  const int count = static_cast<int>(frames.size());
  const SphericalGrid& grid = volume.grid;
  const auto t0 = Clock::now();
  const PathProblem problem = keyPathProblem(volume, frames, s.bound_frame);
  const ChosenBounds bounds = chooseBounds(problem, frames, grid, s);
  const PathSolution solution = solvePath(problem, PathBounds{bounds.max_step_rad, bounds.max_turn_rad});
  if (stats) stats->dp_s = secondsSince(t0);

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

std::string keyPathText(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                        const LightPath& path) {
  nlohmann::json keys = nlohmann::json::array();
  // Radians exactly (JSON numbers round-trip doubles); the world vector follows from them.
  for (const LightPathFrame& f : path.frames)
    keys.push_back({{"frame", f.frame}, {"lon_rad", f.key.lon}, {"lat_rad", f.key.lat}});
  return nlohmann::json{{"format", "keylight-key-path"}, {"job", jobKey(data, frames, s)}, {"keys", keys}}.dump() +
         "\n";
}

LightPath keyPathFromText(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                          const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw std::runtime_error(source + ": not a key path (does not parse)");
  }
  if (!j.is_object() || j.value("format", std::string()) != "keylight-key-path" || !j.contains("keys") ||
      !j["keys"].is_array())
    throw std::runtime_error(source + ": not a key path");
  if (j.value("job", std::string()) != jobKey(data, frames, s))
    throw std::runtime_error(source +
                             ": planned for another scene, camera path, frame range or setting than this run's");
  const nlohmann::json& keys = j["keys"];
  if (keys.size() != frames.size()) throw std::runtime_error(source + ": its frames are not this run's");
  LightPath path;
  path.scene = data.scene_file.string();
  path.fps = s.fps;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    LightPathFrame f;
    f.frame = frames[k].frame;
    f.time_s = frames[k].time_s;
    f.camera = frames[k].camera;
    try {
      if (keys[k].at("frame").get<int>() != f.frame) throw std::runtime_error("");
      f.key = {keys[k].at("lon_rad").get<double>(), keys[k].at("lat_rad").get<double>()};
    } catch (const std::exception&) {
      throw std::runtime_error(source + ": key " + std::to_string(k) + " is not frame " + std::to_string(f.frame) +
                               "'s");
    }
    f.key_world = worldFromEye(eyeFrame(f.camera), eyeVectorFromLonLat(f.key));
    path.frames.push_back(std::move(f));
  }
  return path;
}

void fitPathAccessories(const SceneData& data, const AnimationSettings& s, const fs::path& cache_dir, WorkGroup& group,
                        FrameRange range, LightPath& path, const AnimationProgress& progress,
                        AnimationRunStats* stats) {
  AnimationRunStats local;
  AnimationRunStats& st = stats ? *stats : local;
  if (cache_dir.empty() && group.size() > 1)
    throw std::invalid_argument("a group of several processes shares its accessory fits through a cache folder");
  const fs::path acc_dir = cache_dir.empty() ? fs::path() : cache_dir / "accessories";
  if (!acc_dir.empty()) fs::create_directories(acc_dir);
  const auto fileOf = [&](int frame) { return acc_dir.empty() ? fs::path() : acc_dir / (frameName(frame) + ".json"); };
  std::vector<int> items;
  for (int k = 0; k < static_cast<int>(path.frames.size()); ++k)
    if (range.contains(path.frames[k].frame)) items.push_back(k);
  const int count = static_cast<int>(items.size());
  const auto setLights = [&](LightPathFrame& f, const AccessoryResult& result) {
    f.fills.clear();
    f.details.clear();
    for (const auto& step : result.fills) f.fills.push_back(planned(step));
    for (const auto& step : result.details) f.details.push_back(planned(step));
  };
  std::vector<bool> fitted_here(path.frames.size(), false);
  int computed = 0, reused = 0;
  startStage(progress, group, "accessories", count);
  shareTimed(
      group, count,
      [&](int item) {
        const int k = items[item];
        LightPathFrame& f = path.frames[k];
        const Light key{f.key, 1.0, LightRole::Key};
        const std::string key_text = accessoryKey(data, s, key);
        std::optional<AccessoryResult> result = loadCachedAccessories(fileOf(f.frame), key_text, f.camera);
        const bool found = result.has_value();
        if (!found) {
          result = fitAccessoryLights(data, f.camera, key, s);
          if (!acc_dir.empty()) storeCachedAccessories(fileOf(f.frame), key_text, f.camera, *result);
        }
        ++(found ? reused : computed);
        setLights(f, *result);
        fitted_here[k] = true;
        return found;
      },
      stageProgress(progress, group, "accessories", count), st.busy_s);
  sumCounts(group, {&computed, &reused});
  st.accessories_computed += computed;
  st.accessories_reused += reused;
  // The fits the other processes made, from the cache they wrote.
  for (int k : items) {
    if (fitted_here[k]) continue;
    LightPathFrame& f = path.frames[k];
    const auto result =
        loadCachedAccessories(fileOf(f.frame), accessoryKey(data, s, Light{f.key, 1.0, LightRole::Key}), f.camera);
    if (!result)
      throw std::runtime_error(fileOf(f.frame).string() + ": the accessory fit of frame " + std::to_string(f.frame) +
                               " is missing after its stage");
    setLights(f, *result);
  }
}

LightPath planAnimation(const SceneData& data, const std::vector<AnimationFrame>& frames, const AnimationSettings& s,
                        const fs::path& cache_dir, const AnimationProgress& progress, SearchVolume* volume_out,
                        AnimationRunStats* stats, WorkGroup* group_in) {
  if (frames.empty()) throw std::invalid_argument("planAnimation: no frames");
  SingleProcess alone;
  WorkGroup& group = group_in ? *group_in : alone;
  AnimationRunStats local_stats;
  AnimationRunStats& st = stats ? *stats : local_stats;
  auto t0 = Clock::now();
  const bool root = group.rank() == 0;
  SearchVolume volume;
  std::vector<bool> have, slice_exact;
  if (root) {
    volume = emptySearchVolume(frames, s);
    have.assign(frames.size(), false);
  }
  sliceStage(data, frames, s, cache_dir, group, FrameRange{}, progress, st, root ? &volume : nullptr,
             root ? &have : nullptr);
  LightPath path;
  std::string key_text;
  if (root) {
    const std::vector<int> keyframes = sliceKeyframes(frames, s.slice_spacing_deg / kDeg);
    completeFromCache(data, frames, s, cache_dir, volume, have, keyframes);
    interpolateBetweenKeyframes(volume, keyframes, st, slice_exact);
    st.slices_s = secondsSince(t0);
    path = solveKeyLightPath(data, frames, s, volume, slice_exact, &st);
    if (group.size() > 1) key_text = keyPathText(data, frames, s, path);
  }
  if (group.size() > 1) {
    // An infeasible bound fails on rank 0 before this point; the job then aborts.
    group.broadcast(key_text);
    if (!root) path = keyPathFromText(data, frames, s, key_text, "rank 0's key path");
  }
  if (!root) st.slices_s = secondsSince(t0);
  t0 = Clock::now();
  if (s.plan.accessories) fitPathAccessories(data, s, cache_dir, group, FrameRange{}, path, progress, &st);
  st.accessories_s = secondsSince(t0);
  if (volume_out && root) *volume_out = std::move(volume);
  return path;
}

void renderAnimationFrames(const SceneData& data, LightPath& path, const fs::path& out_dir, bool write_exr,
                           const AnimationProgress& progress, AnimationRunStats* stats, WorkGroup* group_in,
                           FrameRange range) {
  SingleProcess alone;
  WorkGroup& group = group_in ? *group_in : alone;
  AnimationRunStats local_stats;
  AnimationRunStats& st = stats ? *stats : local_stats;
  const auto t0 = Clock::now();
  const fs::path frame_dir = out_dir / "frames", stamp_dir = out_dir / "cache" / "frames";
  fs::create_directories(frame_dir);
  fs::create_directories(stamp_dir);
  const RayCastSettings& r = data.scene.render;
  std::vector<int> items;
  for (int k = 0; k < static_cast<int>(path.frames.size()); ++k) {
    path.frames[k].image = (fs::path("frames") / (frameName(path.frames[k].frame) + ".png")).string();
    if (range.contains(path.frames[k].frame)) items.push_back(k);
  }
  const int count = static_cast<int>(items.size());
  int rendered = 0, reused = 0;
  startStage(progress, group, "frames", count);
  shareTimed(
      group, count,
      [&](int item) {
        LightPathFrame& f = path.frames[items[item]];
        const std::vector<Light> rig = frameRig(f);
        const std::string stamp = frameStamp(data, f, rig, write_exr);
        const fs::path png = frame_dir / (frameName(f.frame) + ".png");
        const fs::path exr = frame_dir / (frameName(f.frame) + ".exr");
        const fs::path stamp_file = stamp_dir / (frameName(f.frame) + ".stamp");
        std::string old_stamp;
        {
          std::ifstream in(stamp_file);
          std::getline(in, old_stamp);
        }
        if (old_stamp == stamp && fs::exists(png) && (!write_exr || fs::exists(exr))) {
          ++reused;
          return true;
        }
        removeQuietly(stamp_file);
        const RenderResult image = renderFrame(data.classified, data.extinction, f.camera, rig, r, data.scene.lighting);
        if (write_exr) writeExr(exr, image);
        writeImage8(png, image.width, image.height, 3, toSrgb8(image, r.background));
        writeTextFileAtomically(stamp_file, stamp + "\n");
        ++rendered;
        return false;
      },
      stageProgress(progress, group, "frames", count), st.busy_s);
  sumCounts(group, {&rendered, &reused});
  st.frames_rendered += rendered;
  st.frames_reused += reused;
  st.frames_s = secondsSince(t0);
}

}  // namespace keylight
