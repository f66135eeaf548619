// Camera paths: keyframe interpolation, orbits, frame sampling and the JSON format.

#include <keylight/camera_paths/camera_path.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

namespace keylight {
namespace {

using nlohmann::json;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

CameraKeyframe key(double time, glm::dvec3 position, glm::dvec3 focal, glm::dvec3 up = {0, 0, 1}, double angle = 30.0) {
  CameraKeyframe k;
  k.time = time;
  k.camera.position = position;
  k.camera.focal_point = focal;
  k.camera.view_up = up;
  k.camera.view_angle_deg = angle;
  return k;
}

// Non-uniform times, moving focal point, rolling view-up, changing view angle.
std::vector<CameraKeyframe> sampleKeys() {
  return {key(0.0, {0, -400, 0}, {0, 0, 0}, {0, 0, 1}, 30), key(0.7, {300, -250, 80}, {10, 5, 0}, {0.1, 0, 1}, 35),
          key(2.5, {350, 200, 150}, {20, 0, 10}, {0, 0.3, 1}, 25),
          key(3.0, {-100, 380, 40}, {0, 0, 0}, {-0.2, 0, 2}, 40),
          key(5.2, {-390, -50, -60}, {-5, 0, 5}, {0, 0, 1}, 30)};
}

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

void expectValidNormalized(const Camera& c) {
  const glm::dvec3 dir = glm::normalize(c.focal_point - c.position);
  EXPECT_NEAR(glm::length(c.view_up), 1.0, 1e-12);
  EXPECT_NEAR(glm::dot(c.view_up, dir), 0.0, 1e-12);
  EXPECT_GT(c.view_angle_deg, 0.0);
  EXPECT_LT(c.view_angle_deg, 180.0);
}

void expectSameCamera(const Camera& a, const Camera& b) {
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.focal_point, b.focal_point);
  EXPECT_EQ(a.view_up, b.view_up);
  EXPECT_EQ(a.view_angle_deg, b.view_angle_deg);
}

// --- Keyframes -------------------------------------------------------------------

TEST(Keyframes, PassThroughEveryKeyframe) {
  const auto keys = sampleKeys();
  const CameraPath path = CameraPath::fromKeyframes(keys);
  EXPECT_EQ(path.startTime(), 0.0);
  EXPECT_EQ(path.endTime(), 5.2);
  EXPECT_FALSE(path.isOrbit());
  for (const CameraKeyframe& k : keys) {
    const Camera c = path.sample(k.time);
    expectNear(c.position, k.camera.position, 1e-9);
    expectNear(c.focal_point, k.camera.focal_point, 1e-9);
    expectNear(c.view_up, normalizedCamera(k.camera).view_up, 1e-9);
    EXPECT_NEAR(c.view_angle_deg, k.camera.view_angle_deg, 1e-9);
  }
}

// |left - right| finite-difference derivative at t, relative to the derivative's size.
template <class F>
double kinkAt(F f, double t, double h = 1e-6) {
  const glm::dvec3 left = (f(t) - f(t - h)) / h;
  const glm::dvec3 right = (f(t + h) - f(t)) / h;
  return glm::length(left - right) / glm::length(0.5 * (left + right));
}

TEST(Keyframes, C1AtInteriorKeyframes) {
  const auto keys = sampleKeys();
  const CameraPath path = CameraPath::fromKeyframes(keys);
  // A piecewise-linear reference through the same keys: the criterion must reject it.
  auto linear = [&](double t) {
    size_t i = 0;
    while (i + 2 < keys.size() && t >= keys[i + 1].time) ++i;
    const double s = (t - keys[i].time) / (keys[i + 1].time - keys[i].time);
    return glm::mix(keys[i].camera.position, keys[i + 1].camera.position, s);
  };
  auto position = [&](double t) { return path.sample(t).position; };
  auto focal = [&](double t) { return path.sample(t).focal_point; };
  auto up = [&](double t) { return path.sample(t).view_up; };
  auto angle = [&](double t) { return glm::dvec3(path.sample(t).view_angle_deg); };
  for (size_t i = 1; i + 1 < keys.size(); ++i) {
    const double t = keys[i].time;
    EXPECT_GT(kinkAt(linear, t), 1e-2) << "reference should have a kink at " << t;
    EXPECT_LT(kinkAt(position, t), 1e-4) << t;
    EXPECT_LT(kinkAt(focal, t), 1e-4) << t;
    EXPECT_LT(kinkAt(up, t), 1e-4) << t;
    EXPECT_LT(kinkAt(angle, t), 1e-4) << t;
  }
}

TEST(Keyframes, CatmullRomTangentsForNonUniformTimes) {
  const auto keys = sampleKeys();
  const CameraPath path = CameraPath::fromKeyframes(keys);
  const double h = 1e-6;
  auto derivative = [&](double t) { return (path.sample(t + h).position - path.sample(t - h).position) / (2 * h); };
  for (size_t i = 1; i + 1 < keys.size(); ++i) {
    const glm::dvec3 expected =
        (keys[i + 1].camera.position - keys[i - 1].camera.position) / (keys[i + 1].time - keys[i - 1].time);
    expectNear(derivative(keys[i].time), expected, 1e-4 * glm::length(expected));
  }
  // One-sided at the ends.
  const glm::dvec3 first = (keys[1].camera.position - keys[0].camera.position) / keys[1].time;
  const glm::dvec3 d0 = (path.sample(h).position - path.sample(0.0).position) / h;
  expectNear(d0, first, 1e-4 * glm::length(first));
}

TEST(Keyframes, TwoKeysInterpolateLinearly) {
  // Both one-sided tangents equal the chord, so the cubic degenerates to a line.
  const CameraPath path = CameraPath::fromKeyframes({key(1, {0, -10, 0}, {0, 0, 0}), key(3, {20, -10, 4}, {0, 0, 0})});
  expectNear(path.sample(2.0).position, {10, -10, 2}, 1e-12);
  expectNear(path.sample(1.5).position, {5, -10, 1}, 1e-12);
}

TEST(Keyframes, OutOfOrderKeysAreSorted) {
  auto keys = sampleKeys();
  const CameraPath sorted = CameraPath::fromKeyframes(keys);
  std::reverse(keys.begin(), keys.end());
  std::swap(keys[1], keys[3]);
  const CameraPath shuffled = CameraPath::fromKeyframes(keys);
  ASSERT_EQ(shuffled.keyframes().size(), keys.size());
  for (size_t i = 1; i < keys.size(); ++i) {
    EXPECT_LT(shuffled.keyframes()[i - 1].time, shuffled.keyframes()[i].time);
  }
  for (double t = 0; t <= 5.2; t += 0.13) expectSameCamera(sorted.sample(t), shuffled.sample(t));
}

TEST(Keyframes, DuplicateTimesThrowNamingTheTime) {
  auto keys = sampleKeys();
  keys.push_back(key(2.5, {1, 1, 1}, {0, 0, 0}));
  try {
    CameraPath::fromKeyframes(keys);
    FAIL() << "duplicate key times accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2.5"), std::string::npos) << e.what();
  }
}

TEST(Keyframes, RejectsInvalidInput) {
  EXPECT_THROW(CameraPath::fromKeyframes({}), std::invalid_argument);
  EXPECT_THROW(CameraPath::fromKeyframes({key(kNan, {0, 0, 1}, {0, 0, 0})}), std::invalid_argument);
  EXPECT_THROW(CameraPath::fromKeyframes({key(0, {0, 0, 1}, {0, 0, 0}), key(1, {2, 2, 2}, {2, 2, 2})}),
               std::invalid_argument);
  EXPECT_THROW(CameraPath::fromKeyframes({key(0, {0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 180.0)}), std::invalid_argument);
  const CameraPath path = CameraPath::fromKeyframes(sampleKeys());
  EXPECT_THROW(path.sample(kNan), std::invalid_argument);
}

TEST(Keyframes, SingleKeyframeIsStill) {
  const CameraKeyframe k = key(2.0, {0, -400, 0}, {0, 0, 0}, {0, 0, 3}, 20.0);
  const CameraPath path = CameraPath::fromKeyframes({k});
  EXPECT_EQ(path.startTime(), 2.0);
  EXPECT_EQ(path.endTime(), 2.0);
  EXPECT_EQ(path.duration(), 0.0);
  const Camera expected = normalizedCamera(k.camera);
  for (double t : {-5.0, 2.0, 9.0}) expectSameCamera(path.sample(t), expected);
  const auto frames = path.sampleFrames(30.0);
  ASSERT_EQ(frames.size(), 1u);
  expectSameCamera(frames[0], expected);
}

TEST(Keyframes, CoincidentPositionsKeepTheCameraStill) {
  // Same eye at three times: the eye must not wander between them (tangents are zero).
  const CameraPath path = CameraPath::fromKeyframes(
      {key(0, {5, -50, 5}, {0, 0, 0}), key(1, {5, -50, 5}, {10, 0, 0}), key(3, {5, -50, 5}, {0, 0, 10})});
  for (double t = 0; t <= 3.0; t += 0.05) expectNear(path.sample(t).position, {5, -50, 5}, 1e-12);
}

TEST(Keyframes, SamplesClampAndStayValid) {
  const CameraPath path = CameraPath::fromKeyframes(sampleKeys());
  expectSameCamera(path.sample(-1.0), path.sample(0.0));
  expectSameCamera(path.sample(100.0), path.sample(5.2));
  expectSameCamera(path.sample(-kInf), path.sample(0.0));
  for (double t = 0; t <= 5.2; t += 0.01) expectValidNormalized(path.sample(t));
}

TEST(Keyframes, EyeCrossingFocalPointStaysValid) {
  // Linear swap of eye and focal point: they coincide exactly at t = 0.5.
  const CameraPath path = CameraPath::fromKeyframes({key(0, {-1, 0, 0}, {1, 0, 0}), key(1, {1, 0, 0}, {-1, 0, 0})});
  ASSERT_EQ(path.sample(0.5).position, glm::dvec3(0.0));
  expectValidNormalized(path.sample(0.5));
}

// --- Orbit -----------------------------------------------------------------------

OrbitSpec sampleOrbitSpec() {
  OrbitSpec spec;
  spec.focal_point = {128, 128, 64};
  spec.axis = {0, 0, 2};      // not unit
  spec.front = {0, -1, 0.5};  // not perpendicular to the axis
  spec.distance = 500;
  spec.elevation_deg = 15;
  spec.azimuth_start_deg = 10;
  spec.azimuth_sweep_deg = 360;
  spec.duration_s = 8;
  spec.view_angle_deg = 25;
  return spec;
}

TEST(Orbit, KeepsRadiusAndElevationAtEverySample) {
  const OrbitSpec spec = sampleOrbitSpec();
  const CameraPath path = CameraPath::orbit(spec);
  EXPECT_TRUE(path.isOrbit());
  EXPECT_EQ(path.startTime(), 0.0);
  EXPECT_EQ(path.endTime(), 8.0);
  const double elevation = spec.elevation_deg * std::numbers::pi / 180.0;
  for (int k = 0; k < 1000; ++k) {
    const Camera c = path.sample(spec.duration_s * k / 999.0);
    const glm::dvec3 offset = c.position - spec.focal_point;
    ASSERT_NEAR(glm::length(offset), spec.distance, 1e-9 * spec.distance) << k;
    ASSERT_NEAR(std::asin(offset.z / glm::length(offset)), elevation, 1e-9) << k;
    ASSERT_EQ(c.focal_point, spec.focal_point);
    ASSERT_EQ(c.view_angle_deg, spec.view_angle_deg);
    expectValidNormalized(c);
    // View-up is the axis tilted toward the view: no roll.
    EXPECT_NEAR(glm::dot(glm::cross(c.view_up, glm::dvec3(0, 0, 1)), offset), 0.0, 1e-9 * 500);
    EXPECT_GT(c.view_up.z, 0.0);
  }
}

TEST(Orbit, AzimuthStartsAtFrontAndTurnsAboutTheAxis) {
  OrbitSpec spec;
  spec.focal_point = {1, 2, 3};
  spec.distance = 10;
  spec.duration_s = 4;
  const CameraPath path = CameraPath::orbit(spec);  // axis +z, front -y
  expectNear(path.sample(0).position, {1, -8, 3}, 1e-12);
  expectNear(path.sample(1).position, {11, 2, 3}, 1e-12);  // right-handed about +z
  expectNear(path.sample(2).position, {1, 12, 3}, 1e-12);
  expectNear(path.sample(4).position, path.sample(0).position, 1e-12);
  expectNear(path.sample(0).view_up, {0, 0, 1}, 1e-15);
  // Front's component along the axis is ignored; the start azimuth is added.
  spec.front = {0, -1, 7};
  spec.azimuth_start_deg = 90;
  expectNear(CameraPath::orbit(spec).sample(0).position, {11, 2, 3}, 1e-12);
}

TEST(Orbit, PolarElevationPutsEyeOnAxisWithValidUp) {
  for (double elevation : {90.0, -90.0}) {
    OrbitSpec spec = sampleOrbitSpec();
    spec.elevation_deg = elevation;
    const CameraPath path = CameraPath::orbit(spec);
    OrbitSpec near_pole = spec;
    near_pole.elevation_deg = elevation * (1 - 1e-9);
    const CameraPath near_path = CameraPath::orbit(near_pole);
    for (double t = 0; t <= 8.0; t += 0.25) {
      const Camera c = path.sample(t);
      EXPECT_EQ(c.position, spec.focal_point + glm::dvec3(0, 0, 500 * elevation / 90));
      expectValidNormalized(c);
      expectNear(c.view_up, near_path.sample(t).view_up, 1e-6);  // continuous at the pole
    }
  }
}

TEST(Orbit, FrontParallelToAxisPicksAnotherPerpendicular) {
  OrbitSpec spec = sampleOrbitSpec();
  spec.front = {0, 0, -3};
  const CameraPath path = CameraPath::orbit(spec);
  for (double t = 0; t <= 8.0; t += 0.5) {
    const Camera c = path.sample(t);
    EXPECT_NEAR(glm::length(c.position - spec.focal_point), 500, 1e-9 * 500);
    expectValidNormalized(c);
  }
}

TEST(Orbit, RejectsInvalidSpecs) {
  auto with = [](auto change) {
    OrbitSpec spec = sampleOrbitSpec();
    change(spec);
    return spec;
  };
  const std::vector<OrbitSpec> bad = {
      with([](OrbitSpec& s) { s.distance = 0; }),         with([](OrbitSpec& s) { s.distance = -5; }),
      with([](OrbitSpec& s) { s.distance = kNan; }),      with([](OrbitSpec& s) { s.duration_s = 0; }),
      with([](OrbitSpec& s) { s.duration_s = -1; }),      with([](OrbitSpec& s) { s.duration_s = kInf; }),
      with([](OrbitSpec& s) { s.axis = glm::dvec3(0); }), with([](OrbitSpec& s) { s.elevation_deg = kNan; }),
      with([](OrbitSpec& s) { s.focal_point.x = kInf; }), with([](OrbitSpec& s) { s.view_angle_deg = 0; }),
  };
  for (const OrbitSpec& spec : bad) EXPECT_THROW(CameraPath::orbit(spec), std::invalid_argument);
}

// --- Frame sampling --------------------------------------------------------------

TEST(SampleFrames, CountIsFloorOfDurationTimesFpsPlusOne) {
  OrbitSpec spec = sampleOrbitSpec();
  struct Case {
    double duration, fps;
    size_t count;
  };
  for (const Case& c : {Case{8, 30, 241}, Case{1, 24, 25}, Case{2.5, 3, 8}, Case{0.7, 10, 8}, Case{0.3, 0.5, 1},
                        Case{1.0 / 3.0, 3, 2}}) {
    spec.duration_s = c.duration;
    const CameraPath path = CameraPath::orbit(spec);
    const auto times = path.frameTimes(c.fps);
    ASSERT_EQ(times.size(), c.count) << c.duration << " s at " << c.fps << " fps";
    ASSERT_EQ(path.sampleFrames(c.fps).size(), c.count);
    for (size_t k = 0; k < times.size(); ++k) {
      EXPECT_NEAR(times[k], k / c.fps, 1e-12);
      EXPECT_LE(times[k], path.endTime());
    }
  }
  // Keyframe paths start at their first key time.
  const CameraPath keys = CameraPath::fromKeyframes(sampleKeys());
  const auto times = keys.frameTimes(10);
  EXPECT_EQ(times.size(), 53u);
  EXPECT_EQ(times.front(), 0.0);
}

TEST(SampleFrames, FullOrbitClosesTheLoop) {
  const CameraPath path = CameraPath::orbit(sampleOrbitSpec());
  const auto frames = path.sampleFrames(30);
  expectNear(frames.front().position, frames.back().position, 1e-9);
  expectNear(frames.front().view_up, frames.back().view_up, 1e-12);
}

TEST(SampleFrames, RejectsNonPositiveFps) {
  const CameraPath path = CameraPath::orbit(sampleOrbitSpec());
  for (double fps : {0.0, -30.0, kNan, kInf}) {
    EXPECT_THROW(path.sampleFrames(fps), std::invalid_argument) << fps;
    EXPECT_THROW(path.frameTimes(fps), std::invalid_argument) << fps;
  }
}

// --- JSON --------------------------------------------------------------------------

void expectSamePath(const CameraPath& a, const CameraPath& b) {
  ASSERT_EQ(a.isOrbit(), b.isOrbit());
  ASSERT_EQ(a.keyframes().size(), b.keyframes().size());
  for (size_t i = 0; i < a.keyframes().size(); ++i) {
    EXPECT_EQ(a.keyframes()[i].time, b.keyframes()[i].time);
    expectSameCamera(a.keyframes()[i].camera, b.keyframes()[i].camera);
  }
  if (a.isOrbit()) {
    const OrbitSpec &x = a.orbitSpec(), &y = b.orbitSpec();
    EXPECT_EQ(x.focal_point, y.focal_point);
    EXPECT_EQ(x.axis, y.axis);
    EXPECT_EQ(x.front, y.front);
    EXPECT_EQ(x.distance, y.distance);
    EXPECT_EQ(x.elevation_deg, y.elevation_deg);
    EXPECT_EQ(x.azimuth_start_deg, y.azimuth_start_deg);
    EXPECT_EQ(x.azimuth_sweep_deg, y.azimuth_sweep_deg);
    EXPECT_EQ(x.duration_s, y.duration_s);
    EXPECT_EQ(x.view_angle_deg, y.view_angle_deg);
  }
}

// Through text, as a file would be.
CameraPath roundTrip(const CameraPath& path) {
  return cameraPathFromJson(json::parse(cameraPathToJson(path).dump(2)), "round-trip");
}

TEST(CameraPathJson, KeyframesRoundTripExactly) {
  auto keys = sampleKeys();
  keys[1].camera.position.x = 0.1 + 0.2;  // not a short decimal
  keys[2].time = 1.0 / 3.0;
  const CameraPath path = CameraPath::fromKeyframes(keys);
  expectSamePath(roundTrip(path), path);
}

TEST(CameraPathJson, OrbitRoundTripsExactly) {
  OrbitSpec spec = sampleOrbitSpec();
  spec.azimuth_sweep_deg = -1.0 / 7.0;
  spec.duration_s = 0.1;
  const CameraPath path = CameraPath::orbit(spec);
  expectSamePath(roundTrip(path), path);
}

TEST(CameraPathJson, ReadsDocumentedExamplesWithDefaults) {
  const CameraPath keys = cameraPathFromJson(json::parse(R"({"type": "keyframes", "keyframes": [
      {"KeyTime": 0, "Position": [0,-400,0], "FocalPoint": [0,0,0], "ViewUp": [0,0,1], "ViewAngle": 30},
      {"KeyTime": 4, "Position": [400,0,0], "FocalPoint": [0,0,0]}]})"),
                                             "doc.json");
  ASSERT_EQ(keys.keyframes().size(), 2u);
  EXPECT_EQ(keys.keyframes()[1].time, 4.0);
  EXPECT_EQ(keys.keyframes()[1].camera.position, glm::dvec3(400, 0, 0));
  EXPECT_EQ(keys.keyframes()[1].camera.view_up, glm::dvec3(0, 0, 1));
  EXPECT_EQ(keys.keyframes()[1].camera.view_angle_deg, 30.0);

  const CameraPath orbit = cameraPathFromJson(
      json::parse(R"({"type": "orbit", "FocalPoint": [128,128,64], "Distance": 500, "Duration": 8})"), "doc.json");
  ASSERT_TRUE(orbit.isOrbit());
  const OrbitSpec& s = orbit.orbitSpec();
  EXPECT_EQ(s.focal_point, glm::dvec3(128, 128, 64));
  EXPECT_EQ(s.axis, glm::dvec3(0, 0, 1));
  EXPECT_EQ(s.front, glm::dvec3(0, -1, 0));
  EXPECT_EQ(s.distance, 500.0);
  EXPECT_EQ(s.elevation_deg, 0.0);
  EXPECT_EQ(s.azimuth_start_deg, 0.0);
  EXPECT_EQ(s.azimuth_sweep_deg, 360.0);
  EXPECT_EQ(s.duration_s, 8.0);
  EXPECT_EQ(s.view_angle_deg, 30.0);
}

TEST(CameraPathJson, AcceptsParaViewFlatKeyframeList) {
  const char* list = R"([{"KeyTime": 0, "Position": [0,-400,0], "FocalPoint": [0,0,0]},
                         {"KeyTime": 2, "Position": [0,400,0], "FocalPoint": [0,0,0],
                          "ParallelScale": 1}])";
  const CameraPath a = cameraPathFromJson(json::parse(list), "pv.json");
  const CameraPath b = cameraPathFromJson(json{{"keyframes", json::parse(list)}}, "pv.json");
  EXPECT_EQ(a.keyframes().size(), 2u);
  expectSamePath(a, b);
}

TEST(CameraPathJson, CameraReadsWritesAndValidates) {
  Camera c;
  c.position = {1, 2, 3};
  c.focal_point = {0, 0.1, 0};
  c.view_up = {0, 1, 1};
  c.view_angle_deg = 12.5;
  expectSameCamera(cameraFromJson(json::parse(cameraToJson(c).dump()), "scene.json"), c);
  const Camera d = cameraFromJson(json::parse(R"({"Position": [0,-1,0], "FocalPoint": [0,0,0]})"), "scene.json");
  EXPECT_EQ(d.view_up, glm::dvec3(0, 0, 1));
  EXPECT_EQ(d.view_angle_deg, 30.0);
  for (const char* bad : {R"({"Position": [0,0,0], "FocalPoint": [0,0,0]})",
                          R"({"Position": [0,1,0], "FocalPoint": [0,0,0], "ViewAngle": 0})",
                          R"({"FocalPoint": [0,0,0]})", R"([1, 2, 3])"}) {
    try {
      cameraFromJson(json::parse(bad), "scene.json");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("scene.json: ", 0), 0u) << e.what();
    }
  }
}

struct BadJson {
  const char* text;
  const char* expected;  // part of the message
};

TEST(CameraPathJson, EachErrorNamesTheSource) {
  const std::vector<BadJson> cases = {
      {R"(42)", "object"},
      {R"({"keyframe": []})", "type"},
      {R"({"type": "spline"})", "spline"},
      {R"({"type": 3})", "type"},
      {R"({"type": "keyframes"})", "keyframes"},
      {R"({"type": "keyframes", "keyframes": {}})", "keyframes"},
      {R"({"type": "keyframes", "keyframes": []})", "no keyframes"},
      {R"({"type": "keyframes", "keyframes": [7]})", "keyframes[0]"},
      {R"({"type": "keyframes", "keyframes": [{"Position": [0,1,0], "FocalPoint": [0,0,0]}]})", "KeyTime"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": 0, "FocalPoint": [0,0,0]}]})", "Position"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": 0, "Position": [0,1], "FocalPoint": [0,0,0]}]})",
       "keyframes[0].Position"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": 0, "Position": [0,"a",0], "FocalPoint": [0,0,0]}]})",
       "keyframes[0].Position[1]"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": "0", "Position": [0,1,0], "FocalPoint": [0,0,0]}]})",
       "KeyTime"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": 0, "Position": [0,1,0], "FocalPoint": [0,0,0], "ViewAngle": true}]})",
       "ViewAngle"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": 1, "Position": [0,1,0], "FocalPoint": [0,0,0]},
                                             {"KeyTime": 1, "Position": [0,2,0], "FocalPoint": [0,0,0]}]})",
       "key time 1 s"},
      {R"({"type": "keyframes", "keyframes": [{"KeyTime": 0, "Position": [0,0,0], "FocalPoint": [0,0,0]}]})",
       "focal point"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Duration": 8})", "Distance"},
      {R"({"type": "orbit", "Distance": 5, "Duration": 8})", "FocalPoint"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Distance": 5})", "Duration"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Distance": 0, "Duration": 8})", "distance"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Distance": 5, "Duration": -1})", "duration"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Distance": 5, "Duration": 8, "Axis": [0,0,0,1]})", "Axis"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Distance": 5, "Duration": 8, "Axis": [0,0,0]})", "axis"},
      {R"({"type": "orbit", "FocalPoint": [0,0,0], "Distance": 5, "Duration": 8, "ViewAngle": 200})", "view angle"},
  };
  for (const BadJson& c : cases) {
    try {
      cameraPathFromJson(json::parse(c.text), "bad.json");
      ADD_FAILURE() << "accepted " << c.text;
    } catch (const std::runtime_error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.rfind("bad.json: ", 0), 0u) << message;
      EXPECT_NE(message.find(c.expected), std::string::npos) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "wrong exception type for " << c.text << ": " << e.what();
    }
  }
}

// --- Files -------------------------------------------------------------------------

class CameraPathFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) / ("keylight_camera_path_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path write(const std::string& name, const std::string& text) {
    const auto file = dir_ / name;
    std::ofstream(file) << text;
    return file;
  }

  std::string errorOf(const std::filesystem::path& file) {
    try {
      loadCameraPath(file);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }

  std::filesystem::path dir_;
};

TEST_F(CameraPathFile, LoadsWhatWasWritten) {
  const CameraPath path = CameraPath::orbit(sampleOrbitSpec());
  const auto file = write("orbit.json", cameraPathToJson(path).dump(2));
  expectSamePath(loadCameraPath(file), path);
}

TEST_F(CameraPathFile, ErrorsStartWithTheFileName) {
  const auto missing = dir_ / "missing.json";
  EXPECT_EQ(errorOf(missing), missing.string() + ": cannot open camera path (no such file)");
  EXPECT_EQ(errorOf(dir_), dir_.string() + ": cannot open camera path (it is a folder)");

  const auto broken = write("broken.json", "{\"type\": \"orbit\",\n  \"Distance\": }");
  const std::string parse_error = errorOf(broken);
  EXPECT_EQ(parse_error.rfind(broken.string() + ": not valid JSON", 0), 0u) << parse_error;
  EXPECT_EQ(parse_error.find('\n'), std::string::npos) << parse_error;

  const auto wrong = write("wrong.json", R"({"type": "orbit", "FocalPoint": [0,0,0]})");
  EXPECT_EQ(errorOf(wrong).rfind(wrong.string() + ": ", 0), 0u) << errorOf(wrong);
}

}  // namespace
}  // namespace keylight
