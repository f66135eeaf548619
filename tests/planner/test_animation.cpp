// The animation planner's stages (planner/animation.h): frames, bounds and their
// feasibility, the B-spline smoothing, and the whole plan on a small analytic scene with
// its cache (a re-run reuses every slice and gives the same path).

#include <keylight/dp/path_solver.h>
#include <keylight/planner/animation.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <thread>

#include "analytic_scenes.h"
#include "ball_scene.h"
#include "cli_run.h"
#include "test_data.h"
#include "thread_group.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = 180.0 / kPi;

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) { return stepAngle(a, b); }

CameraPath orbitPath(double sweep_deg, double duration_s, double elevation_deg = 20.0) {
  OrbitSpec spec;
  spec.focal_point = glm::dvec3(15.5, 15.5, 12.0);
  spec.distance = 90.0;
  spec.elevation_deg = elevation_deg;
  spec.azimuth_sweep_deg = sweep_deg;
  spec.duration_s = duration_s;
  return CameraPath::orbit(spec);
}

// Points at constant speed along one great circle.
std::vector<glm::dvec3> greatCircle(int n, double step_rad) {
  const glm::dvec3 a = glm::normalize(glm::dvec3(1, 2, 0.5)), b0 = glm::dvec3(0, 0.2, 1);
  const glm::dvec3 b = glm::normalize(b0 - glm::dot(b0, a) * a);
  std::vector<glm::dvec3> p;
  for (int k = 0; k < n; ++k) p.push_back(std::cos(k * step_rad) * a + std::sin(k * step_rad) * b);
  return p;
}

TEST(Smoothing, KeepsAConstantSpeedGreatCircleAndItsEnds) {
  for (Continuity c : {Continuity::C1, Continuity::C2}) {
    const auto p = greatCircle(20, 0.03);
    const auto s = smoothKeyPath(p, c);
    ASSERT_EQ(s.size(), p.size());
    for (std::size_t k = 0; k < p.size(); ++k) EXPECT_LT(angleBetween(p[k], s[k]), 1e-12) << k;
  }
}

TEST(Smoothing, DampsGridJitterByTheSplineFactor) {
  // A still direction with alternating offsets of +-d across the path: the quadratic
  // spline (1, 6, 1)/8 leaves (6 - 2)/8 = 1/2 of the offset, the cubic (1, 4, 1)/6 1/3.
  const glm::dvec3 centre(0, 0, 1), side(1, 0, 0);
  const double d = 0.01;
  std::vector<glm::dvec3> p;
  for (int k = 0; k < 30; ++k) p.push_back(glm::normalize(centre + (k % 2 ? d : -d) * side));
  for (auto [c, factor] : {std::pair{Continuity::C1, 0.5}, std::pair{Continuity::C2, 1.0 / 3.0}}) {
    const auto s = smoothKeyPath(p, c);
    for (int k = 2; k < 28; ++k) EXPECT_NEAR(angleBetween(s[k], centre), factor * std::atan(d), 1e-6) << k;
  }
}

TEST(Smoothing, NeverLengthensAStepBeyondRenormalisation) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<glm::dvec3> p{glm::dvec3(0, 0, 1)};
  for (int k = 1; k < 200; ++k) {
    const glm::dvec3 r(n(rng), n(rng), n(rng));
    p.push_back(glm::normalize(p.back() + 0.02 * r));
  }
  double max_in = 0.0, max_out = 0.0;
  for (std::size_t k = 1; k < p.size(); ++k) max_in = std::max(max_in, angleBetween(p[k - 1], p[k]));
  for (Continuity c : {Continuity::C1, Continuity::C2}) {
    const auto s = smoothKeyPath(p, c);
    for (std::size_t k = 1; k < s.size(); ++k) max_out = std::max(max_out, angleBetween(s[k - 1], s[k]));
    EXPECT_LE(max_out, max_in * 1.001);
  }
}

TEST(AnimationFrames, RangeAndErrors) {
  const CameraPath path = orbitPath(360.0, 2.0);
  const auto all = animationFrames(path, 10.0, 0, -1);
  ASSERT_EQ(all.size(), 21u);  // k = 0 .. 20
  EXPECT_EQ(all.back().frame, 20);
  EXPECT_DOUBLE_EQ(all[5].time_s, 0.5);
  const auto some = animationFrames(path, 10.0, 4, 7);
  ASSERT_EQ(some.size(), 4u);
  EXPECT_EQ(some.front().frame, 4);
  EXPECT_EQ(some.front().camera.position, all[4].camera.position);
  EXPECT_THROW(animationFrames(path, 10.0, 0, 21), std::invalid_argument);
  EXPECT_THROW(animationFrames(path, 10.0, 5, 4), std::invalid_argument);
  EXPECT_THROW(animationFrames(path, 0.0, 0, -1), std::invalid_argument);
}

TEST(AnimationBounds, CameraPeakStepOfAnOrbitIsItsAzimuthStep) {
  // The eye frame of an orbit turns about the orbit axis by the azimuth step.
  for (double elevation : {0.0, 20.0, 60.0}) {
    const auto frames = animationFrames(orbitPath(360.0, 4.0, elevation), 10.0, 0, -1);
    EXPECT_NEAR(cameraPeakStep(frames) * kDeg, 9.0, 1e-6) << elevation;
  }
}

TEST(SliceKeyframes, SpacingBoundsTheCameraTurnBetweenKeyframes) {
  // An orbit at 9 deg per frame: spacing 20 deg keeps every other frame (18 deg apart),
  // spacing 5 deg (below one frame's turn) keeps every frame, 0 keeps every frame.
  const auto frames = animationFrames(orbitPath(360.0, 4.0), 10.0, 0, -1);  // 41 frames
  const int count = static_cast<int>(frames.size());
  EXPECT_EQ(static_cast<int>(sliceKeyframes(frames, 0.0).size()), count);
  EXPECT_EQ(static_cast<int>(sliceKeyframes(frames, 5.0 / kDeg).size()), count);
  for (double spacing_deg : {20.0, 30.0, 50.0}) {
    const std::vector<int> keys = sliceKeyframes(frames, spacing_deg / kDeg);
    ASSERT_GE(keys.size(), 2u);
    EXPECT_EQ(keys.front(), 0);
    EXPECT_EQ(keys.back(), count - 1);
    const int stride = static_cast<int>(spacing_deg / 9.0);
    for (std::size_t q = 1; q < keys.size(); ++q) {
      EXPECT_LE(eyeRotationAngle(frames[keys[q - 1]].camera, frames[keys[q]].camera), spacing_deg / kDeg + 1e-9);
      if (q + 1 < keys.size()) {
        EXPECT_EQ(keys[q] - keys[q - 1], stride) << spacing_deg;
      }  // greedy: as far as allowed
    }
  }
  // A camera that does not turn needs only its two ends.
  const auto still = animationFrames(orbitPath(0.0, 2.0), 10.0, 0, -1);
  EXPECT_EQ(sliceKeyframes(still, 1.0 / kDeg), (std::vector<int>{0, static_cast<int>(still.size()) - 1}));
}

// A search volume of random values over the key grid for the given frames.
SearchVolume randomVolume(const std::vector<AnimationFrame>& frames, int n, unsigned seed) {
  SearchVolume v;
  v.grid = keyLightGrid(n);
  v.frame_count = static_cast<int>(frames.size());
  v.first_frame = frames.front().frame;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  v.value.resize(static_cast<std::size_t>(v.frame_count) * v.grid.size());
  for (float& x : v.value) x = u(rng);
  return v;
}

TEST(AnimationBounds, DefaultsAreFeasibleAndUserBoundsAreChecked) {
  // A fast orbit (36 deg per frame): a world-frame light cannot stay put, so the slowest
  // feasible speed is large; the default must still solve.
  const auto frames = animationFrames(orbitPath(360.0, 1.0), 10.0, 0, -1);
  const SearchVolume volume = randomVolume(frames, 4, 3);
  for (BoundFrame bf : {BoundFrame::World, BoundFrame::Eye}) {
    AnimationSettings s;
    s.fps = 10.0;
    s.bound_frame = bf;
    const PathProblem problem = keyPathProblem(volume, frames, bf);
    const ChosenBounds b = chooseBounds(problem, frames, volume.grid, s);
    EXPECT_EQ(b.source, "default");
    EXPECT_GE(b.max_step_rad, b.slowest_feasible_step_rad);
    const PathSolution sol = solvePath(problem, PathBounds{b.max_step_rad, std::nullopt});
    for (double step : sol.step_rad) EXPECT_LE(step, b.max_step_rad);
    if (bf == BoundFrame::World) {
      EXPECT_GT(b.slowest_feasible_step_rad * kDeg, 5.0);  // the camera turns 36 deg a frame
      // A user bound below the slowest feasible one fails, naming it ...
      s.max_speed_deg_s = 0.5 * b.slowest_feasible_step_rad * kDeg * s.fps;
      try {
        chooseBounds(problem, frames, volume.grid, s);
        ADD_FAILURE() << "no error";
      } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("slowest feasible speed"), std::string::npos) << e.what();
      }
      // ... or is raised to it when asked, and then solves.
      s.relax_infeasible = true;
      const ChosenBounds r = chooseBounds(problem, frames, volume.grid, s);
      EXPECT_EQ(r.source, "relaxed");
      EXPECT_EQ(r.max_step_rad, r.slowest_feasible_step_rad);
      EXPECT_NO_THROW(solvePath(problem, PathBounds{r.max_step_rad, std::nullopt}));
    } else {
      EXPECT_EQ(b.slowest_feasible_step_rad, 0.0);  // the eye-frame grid repeats: standing still is allowed
    }
  }
}

TEST(AnimationBounds, WorldFrameNodesFollowTheCamera) {
  const auto frames = animationFrames(orbitPath(90.0, 1.0), 10.0, 0, -1);
  const SearchVolume volume = randomVolume(frames, 3, 1);
  const PathProblem world = keyPathProblem(volume, frames, BoundFrame::World);
  const PathProblem eye = keyPathProblem(volume, frames, BoundFrame::Eye);
  const int node = volume.grid.index(2, 2);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(eye.slices[k].direction[node], volume.grid.eyeVector(node));
    const glm::dvec3 w = worldFromEye(eyeFrame(frames[k].camera), volume.grid.eyeVector(node));
    EXPECT_LT(angleBetween(world.slices[k].direction[node], w), 1e-12);
    EXPECT_EQ(world.slices[k].value[node], volume.slice(static_cast<int>(k))[node]);
  }
}

// A 32^3 sphere over a plane written as a scene with an orbit.
class AnimationScene : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::scratchDir("animation-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    test::writeBallVolumeFiles(dir);
    std::ofstream(dir / "scene.json") << R"({"volume": "ball.nrrd", "transfer_function": "tf.json",
      "image": {"width": 48, "height": 48}, "light_volume": {"resolution": 32},
      "camera_path": {"type": "orbit", "FocalPoint": [15.5, 15.5, 10], "Distance": 90, "Elevation": 25,
                      "AzimuthSweep": 60, "Duration": 1}})";
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path dir;
};

TEST_F(AnimationScene, PlanHoldsTheBoundAndTheCacheReproducesIt) {
  const SceneData data = loadSceneData(dir / "scene.json");
  ASSERT_TRUE(data.scene.camera_path.has_value());
  AnimationSettings s;
  s.fps = 8.0;  // 9 frames, 7.5 deg of orbit per frame
  s.plan.key_n = 4;
  s.plan.accessory_n = 3;
  s.plan.view_size = 32;
  const auto frames = animationFrames(*data.scene.camera_path, s.fps, 0, -1);
  ASSERT_EQ(frames.size(), 9u);

  AnimationRunStats first;
  SearchVolume volume;
  const LightPath path = planAnimation(data, frames, s, dir / "cache", {}, &volume, &first);
  EXPECT_EQ(first.slices_computed, 9);
  EXPECT_EQ(first.slices_reused, 0);
  ASSERT_EQ(path.frames.size(), 9u);
  EXPECT_EQ(path.bound_source, "default");

  const double max_step = path.max_speed_deg_s / s.fps / kDeg;
  double total = 0.0, independent = 0.0;
  for (std::size_t k = 0; k < path.frames.size(); ++k) {
    const LightPathFrame& f = path.frames[k];
    const std::vector<float> slice(volume.slice(static_cast<int>(k)),
                                   volume.slice(static_cast<int>(k)) + volume.grid.size());
    EXPECT_EQ(f.key_value, slice[f.key_node]);
    EXPECT_EQ(f.optimum_node, argmax(slice).index);
    EXPECT_GE(f.optimum_value, f.key_value);
    total += f.key_value;
    independent += f.optimum_value;
    if (k > 0) {
      // The DP's grid nodes keep the bound in the world frame.
      const glm::dvec3 a = volume.grid.worldVector(path.frames[k - 1].key_node, eyeFrame(path.frames[k - 1].camera));
      const glm::dvec3 b = volume.grid.worldVector(f.key_node, eyeFrame(f.camera));
      EXPECT_LE(angleBetween(a, b), max_step + 1e-12) << k;
      EXPECT_LE(angleBetween(path.frames[k - 1].key_world, f.key_world), max_step * 1.001) << k;
    }
    // The key light's world vector and its eye-frame direction agree.
    EXPECT_LT(angleBetween(worldFromEye(eyeFrame(f.camera), eyeVectorFromLonLat(f.key)), f.key_world), 1e-9);
  }
  EXPECT_NEAR(path.total_value, total, 1e-9 * std::max(1.0, std::abs(total)));
  EXPECT_NEAR(path.independent_total_value, independent, 1e-6 * std::max(1.0, std::abs(independent)));
  EXPECT_LE(path.total_value, path.independent_total_value + 1e-9);

  // Run again: every slice and accessory fit comes from the cache, same path exactly.
  AnimationRunStats second;
  const LightPath again = planAnimation(data, frames, s, dir / "cache", {}, nullptr, &second);
  EXPECT_EQ(second.slices_computed, 0);
  EXPECT_EQ(second.slices_reused, 9);
  EXPECT_EQ(second.accessories_computed, 0);
  EXPECT_EQ(lightPathToJson(again).dump(), lightPathToJson(path).dump());

  // Other smoothness settings reuse the slices; a different key grid does not.
  s.continuity = Continuity::C2;
  AnimationRunStats third;
  const LightPath c2 = planAnimation(data, frames, s, dir / "cache", {}, nullptr, &third);
  EXPECT_EQ(third.slices_computed, 0);
  EXPECT_EQ(c2.continuity, "c2");
  EXPECT_GT(c2.max_accel_deg_s2, 0.0);
  s.plan.key_n = 3;
  AnimationRunStats fourth;
  planAnimation(data, frames, s, dir / "cache", {}, nullptr, &fourth);
  EXPECT_EQ(fourth.slices_computed, 9);
}

TEST_F(AnimationScene, SliceSpacingComputesKeyframesAndInterpolatesBetween) {
  const SceneData data = loadSceneData(dir / "scene.json");
  AnimationSettings s;
  s.fps = 8.0;  // 9 frames, 7.5 deg of orbit per frame
  s.plan.key_n = 3;
  s.plan.view_size = 24;
  s.plan.accessories = false;
  const auto frames = animationFrames(*data.scene.camera_path, s.fps, 0, -1);
  SearchVolume full;
  planAnimation(data, frames, s, {}, {}, &full);
  s.slice_spacing_deg = 16.0;  // keyframes 0, 2, 4, 6, 8
  SearchVolume spaced;
  AnimationRunStats stats;
  const LightPath path = planAnimation(data, frames, s, {}, {}, &spaced, &stats);
  EXPECT_EQ(stats.slices_computed, 5);
  EXPECT_EQ(stats.slices_interpolated, 4);
  EXPECT_EQ(path.slice_spacing_deg, 16.0);
  const int n = full.grid.size();
  for (int k = 0; k < 9; ++k) {
    EXPECT_EQ(path.frames[k].slice_exact, k % 2 == 0) << k;
    for (int i = 0; i < n; ++i) {
      const float expected = k % 2 == 0 ? full.slice(k)[i] : 0.5f * full.slice(k - 1)[i] + 0.5f * full.slice(k + 1)[i];
      ASSERT_FLOAT_EQ(spaced.slice(k)[i], expected) << k << " " << i;
    }
  }
  // The flag survives the light-path file.
  const LightPath back = lightPathFromJson(lightPathToJson(path), "test");
  for (int k = 0; k < 9; ++k) EXPECT_EQ(back.frames[k].slice_exact, path.frames[k].slice_exact);
  EXPECT_EQ(back.slice_spacing_deg, 16.0);
}

TEST_F(AnimationScene, FramesAreRenderedOnceAndKeptWhenUnchanged) {
  const SceneData data = loadSceneData(dir / "scene.json");
  AnimationSettings s;
  s.fps = 4.0;
  s.plan.key_n = 3;
  s.plan.view_size = 24;
  s.plan.accessories = false;
  const auto frames = animationFrames(*data.scene.camera_path, s.fps, 1, 3);
  LightPath path = planAnimation(data, frames, s, {}, {});
  AnimationRunStats a, b;
  renderAnimationFrames(data, path, dir / "out", false, {}, &a);
  EXPECT_EQ(a.frames_rendered, 3);
  for (int f = 1; f <= 3; ++f) EXPECT_TRUE(fs::exists(dir / "out" / "frames" / ("000" + std::to_string(f) + ".png")));
  EXPECT_EQ(path.frames[0].image, "frames/0001.png");
  renderAnimationFrames(data, path, dir / "out", false, {}, &b);
  EXPECT_EQ(b.frames_rendered, 0);
  EXPECT_EQ(b.frames_reused, 3);
  // A changed light re-renders that frame only.
  path.frames[1].key.lat += 0.1;
  AnimationRunStats c;
  renderAnimationFrames(data, path, dir / "out", false, {}, &c);
  EXPECT_EQ(c.frames_rendered, 1);
}

// The stages shared by a group of three (threads standing in for ranks, each with its own
// scene data, as ranks have) plan and render what one process does, byte for byte: rank
// 0's light path and search volume, every rank's keys and accessory lights, the frames;
// rank 0's progress counts the whole group's frames and the counts are the job's.
TEST_F(AnimationScene, AGroupOfRanksPlansAndRendersWhatOneProcessDoes) {
  AnimationSettings s;
  s.fps = 8.0;
  s.plan.key_n = 4;
  s.plan.accessory_n = 3;
  s.plan.view_size = 24;
  const SceneData alone = loadSceneData(dir / "scene.json");
  const auto frames = animationFrames(*alone.scene.camera_path, s.fps, 0, -1);
  SearchVolume volume;
  LightPath expected = planAnimation(alone, frames, s, dir / "one" / "cache", {}, &volume);
  renderAnimationFrames(alone, expected, dir / "one", false);

  constexpr int kRanks = 3;
  test::ThreadGroupHub hub(kRanks);
  std::vector<LightPath> paths(kRanks);
  std::vector<AnimationRunStats> stats(kRanks);
  SearchVolume group_volume;
  std::vector<std::string> progress_lines;
  std::vector<std::thread> ranks;
  for (int r = 0; r < kRanks; ++r)
    ranks.emplace_back([&, r] {
      test::ThreadGroupHub::Rank group(hub, r);
      const SceneData data = loadSceneData(dir / "scene.json");
      AnimationProgress progress{[&](const std::string& stage, int done, int total, int) {
        progress_lines.push_back(stage + " " + std::to_string(done) + "/" + std::to_string(total));
      }};
      paths[r] = planAnimation(data, frames, s, dir / "group" / "cache", progress, r == 0 ? &group_volume : nullptr,
                               &stats[r], &group);
      renderAnimationFrames(data, paths[r], dir / "group", false, progress, &stats[r], &group);
    });
  for (auto& t : ranks) t.join();

  EXPECT_EQ(lightPathToJson(paths[0]).dump(), lightPathToJson(expected).dump());
  EXPECT_EQ(group_volume.value, volume.value);
  for (int r = 1; r < kRanks; ++r) {
    ASSERT_EQ(paths[r].frames.size(), frames.size());
    for (std::size_t k = 0; k < frames.size(); ++k) {
      EXPECT_EQ(paths[r].frames[k].key.lon, expected.frames[k].key.lon);
      EXPECT_EQ(paths[r].frames[k].key.lat, expected.frames[k].key.lat);
      EXPECT_EQ(frameRig(paths[r].frames[k]).size(), frameRig(expected.frames[k]).size());
    }
  }
  for (const AnimationRunStats& st : stats) {
    EXPECT_EQ(st.slices_computed, 9);
    EXPECT_EQ(st.accessories_computed, 9);
    EXPECT_EQ(st.frames_rendered, 9);
  }
  for (const char* last : {"slices 9/9", "accessories 9/9", "frames 9/9"})
    EXPECT_EQ(std::count(progress_lines.begin(), progress_lines.end(), std::string(last)), 1) << last;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::string png = "frames/" + std::string(k < 10 ? "000" : "00") + std::to_string(k) + ".png";
    EXPECT_EQ(test::readText(dir / "group" / png), test::readText(dir / "one" / png)) << png;
  }
}

}  // namespace
}  // namespace keylight
