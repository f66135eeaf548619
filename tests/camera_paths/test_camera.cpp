// Camera, eye frame and longitude/latitude light directions.

#include <keylight/camera_paths/camera.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;

Camera makeCamera(glm::dvec3 position, glm::dvec3 focal, glm::dvec3 up, double angle = 30.0) {
  Camera c;
  c.position = position;
  c.focal_point = focal;
  c.view_up = up;
  c.view_angle_deg = angle;
  return c;
}

bool isFinite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// Orthonormal to 1e-12 and right-handed: right x up = back.
void expectOrthonormalRightHanded(const EyeFrame& f) {
  ASSERT_TRUE(isFinite(f.right) && isFinite(f.up) && isFinite(f.back));
  EXPECT_NEAR(glm::length(f.right), 1.0, 1e-12);
  EXPECT_NEAR(glm::length(f.up), 1.0, 1e-12);
  EXPECT_NEAR(glm::length(f.back), 1.0, 1e-12);
  EXPECT_NEAR(glm::dot(f.right, f.up), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(f.right, f.back), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(f.up, f.back), 0.0, 1e-12);
  expectNear(glm::cross(f.right, f.up), f.back, 1e-12);
}

TEST(LonLat, KnownDirections) {
  expectNear(eyeVectorFromLonLat({0.0, 0.0}), {0, 0, 1}, 1e-15);          // headlight
  expectNear(eyeVectorFromLonLat({0.0, kPi / 2}), {1, 0, 0}, 1e-15);      // image right
  expectNear(eyeVectorFromLonLat({kPi / 2, kPi / 2}), {0, 1, 0}, 1e-15);  // image up
  expectNear(eyeVectorFromLonLat({0.0, kPi}), {0, 0, -1}, 1e-15);         // back light
  expectNear(eyeVectorFromLonLat({kPi, kPi / 2}), {-1, 0, 0}, 1e-15);     // image left
}

TEST(LonLat, RoundTripOnGridIncludingPoles) {
  const int kLat = 24, kLon = 36;
  for (int i = 0; i <= kLat; ++i) {
    const double lat = kPi * i / kLat;  // includes both poles
    for (int j = 0; j < kLon; ++j) {
      const double lon = -kPi + 2.0 * kPi * (j + 1) / kLon;  // (-pi, pi]
      const glm::dvec3 v = eyeVectorFromLonLat({lon, lat});
      ASSERT_NEAR(glm::length(v), 1.0, 1e-15);
      const LonLat back = lonLatFromEyeVector(v);
      EXPECT_NEAR(back.lat, lat, 1e-12) << lon << " " << lat;
      if (i == 0 || i == kLat) {
        EXPECT_EQ(back.lon, 0.0) << "longitude is 0 at the poles";
      } else {
        EXPECT_NEAR(back.lon, lon, 1e-12) << lon << " " << lat;
      }
      expectNear(eyeVectorFromLonLat(back), v, 1e-12);
    }
  }
}

TEST(LonLat, RangeAndScaleInvariance) {
  // atan2(-0, -1) is -pi; the documented range is (-pi, pi].
  EXPECT_EQ(lonLatFromEyeVector({-1.0, -0.0, 0.0}).lon, kPi);
  EXPECT_EQ(lonLatFromEyeVector({0.0, 0.0, -3.0}).lat, kPi);
  EXPECT_EQ(lonLatFromEyeVector({0.0, 0.0, -3.0}).lon, 0.0);
  const LonLat a = lonLatFromEyeVector({1.0, 2.0, -0.5});
  const LonLat b = lonLatFromEyeVector({10.0, 20.0, -5.0});
  EXPECT_NEAR(a.lon, b.lon, 1e-15);
  EXPECT_NEAR(a.lat, b.lat, 1e-15);
}

TEST(EyeFrame, StandardCameras) {
  EyeFrame f = eyeFrame(makeCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}));
  expectNear(f.right, {1, 0, 0}, 1e-15);
  expectNear(f.up, {0, 1, 0}, 1e-15);
  expectNear(f.back, {0, 0, 1}, 1e-15);
  // ParaView's front view: eye on -y, z up, so image right is world +x.
  f = eyeFrame(makeCamera({0, -400, 0}, {0, 0, 0}, {0, 0, 1}));
  expectNear(f.right, {1, 0, 0}, 1e-15);
  expectNear(f.up, {0, 0, 1}, 1e-15);
  expectNear(f.back, {0, -1, 0}, 1e-15);
}

TEST(EyeFrame, OrthonormalRightHandedForRandomCameras) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  for (int n = 0; n < 500; ++n) {
    const Camera c = makeCamera({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)});
    const EyeFrame f = eyeFrame(c);
    expectOrthonormalRightHanded(f);
    expectNear(f.back, glm::normalize(c.position - c.focal_point), 1e-12);
    // Up stays on the side of the requested view-up, in the plane of it and the view.
    EXPECT_GT(glm::dot(f.up, c.view_up), 0.0);
    EXPECT_NEAR(glm::dot(f.right, c.view_up), 0.0, 1e-9 * glm::length(c.view_up));
  }
}

TEST(NormalizedCamera, OrthogonalisesAndKeepsOtherFields) {
  const Camera c = makeCamera({1, 2, 8}, {1, 2, 3}, {0, 3, 3}, 42.0);
  const Camera n = normalizedCamera(c);
  expectNear(n.view_up, {0, 1, 0}, 1e-15);
  EXPECT_EQ(n.position, c.position);
  EXPECT_EQ(n.focal_point, c.focal_point);
  EXPECT_EQ(n.view_angle_deg, c.view_angle_deg);
  // Idempotent.
  expectNear(normalizedCamera(n).view_up, n.view_up, 1e-15);
}

TEST(NormalizedCamera, ParallelViewUpFallsBackToLeastAlignedAxis) {
  const glm::dvec3 position{0, 0, 10}, focal{1, 2, 0};  // view dir mostly -z, least along x
  const glm::dvec3 dir = glm::normalize(focal - position);
  const std::vector<glm::dvec3> bad_ups = {dir, -dir, 5.0 * dir, glm::dvec3(0.0), dir + glm::dvec3(1e-13, 0, 0)};
  for (const glm::dvec3& up : bad_ups) {
    const Camera n = normalizedCamera(makeCamera(position, focal, up));
    ASSERT_TRUE(isFinite(n.view_up));
    EXPECT_NEAR(glm::length(n.view_up), 1.0, 1e-12);
    EXPECT_NEAR(glm::dot(n.view_up, dir), 0.0, 1e-12);
    // World x orthogonalised against the view direction.
    const glm::dvec3 x{1, 0, 0};
    expectNear(n.view_up, glm::normalize(x - glm::dot(x, dir) * dir), 1e-12);
    expectOrthonormalRightHanded(eyeFrame(makeCamera(position, focal, up)));
  }
}

TEST(NormalizedCamera, NearlyParallelViewUpIsKeptAccurately) {
  // 1e-6 off the view direction is above the fallback threshold: the small perpendicular
  // part must survive, and the result must still be orthonormal to full precision.
  const Camera c = makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1e-6, -1});
  const EyeFrame f = eyeFrame(c);
  expectNear(f.up, {0, 1, 0}, 1e-9);
  expectOrthonormalRightHanded(f);
}

TEST(NormalizedCamera, HugeAndTinyCoordinatesStayFinite) {
  for (double s : {1e-300, 1e300}) {
    const EyeFrame f = eyeFrame(makeCamera({s, -s, s}, {-s, s, -s}, {0, 0, s}));
    expectOrthonormalRightHanded(f);
  }
}

TEST(NormalizedCamera, RejectsInvalidCameras) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Camera> bad = {
      makeCamera({nan, 0, 1}, {0, 0, 0}, {0, 1, 0}),      makeCamera({0, 0, 1}, {0, inf, 0}, {0, 1, 0}),
      makeCamera({0, 0, 1}, {0, 0, 0}, {0, -inf, 0}),     makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, nan),
      makeCamera({3, 4, 5}, {3, 4, 5}, {0, 1, 0}),        makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 0.0),
      makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 180.0), makeCamera({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, -10.0),
  };
  for (const Camera& c : bad) {
    EXPECT_THROW(normalizedCamera(c), std::invalid_argument);
    EXPECT_THROW(eyeFrame(c), std::invalid_argument);
  }
  try {
    normalizedCamera(makeCamera({3, 4, 5}, {3, 4, 5}, {0, 1, 0}));
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("focal point"), std::string::npos) << e.what();
  }
}

TEST(EyeFrame, WorldEyeRoundTripAndHeadlight) {
  const Camera c = makeCamera({3, -7, 2}, {0.5, 1, -1}, {0.2, 0.1, 1});
  const EyeFrame f = eyeFrame(c);
  const glm::dvec3 w{0.3, -2.0, 5.0};
  expectNear(worldFromEye(f, eyeFromWorld(f, w)), w, 1e-12);
  expectNear(eyeFromWorld(f, worldFromEye(f, w)), w, 1e-12);
  // Latitude 0 points at the eye; latitude pi/2, longitude pi/2 along the image up.
  expectNear(worldFromEye(f, eyeVectorFromLonLat({0.0, 0.0})), glm::normalize(c.position - c.focal_point), 1e-12);
  expectNear(worldFromEye(f, eyeVectorFromLonLat({kPi / 2, kPi / 2})), f.up, 1e-12);
}

}  // namespace
}  // namespace keylight
