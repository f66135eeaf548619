// ParaView's camera interpolation (spline and linear), ParaView's key-time convention in
// the JSON format, and the ParaView state reader on states written in code.

#include <keylight/camera_paths/camera_path.h>
#include <keylight/camera_paths/paraview_state.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "paraview_state_xml.h"
#include "test_data.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;
using test::StateKeyframe;
using test::StateSpec;

CameraKeyframe key(double time, glm::dvec3 position, glm::dvec3 focal = glm::dvec3(0.0)) {
  CameraKeyframe k;
  k.time = time;
  k.camera.position = position;
  k.camera.focal_point = focal;
  k.camera.view_up = {0, 0, 1};
  return k;
}

// Uneven keys that move in x only, so that the position's x is the spline itself.
std::vector<CameraKeyframe> unevenKeys() {
  return {key(0.0, {0, -600, 50}), key(0.3, {500, -600, 50}), key(1.0, {0, -600, 50}), key(1.4, {200, -600, 50})};
}

TEST(ParaViewSpline, MatchesTheHermiteFormWithZeroEndSlopes) {
  // First segment of keys x = 0, 500 at t = 0, 0.3 with x = 0 at t = 1: VTK's spline has
  // zero slope at the first key, and at the second the slope between its neighbours,
  // (0 - 0) / 1 = 0; so x(s) = 500 (3 s^2 - 2 s^3) on the segment.
  const CameraPath path = CameraPath::fromKeyframes(unevenKeys(), KeyframeInterpolation::Spline);
  for (double s : {0.0, 0.1, 0.37, 0.5, 0.9, 1.0}) {
    const double x = path.sample(0.3 * s).position.x;
    EXPECT_NEAR(x, 500.0 * (3 * s * s - 2 * s * s * s), 1e-9) << "s = " << s;
  }
}

TEST(ParaViewSpline, InteriorSlopesAreCatmullRomsAndTheEndsAreAtRest) {
  const CameraPath spline = CameraPath::fromKeyframes(unevenKeys(), KeyframeInterpolation::Spline);
  const CameraPath catmull = CameraPath::fromKeyframes(unevenKeys(), KeyframeInterpolation::CatmullRom);
  // One-sided differences: their error is about x'' h / 2, under 0.05 here.
  const double h = 1e-6, tolerance = 0.1;
  const auto slope = [&](const CameraPath& p, double t0, double t1) {
    return (p.sample(t1).position.x - p.sample(t0).position.x) / (t1 - t0);
  };
  for (double t : {0.3, 1.0}) {  // interior keys: one slope on both sides, Catmull-Rom's
    const double left = slope(spline, t - h, t), right = slope(spline, t, t + h);
    EXPECT_NEAR(left, right, tolerance) << t;
    EXPECT_NEAR(right, slope(catmull, t, t + h), tolerance) << t;
  }
  EXPECT_NEAR(slope(spline, 1.0, 1.0 + h), (200.0 - 500.0) / 1.1, tolerance);
  EXPECT_NEAR(slope(spline, 0.0, h), 0.0, tolerance);  // eases in and out
  EXPECT_NEAR(slope(spline, 1.4 - h, 1.4), 0.0, tolerance);
  EXPECT_GT(std::abs(slope(catmull, 0.0, h)), 100.0);  // Catmull-Rom does not
}

TEST(ParaViewLinear, IsPiecewiseLinear) {
  const CameraPath path = CameraPath::fromKeyframes(unevenKeys(), KeyframeInterpolation::Linear);
  EXPECT_NEAR(path.sample(0.15).position.x, 250.0, 1e-9);
  EXPECT_NEAR(path.sample(0.65).position.x, 250.0, 1e-9);
  EXPECT_NEAR(path.sample(1.2).position.x, 100.0, 1e-9);
  for (const CameraKeyframe& k : unevenKeys()) EXPECT_DOUBLE_EQ(path.sample(k.time).position.x, k.camera.position.x);
}

TEST(ParaViewSpline, ViewUpIsNormalisedNotOrthogonalisedBeforeInterpolation) {
  // A key whose view-up leans along the view direction: Catmull-Rom orthogonalises it
  // first, ParaView interpolates it as stored, so the two differ between the keys.
  std::vector<CameraKeyframe> keys = {key(0.0, {0, -100, 0}), key(1.0, {100, 0, 0})};
  keys[0].camera.view_up = {0, 1, 1};  // 45 degrees toward the view direction
  const CameraPath spline = CameraPath::fromKeyframes(keys, KeyframeInterpolation::Spline);
  const CameraPath catmull = CameraPath::fromKeyframes(keys, KeyframeInterpolation::CatmullRom);
  const Camera a = spline.sample(0.5), b = catmull.sample(0.5);
  EXPECT_GT(glm::length(a.view_up - b.view_up), 1e-3);
  // By hand: smoothstep(0.5) = 0.5 blends (0, 1, 1)/sqrt(2) and (0, 0, 1).
  const glm::dvec3 blend = 0.5 * glm::dvec3(0, 1, 1) / std::sqrt(2.0) + 0.5 * glm::dvec3(0, 0, 1);
  const glm::dvec3 view = glm::normalize(a.focal_point - a.position);
  const glm::dvec3 expected = glm::normalize(blend - glm::dot(blend, view) * view);
  EXPECT_NEAR(glm::length(a.view_up - expected), 0.0, 1e-12);
}

TEST(CameraPathDuration, KeyTimesAreFractionsAndThePathSpansTheDuration) {
  const nlohmann::json j = {{"type", "keyframes"},
                            {"Duration", 8.0},
                            {"keyframes",
                             {{{"KeyTime", 0.25}, {"Position", {0, -100, 0}}, {"FocalPoint", {0, 0, 0}}},
                              {{"KeyTime", 0.75}, {"Position", {100, 0, 0}}, {"FocalPoint", {0, 0, 0}}}}}};
  const CameraPath path = cameraPathFromJson(j, "p.json");
  EXPECT_EQ(path.interpolation(), KeyframeInterpolation::Spline);  // ParaView's default
  EXPECT_EQ(path.startTime(), 0.0);
  EXPECT_EQ(path.endTime(), 8.0);
  EXPECT_EQ(path.keyframes()[0].time, 2.0);
  EXPECT_EQ(path.keyframes()[1].time, 6.0);
  // Held before the first key and after the last, as ParaView holds its camera.
  EXPECT_EQ(path.sample(0.0).position, path.sample(2.0).position);
  EXPECT_EQ(path.sample(8.0).position, path.sample(6.0).position);
  EXPECT_EQ(path.frameTimes(1.0).size(), 9u);
  // Written and read again: the same path.
  const CameraPath again = cameraPathFromJson(cameraPathToJson(path), "q.json");
  EXPECT_EQ(again.interpolation(), path.interpolation());
  EXPECT_EQ(again.animationDuration(), path.animationDuration());
  for (double t : {0.0, 3.0, 4.5, 8.0}) EXPECT_EQ(again.sample(t).position, path.sample(t).position);

  nlohmann::json linear = j;
  linear["Interpolation"] = "Linear";
  EXPECT_EQ(cameraPathFromJson(linear, "p.json").interpolation(), KeyframeInterpolation::Linear);
  nlohmann::json seconds = j;
  seconds.erase("Duration");
  EXPECT_EQ(cameraPathFromJson(seconds, "p.json").interpolation(), KeyframeInterpolation::CatmullRom);
}

TEST(CameraPathDuration, RefusesFractionsOutsideTheUnitIntervalAndUnknownInterpolations) {
  nlohmann::json j = {{"type", "keyframes"},
                      {"Duration", 8.0},
                      {"keyframes",
                       {{{"KeyTime", 0.0}, {"Position", {0, -100, 0}}, {"FocalPoint", {0, 0, 0}}},
                        {{"KeyTime", 3.0}, {"Position", {100, 0, 0}}, {"FocalPoint", {0, 0, 0}}}}}};
  const auto message = [](const nlohmann::json& doc) {
    try {
      cameraPathFromJson(doc, "p.json");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(j).find("p.json: keyframes[1].KeyTime: with a \"Duration\""), std::string::npos) << message(j);
  j["keyframes"][1]["KeyTime"] = 1.0;
  j["Interpolation"] = "Cubic";
  EXPECT_NE(message(j).find("p.json: Interpolation: unknown interpolation \"Cubic\""), std::string::npos) << message(j);
  j["Interpolation"] = "Spline";
  j["Duration"] = -1.0;
  EXPECT_NE(message(j).find("p.json: Duration: must be positive"), std::string::npos) << message(j);
}

// --- The state reader --------------------------------------------------------------

StateSpec threeKeyState(const std::string& volume_file) {
  StateSpec s;
  s.keyframes = {StateKeyframe{0.0, {0, -600, 50}, {127, 127, 55}, {0, 0, 1}, 30},
                 StateKeyframe{0.3, {500, -100, 200}, {127, 127, 55}, {0, 0, 1}, 25},
                 StateKeyframe{1.0, {0, 600, 50}, {127, 127, 55}, {0, 0, 1}, 30}};
  s.number_of_frames = 7;
  s.volume_file = volume_file;
  return s;
}

struct StateFiles {
  fs::path dir = test::scratchDir("paraview-state");
  fs::path volume = dir / "engine.nrrd";
  fs::path state = dir / "scene.pvsm";
  StateFiles() { std::ofstream(volume) << "NRRD0004\n"; }  // the reader only needs it to exist
};

// The error reading the state gives, or else the one its camera cue gave.
std::string readError(const fs::path& file) {
  try {
    const ParaViewState state = readParaViewState(file);
    if (!state.animation_problem.empty()) return state.animation_problem;
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

TEST(ParaViewState, ReadsTheViewTheCameraCueAndTheVolume) {
  StateFiles files;
  test::writeState(files.state, threeKeyState(files.volume.string()));
  const ParaViewState state = readParaViewState(files.state);
  EXPECT_EQ(state.view_width, 96);
  EXPECT_EQ(state.view_height, 64);
  EXPECT_EQ(state.background, glm::dvec3(0.1, 0.2, 0.3));
  EXPECT_EQ(state.view_camera.position, glm::dvec3(0, -500, 0));
  ASSERT_TRUE(state.animation);
  const ParaViewCameraAnimation& a = *state.animation;
  EXPECT_EQ(a.interpolation, KeyframeInterpolation::Spline);
  EXPECT_EQ(a.play_mode, ParaViewCameraAnimation::PlayMode::Sequence);
  EXPECT_EQ(a.number_of_frames, 7);
  ASSERT_EQ(a.keyframes.size(), 3u);
  EXPECT_EQ(a.keyframes[1].time, 0.3);
  EXPECT_EQ(a.keyframes[1].camera.view_angle_deg, 25.0);
  ASSERT_TRUE(state.volume);
  EXPECT_EQ(state.volume->file, files.volume);
  EXPECT_EQ(state.volume->reader, "NrrdReader");
  EXPECT_EQ(state.volume->name, "engine.nrrd");
  EXPECT_EQ(state.volume->color_space, "Lab");
  EXPECT_EQ(state.volume->rgb_points, (std::vector<double>{0, 0, 0, 0, 255, 1, 0.9, 0.8}));
  EXPECT_EQ(state.volume->opacity_points, (std::vector<double>{0, 0, 0.5, 0, 255, 0.8, 0.5, 0}));
  EXPECT_EQ(state.volume->scalar_opacity_unit_distance, 2.5);
  EXPECT_EQ(state.volume->ambient, 0.1);
}

TEST(ParaViewState, ASequenceOfNFramesGivesNFramesAtAnyFrameRate) {
  StateFiles files;
  test::writeState(files.state, threeKeyState(files.volume.string()));
  const ParaViewCameraAnimation a = *readParaViewState(files.state).animation;
  for (double fps : {1.0, 24.0, 30.0}) {
    const CameraPath path = a.pathAt(fps);
    const std::vector<double> times = path.frameTimes(fps);
    ASSERT_EQ(times.size(), 7u) << fps;
    // Frame k is ParaView's frame k: the fraction k / 6 of the animation. Its x on the
    // first segment is 500 (3 s^2 - 2 s^3) with s = (k / 6) / 0.3.
    const double s = (1.0 / 6.0) / 0.3;
    EXPECT_NEAR(path.sample(times[1]).position.x, 500.0 * (3 * s * s - 2 * s * s * s), 1e-9) << fps;
  }
}

TEST(ParaViewState, RealTimeLastsItsDurationAndTheCueSpanMapsTheKeyTimes) {
  StateFiles files;
  StateSpec spec = threeKeyState(files.volume.string());
  spec.play_mode = 1;
  spec.duration_s = 4.0;
  spec.interpolation = 0;
  spec.cue_start = 0.2;
  spec.cue_end = 0.6;
  test::writeState(files.state, spec);
  ParaViewCameraAnimation a = *readParaViewState(files.state).animation;
  EXPECT_EQ(a.interpolation, KeyframeInterpolation::Linear);
  EXPECT_EQ(a.durationAt(30.0), 4.0);
  EXPECT_DOUBLE_EQ(a.keyframes[0].time, 0.2);
  EXPECT_DOUBLE_EQ(a.keyframes[1].time, 0.2 + 0.3 * 0.4);
  EXPECT_DOUBLE_EQ(a.keyframes[2].time, 0.6);
  const CameraPath path = a.pathAt(10.0);
  EXPECT_EQ(path.frameTimes(10.0).size(), 41u);
  EXPECT_EQ(path.sample(0.0).position, path.sample(0.8).position);  // held before the cue

  // Relative time mode: the cue's span in scene time units.
  spec.cue_time_mode = 1;
  spec.scene_start = 0.0;
  spec.scene_end = 10.0;
  spec.cue_start = 2.0;
  spec.cue_end = 6.0;
  test::writeState(files.state, spec);
  a = *readParaViewState(files.state).animation;
  EXPECT_DOUBLE_EQ(a.keyframes[0].time, 0.2);
  EXPECT_DOUBLE_EQ(a.keyframes[2].time, 0.6);
}

TEST(ParaViewState, FindsAMovedVolumeBesideTheState) {
  StateFiles files;
  test::writeState(files.state, threeKeyState("/nowhere/at/all/engine.nrrd"));
  EXPECT_EQ(readParaViewState(files.state).volume->file, files.dir / "engine.nrrd");
}

TEST(ParaViewState, ACueKeylightCannotPlayLeavesTheRestReadable) {
  StateFiles files;
  StateSpec spec = threeKeyState(files.volume.string());
  spec.mode = 1;
  test::writeState(files.state, spec);
  const ParaViewState state = readParaViewState(files.state);
  EXPECT_FALSE(state.animation);
  EXPECT_NE(state.animation_problem.find("Path-based"), std::string::npos) << state.animation_problem;
  EXPECT_TRUE(state.volume);
}

TEST(ParaViewState, WithoutACueOrAVolumeReadsTheRest) {
  StateFiles files;
  StateSpec spec;
  test::writeState(files.state, spec);
  const ParaViewState state = readParaViewState(files.state);
  EXPECT_FALSE(state.animation);
  EXPECT_FALSE(state.volume);
  EXPECT_EQ(state.view_width, 96);
}

TEST(ParaViewState, EachRefusalIsOneLineNamingTheFileAndWhatIsWrong) {
  StateFiles files;
  const std::string v = files.volume.string();
  struct Case {
    std::string what;
    StateSpec spec;
    std::string expected;
  };
  std::vector<Case> cases;
  const auto with = [&](std::string what, auto change, std::string expected) {
    StateSpec s = threeKeyState(v);
    change(s);
    cases.push_back({std::move(what), s, std::move(expected)});
  };
  with(
      "path-based", [](StateSpec& s) { s.mode = 1; }, "is in ParaView's \"Path-based\" mode");
  with(
      "one keyframe", [](StateSpec& s) { s.keyframes.resize(1); }, "has 1 keyframe(s); a camera animation needs");
  with(
      "key time", [](StateSpec& s) { s.keyframes[1].key_time = 1.5; }, "KeyTime 1.5 lies outside");
  with(
      "shared time", [](StateSpec& s) { s.keyframes[1].key_time = 1.0; }, "two keyframes share the key time 1");
  with(
      "snap", [](StateSpec& s) { s.play_mode = 2; }, "plays in \"Snap To TimeSteps\" mode");
  with(
      "frames", [](StateSpec& s) { s.number_of_frames = 1; }, "NumberOfFrames 1 must be a whole number");
  with(
      "parallel", [](StateSpec& s) { s.parallel_projection = true; }, "uses a parallel projection");
  with(
      "format", [&](StateSpec& s) { s.volume_file = files.dir.string() + "/x.vti"; },
      "in a format Keylight does not read");
  with(
      "filter", [](StateSpec& s) { s.reader_has_file = false, s.reader_type = "Threshold"; },
      "which is not a file reader");
  with(
      "missing", [](StateSpec& s) { s.volume_file = "/nowhere/gone.nrrd"; },
      "the volume /nowhere/gone.nrrd is not there");
  with(
      "camera", [](StateSpec& s) { s.keyframes[0].position = s.keyframes[0].focal_point; }, "keyframe 0: ");
  for (const Case& c : cases) {
    test::writeState(files.state, c.spec);
    const std::string e = readError(files.state);
    EXPECT_EQ(e.rfind(files.state.string() + ": ", 0), 0u) << c.what << ": " << e;
    EXPECT_NE(e.find(c.expected), std::string::npos) << c.what << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << c.what << ": " << e;
  }
  // Numbers that must be whole and in range: refused by name, not converted with overflow.
  struct Edit {
    std::string what, from, to, expected;
  };
  StateSpec odd = threeKeyState(v);
  odd.view_width = 777, odd.interpolation = 0;
  for (const Edit& e : {Edit{"huge view", "value=\"777\"", "value=\"6.5e65\"",
                             "ViewSize: expected a whole number from 0 to 65536, got 6.5e+65"},
                        Edit{"fractional view", "value=\"777\"", "value=\"77.5\"", "ViewSize: expected a whole number"},
                        Edit{"huge enumeration",
                             "<Element index=\"0\" value=\"0\"/>\n        <Domain name=\"enum\" id=\"d\">\n          "
                             "<Entry value=\"0\" text=\"Linear\"/>",
                             "<Element index=\"0\" value=\"1e300\"/>\n        <Domain name=\"enum\" id=\"d\">\n        "
                             "  <Entry value=\"0\" text=\"Linear\"/>",
                             "Interpolation: expected a whole number from 0 to 65536, got 1e+300"}}) {
    std::string xml = test::stateXml(odd);
    const std::size_t at = xml.find(e.from);
    ASSERT_NE(at, std::string::npos) << e.what;
    xml.replace(at, e.from.size(), e.to);
    std::ofstream(files.state) << xml;
    const std::string error = readError(files.state);
    EXPECT_EQ(error.rfind(files.state.string() + ": ", 0), 0u) << e.what << ": " << error;
    EXPECT_NE(error.find(e.expected), std::string::npos) << e.what << ": " << error;
  }
  std::ofstream(files.state) << "<GenericParaViewApplication><Other/></GenericParaViewApplication>";
  EXPECT_NE(readError(files.state).find("not a ParaView state"), std::string::npos);
  std::ofstream(files.state) << "<GenericParaViewApplication><ServerManagerState>";
  EXPECT_NE(readError(files.state).find("invalid XML"), std::string::npos);
  EXPECT_NE(readError(files.dir / "absent.pvsm").find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace keylight
