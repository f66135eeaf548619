#pragma once
// The animation light-path planner (paper section 4.4; docs/objectives.md, "Key-light path bounds";
// docs/animation.md). Its stages, each a function of the previous one's output:
//
//   camera path --animationFrames--> per-frame cameras
//     --keyLightSlice (per frame, cached)--> SearchVolume (frames x lat x lon)
//     --keyPathProblem + chooseBounds--> dp::solvePath --> grid path
//     --smoothKeyPath--> C1/C2 key-light curve
//     --fitAccessoryLights (per frame, cached)--> LightPath
//     --renderAnimationFrames (cached)--> frames/NNNN.png
//
// planAnimation runs the planning stages with an on-disk cache so that a killed run
// started again, or a re-run with other smoothness settings, reuses finished work and
// produces the same output. The per-frame stages (slices, accessory lights, frames) hand
// their frames out through a WorkGroup (work_group.h), so one job runs in one process,
// across the ranks of an MPI job, or as separate batch stages over the shared cache
// folder (computeKeySlices, solveKeyLightPath with keyPathText, fitPathAccessories and
// renderAnimationFrames over a FrameRange), always with the same output.

#include <keylight/camera_paths/camera_path.h>
#include <keylight/dp/path_problem.h>
#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/light_path.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_plan.h>
#include <keylight/planner/work_group.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/memory_budget.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace keylight {

enum class Continuity { C1, C2 };
// Where the speed and acceleration bounds apply: to the light's world direction (a light
// still in the world keeps its shadows still on the object while the camera moves; the
// default) or to its eye-frame direction (still on screen).
enum class BoundFrame { World, Eye };

struct AnimationSettings {
  double fps = 30.0;
  int first_frame = 0;
  int last_frame = -1;  // inclusive; -1 = the path's last frame
  Continuity continuity = Continuity::C1;
  BoundFrame bound_frame = BoundFrame::World;
  std::optional<double> max_speed_deg_s;   // absent: defaultSpeedBound
  std::optional<double> max_accel_deg_s2;  // C2 only; absent: defaultTurnBound
  // An infeasible user speed bound fails with the slowest feasible one named, unless
  // this asks to raise it to that value.
  bool relax_infeasible = false;
  // Each frame's view is planned as `keylight plan` plans it (view_plan.h): the same
  // settings give the same key slice and, where the path is free, the same key. The
  // accessory lights (plan.accessories) are fitted to the path's key.
  PlanSettings plan = PlanSettings::defaults();
  // Model no more than the animation needs (docs/animation.md "Slice spacing"):
  // > 0: exact key-light slices only at keyframes no more than this far apart in camera
  // rotation (degrees), the slices between interpolated linearly by frame; 0: every frame.
  double slice_spacing_deg = 0.0;
};

// What every frame shares: the scene, its volume classified and the extinction grid the
// light volumes are swept through (what the frames are rendered from), the planner's level
// of the volume (plannerVolumeLevel; built once, used by every frame's view) with the
// planner's extinction grids (built from the level once per resolution), and a
// fingerprint of everything that changes an objective slice apart from the camera and the
// plan settings (voxels, level, transfer function, sampling, lighting).
struct SceneData {
  Scene scene;
  std::filesystem::path scene_file;
  Volume volume;
  ClassifiedVolume classified;  // empty when no frame is rendered and the planner reads a level
  ExtinctionGrid extinction;
  // Absent when the level is the volume itself.
  std::optional<ClassifiedVolume> planner_level;
  std::shared_ptr<PlannerScene::GridCache> planner_grids = PlannerScene::makeGridCache();
  std::uint64_t fingerprint = 0;

  const ClassifiedVolume& plannerVolume() const { return planner_level ? *planner_level : classified; }
  // The planner's inputs; valid while this SceneData lives where it is.
  PlannerScene planner() const;
  // Frees the planner's level and grids once every frame is planned: the frames are
  // rendered from the volume itself, so an animation's peak memory is then the larger of
  // its planning's and its frames', not their sum. planner() is not to be used after.
  void releasePlanner() {
    planner_level.reset();
    planner_grids = PlannerScene::makeGridCache();
  }
};
// view_size: the planner's view (PlanSettings::view_size), which sets its level.
// render_frames: false when no frame will be rendered, so that the volume itself is
// classified only if the planner uses it. options: as loadScene takes them (a ParaView
// state's overrides and frame rate). Checks the memory it will need first.
SceneData loadSceneData(const std::filesystem::path& scene_file, int view_size = 128, bool render_frames = true,
                        const SceneLoadOptions& options = {});

struct AnimationFrame {
  int frame = 0;  // frame number in the whole path
  double time_s = 0.0;
  Camera camera;
};
// Frames first..last (inclusive, last = -1 for the end) of path sampled at fps. Throws
// std::invalid_argument for a bad fps or a range outside the path.
std::vector<AnimationFrame> animationFrames(const CameraPath& path, double fps, int first_frame, int last_frame);

// The key-light landscape of one camera, as the search volume stacks it: planView's key
// slice with its accurate check folded in (checkedLandscape), so that its maximum is the
// key `keylight plan` gives the same camera.
std::vector<float> keyLightLandscape(const SceneData& data, const Camera& camera, const AnimationSettings& settings);

// The DP input: per frame the slice's values and the nodes' directions, in the world
// (each frame's eye-frame grid turned by its camera) or in the eye frame.
PathProblem keyPathProblem(const SearchVolume& volume, const std::vector<AnimationFrame>& frames, BoundFrame frame);

// Largest rotation of the eye frame between adjacent frames (radians): the step of a
// light held still in the eye frame, seen in the world.
double cameraPeakStep(const std::vector<AnimationFrame>& frames);

// The rotation angle (radians) that takes camera a's eye frame to camera b's.
double eyeRotationAngle(const Camera& a, const Camera& b);

// Indices into frames of the frames whose key-light slice is computed exactly when the
// slices of the others are interpolated: the first and the last frame, and every frame
// after which the next one would turn the camera more than spacing_rad from the last
// keyframe (greedy, so adjacent keyframes are never more than spacing_rad apart, or one
// frame apart where a single frame turns further). spacing_rad <= 0: every frame.
std::vector<int> sliceKeyframes(const std::vector<AnimationFrame>& frames, double spacing_rad);

// A user speed bound below the slowest feasible one (the message says both, in deg/s).
struct InfeasibleSpeedBound : std::runtime_error {
  InfeasibleSpeedBound(double speed_deg_s, double slowest_feasible_deg_s, double camera_speed_deg_s, BoundFrame frame);
  double speed_deg_s, slowest_feasible_deg_s, camera_speed_deg_s;
  BoundFrame bound_frame;
};

struct ChosenBounds {
  double max_step_rad = 0.0;
  std::optional<double> max_turn_rad;
  std::string source;  // "user", "default" or "relaxed"
  double slowest_feasible_step_rad = 0.0;
};
// The bounds for solvePath from the settings (deg/s and deg/s^2, divided by fps and
// fps^2 into per-frame angles), or the defaults of docs/animation.md when unset: per
// frame, a step of sqrt(2) grid steps (any of the 8 grid neighbours) plus, in the world
// frame, the camera's peak step (so a light held still in the eye frame is always
// allowed: the defaults are always feasible), and a turn of one grid step. Throws
// InfeasibleSpeedBound when a user bound is infeasible and relax_infeasible is off.
ChosenBounds chooseBounds(const PathProblem& problem, const std::vector<AnimationFrame>& frames,
                          const SphericalGrid& grid, const AnimationSettings& settings);

// The grid path smoothed into a curve with the continuity asked for: the directions are
// the control points of a uniform B-spline (quadratic for C1, cubic for C2) evaluated at
// the frames and put back on the sphere. A path along one great circle at constant
// speed is kept exactly; steps never grow by more than the renormalisation (docs).
std::vector<glm::dvec3> smoothKeyPath(const std::vector<glm::dvec3>& directions, Continuity continuity);

// Fill and detail lights for one frame given its key light (sections 4.2, 4.3).
AccessoryResult fitAccessoryLights(const SceneData& data, const Camera& camera, const Light& key,
                                   const AnimationSettings& settings);

struct AnimationProgress {
  // stage: "slices", "accessories" or "frames"; done and reused count the whole group's
  // items. Called on rank 0 only, from one thread at a time.
  std::function<void(const std::string& stage, int done, int total, int reused)> report;
};

// The counts are the whole group's; the times are this process's walls of each stage
// (on rank 0, the stage's wall for the group), and busy_s its time inside the shared
// stages' items (its share of the work; the rest of a stage's wall it waited).
struct AnimationRunStats {
  int slices_computed = 0, slices_reused = 0, slices_interpolated = 0;
  int accessories_computed = 0, accessories_reused = 0;
  int frames_rendered = 0, frames_reused = 0;
  double slices_s = 0.0, dp_s = 0.0, accessories_s = 0.0, frames_s = 0.0;
  double busy_s = 0.0;
};

// The frames (animation frame numbers, inclusive; last -1: to the end) one batch stage
// works on, out of the job's frames.
struct FrameRange {
  int first = 0;
  int last = -1;
  bool contains(int frame) const { return frame >= first && (last < 0 || frame <= last); }
};

// The planning stages. cache_dir (may be empty: no cache, one process only) keeps
// per-frame slices and accessory fits keyed by the scene fingerprint, the camera and the
// settings. group (default: this process alone) shares the frames of the slice and
// accessory stages among its processes; rank 0 solves the path and sends its keys to the
// others. On rank 0 the result is the whole light path; on the others it has each frame's
// camera, key light and accessory lights (what rendering needs). The search volume is
// returned in *volume_out when given, on rank 0.
LightPath planAnimation(const SceneData& data, const std::vector<AnimationFrame>& frames,
                        const AnimationSettings& settings, const std::filesystem::path& cache_dir,
                        const AnimationProgress& progress = {}, SearchVolume* volume_out = nullptr,
                        AnimationRunStats* stats = nullptr, WorkGroup* group = nullptr);

// The batch stages, which a job queue runs as separate processes over one cache folder
// (`keylight animate --stage ...`, docs/animation.md "Distributed runs"); each can also
// be shared by a group.
//
// Stage 1: the exact key-light slices of the keyframes (sliceKeyframes) among the frames
// in range, computed into cache_dir/slices or found there.
void computeKeySlices(const SceneData& data, const std::vector<AnimationFrame>& frames,
                      const AnimationSettings& settings, const std::filesystem::path& cache_dir, WorkGroup& group,
                      FrameRange range, const AnimationProgress& progress = {}, AnimationRunStats* stats = nullptr);

// The search volume from cache_dir/slices alone, the non-keyframes interpolated; sets
// slice_exact per frame. Throws MissingKeySlices when a keyframe's slice is not there.
struct MissingKeySlices : std::runtime_error {
  MissingKeySlices(const std::filesystem::path& cache_dir, std::vector<int> frames);
  std::vector<int> frames;  // the keyframes (frame numbers) without a slice
};
SearchVolume searchVolumeFromCache(const SceneData& data, const std::vector<AnimationFrame>& frames,
                                   const AnimationSettings& settings, const std::filesystem::path& cache_dir,
                                   std::vector<bool>& slice_exact, AnimationRunStats* stats = nullptr);

// Stages 2 and 3: the key-light path by dynamic programming over the search volume,
// smoothed; every frame's key, its value and the per-frame optimum (no accessory lights).
LightPath solveKeyLightPath(const SceneData& data, const std::vector<AnimationFrame>& frames,
                            const AnimationSettings& settings, const SearchVolume& volume,
                            const std::vector<bool>& slice_exact, AnimationRunStats* stats = nullptr);

// A path's key lights as text, exactly (the file cache_dir/key_path.json, and what rank 0
// sends the others), tagged with the job it belongs to: the scene, the plan, the path
// settings and every frame's camera.
std::string keyPathText(const SceneData& data, const std::vector<AnimationFrame>& frames,
                        const AnimationSettings& settings, const LightPath& path);
// The light path keyPathText describes (each frame's camera and key light). Throws
// std::runtime_error "SOURCE: ..." for text that does not parse or belongs to another job.
LightPath keyPathFromText(const SceneData& data, const std::vector<AnimationFrame>& frames,
                          const AnimationSettings& settings, const std::string& text, const std::string& source);

// Stage 4: fill and detail lights for the frames of path in range, given each frame's
// key light (section 4.4: only the key light is constrained), fitted or found in
// cache_dir/accessories. In a group of several processes every frame in range ends with
// its fit on every process (read back from the cache).
void fitPathAccessories(const SceneData& data, const AnimationSettings& settings,
                        const std::filesystem::path& cache_dir, WorkGroup& group, FrameRange range, LightPath& path,
                        const AnimationProgress& progress = {}, AnimationRunStats* stats = nullptr);

// Stage 5: renders the frames of path in range to out_dir/frames/NNNN.png (and .exr when
// asked), each written atomically; a frame whose image exists with a stamp matching its
// camera, rig and render settings is kept. Sets LightPathFrame::image of every frame.
void renderAnimationFrames(const SceneData& data, LightPath& path, const std::filesystem::path& out_dir, bool write_exr,
                           const AnimationProgress& progress = {}, AnimationRunStats* stats = nullptr,
                           WorkGroup* group = nullptr, FrameRange range = {});

// The lights of one frame of a path as a rig (key, fills, details).
std::vector<Light> frameRig(const LightPathFrame& frame);

}  // namespace keylight
