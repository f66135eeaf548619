// Multidirectional-occlusion light volumes against analytic answers.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "analytic_scenes.h"

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(LightVolume, HomogeneousMediumFollowsBeerLambertAlongAnAxis) {
  const Volume v = test::makeVolume({33, 33, 33}, glm::dvec3(1.0), [](const glm::dvec3&) { return 1.0f; });
  const double opacity = 0.05;
  const double tau = -std::log(1.0 - opacity);
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(opacity));
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 128);
  ASSERT_EQ(grid.dims, glm::ivec3(33));
  for (double aperture : {0.0, kPi / 3}) {
    const LightVolume lv = buildLightVolume(grid, {0.0, 0.0, 1.0}, aperture);
    double worst = 0.0;
    // With a cone, light reaches nodes near the side faces through the open sides (Ill
    // rises there, as it should); the interior sees the slab only.
    const int margin = aperture > 0.0 ? 8 : 0;
    for (int z = 0; z < 33; ++z)
      for (int y = margin; y < 33 - margin; ++y)
        for (int x = margin; x < 33 - margin; ++x) {
          const double expected = std::exp(-tau * (32 - z));
          worst = std::max(worst, std::abs(lv.ill[(z * 33 + y) * 33 + x] - expected));
        }
    EXPECT_LT(worst, 1e-3) << "aperture " << aperture;
  }
}

TEST(LightVolume, HomogeneousMediumFollowsBeerLambertObliquely) {
  // Anisotropic spacing: the path length inside the medium is measured in world units.
  const glm::dvec3 spacing(1.0, 1.5, 0.75);
  const Volume v = test::makeVolume({41, 31, 49}, spacing, [](const glm::dvec3&) { return 1.0f; });
  const double opacity = 0.04;
  const double tau = -std::log(1.0 - opacity);
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(opacity));
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 128);
  const glm::dvec3 l = glm::normalize(glm::dvec3(0.4, -0.3, 1.0));
  const LightVolume lv = buildLightVolume(grid, l, 0.0);
  const glm::dvec3 top = v.boundsMax();
  int checked = 0;
  double worst = 0.0;
  for (int z = 0; z < 49; ++z)
    for (int y = 0; y < 31; ++y)
      for (int x = 0; x < 41; ++x) {
        const glm::dvec3 p = glm::dvec3(x, y, z) * spacing;
        // Distance to the top face along l; keep nodes whose light ray leaves through the
        // top face with a margin of two nodes from the side faces.
        const double t = (top.z - p.z) / l.z;
        const glm::dvec3 exit = p + t * l;
        if (exit.x > top.x - 2 * spacing.x || exit.y < 2 * spacing.y) continue;
        if (x < 1 || y > 29) continue;  // nodes on a side face the light enters through
        const double expected = std::exp(-tau * t);
        worst = std::max(worst, std::abs(lv.illuminanceAt(p) - expected));
        ++checked;
      }
  EXPECT_GT(checked, 10000);
  EXPECT_LT(worst, 1e-3);
}

// Sphere of radius 8 at height 30 above a plane whose top is z = 8.
struct SphereScene {
  static constexpr double kRadius = 8.0;
  static constexpr double kPlaneTop = 8.0;
  static inline const glm::dvec3 kCenter{40.0, 32.0, 30.0};
  Volume volume = test::sphereAbovePlane({80, 64, 48}, kCenter, kRadius, kPlaneTop);
  ClassifiedVolume classified = classifyVolume(volume, test::stepTransferFunction(1.0));
  ExtinctionGrid grid = buildExtinctionGrid(classified, 128);

  // Ill one node above the plane's top.
  float illAbovePlane(const LightVolume& lv, double x, double y) const {
    return lv.illuminanceAt({x, y, kPlaneTop + 1.0});
  }
};

TEST(LightVolume, HardShadowOfASphereLiesWhereGeometrySays) {
  const SphereScene s;
  for (double elevation_deg : {90.0, 60.0}) {
    const double theta = (90.0 - elevation_deg) * kPi / 180.0;  // from the vertical
    const glm::dvec3 l(std::sin(theta), 0.0, std::cos(theta));  // light toward +x, up
    const LightVolume lv = buildLightVolume(s.grid, l, 0.0);
    const double h = SphereScene::kCenter.z - (SphereScene::kPlaneTop + 1.0);
    // The sphere's shadow on the plane: an ellipse centred below the sphere, displaced
    // away from the light, semi-axes R / cos(theta) along x and R along y.
    const double cx = SphereScene::kCenter.x - h * std::tan(theta), cy = SphereScene::kCenter.y;
    const double ax = SphereScene::kRadius / std::cos(theta), ay = SphereScene::kRadius;
    int inside = 0, outside = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 80; ++x) {
        const double e = std::hypot((x - cx) / ax, (y - cy) / ay);
        const float ill = s.illAbovePlane(lv, x, y);
        if (e < 0.75) {
          EXPECT_LT(ill, 0.02f) << "umbra at " << x << "," << y << " elevation " << elevation_deg;
          ++inside;
        } else if (e > 1.3) {
          EXPECT_GT(ill, 0.98f) << "lit at " << x << "," << y << " elevation " << elevation_deg;
          ++outside;
        }
      }
    EXPECT_GT(inside, 50);
    EXPECT_GT(outside, 2000);
  }
}

// Width (in voxels) of the transition 0.1 < Ill < 0.9 along the x line through the
// shadow centre, light from straight above.
double penumbraWidth(const SphereScene& s, double aperture) {
  const LightVolume lv = buildLightVolume(s.grid, {0.0, 0.0, 1.0}, aperture);
  int width = 0;
  for (double x = SphereScene::kCenter.x; x < 80.0; x += 0.25) {
    const float ill = s.illAbovePlane(lv, x, SphereScene::kCenter.y);
    if (ill > 0.1f && ill < 0.9f) ++width;
  }
  return width * 0.25;
}

TEST(LightVolume, PenumbraWidensMonotonicallyWithAperture) {
  const SphereScene s;
  double previous = -1.0;
  for (double aperture_deg : {0.0, 15.0, 30.0, 60.0, 90.0}) {
    const double w = penumbraWidth(s, aperture_deg * kPi / 180.0);
    EXPECT_GT(w, previous) << "aperture " << aperture_deg;
    previous = w;
  }
  EXPECT_LT(penumbraWidth(s, 0.0), 1.5);  // hard: about one node of interpolation
}

TEST(LightVolume, SoftShadowStillDarkensTheCentre) {
  const SphereScene s;
  const LightVolume lv = buildLightVolume(s.grid, {0.0, 0.0, 1.0}, kPi / 3);
  EXPECT_LT(s.illAbovePlane(lv, SphereScene::kCenter.x, SphereScene::kCenter.y), 0.5f);
  EXPECT_GT(s.illAbovePlane(lv, 2.0, 2.0), 0.95f);
}

TEST(LightVolume, CoarserGridKeepsOpticalDepth) {
  // A thin dense sheet, finer than the light grid: the tent filter keeps its optical
  // depth, so the light below it is attenuated as through the full-resolution sheet.
  const Volume v =
      test::makeVolume({64, 64, 64}, glm::dvec3(1.0), [](const glm::dvec3& p) { return p.z == 33.0 ? 1.0f : 0.0f; });
  const double opacity = 0.5;
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(opacity));
  const LightVolume fine = buildLightVolume(buildExtinctionGrid(cv, 64), {0, 0, 1}, 0.0);
  const LightVolume coarse = buildLightVolume(buildExtinctionGrid(cv, 22), {0, 0, 1}, 0.0);
  const glm::dvec3 below(31.5, 31.5, 5.0);
  EXPECT_NEAR(fine.illuminanceAt(below), coarse.illuminanceAt(below), 0.02);
  EXPECT_LT(fine.illuminanceAt(below), 0.9f);
}

// The planner reads Ill at its view samples during the sweep (sweepShadingIlluminance)
// instead of from a stored volume; it must read the same floats. Directions along each
// axis in both senses and oblique ones, hard and soft cones, on a grid whose rows are no
// multiple of the row kernel's 16 lanes, at points inside, on the faces of and outside
// the grid.
TEST(LightVolume, TheSweptLookupEqualsTheStoredVolumesBitForBit) {
  const glm::dvec3 spacing(1.0, 1.5, 0.75);
  const Volume v = test::makeVolume({41, 31, 49}, spacing, [](const glm::dvec3& p) {
    return glm::length(p - glm::dvec3(20.0, 22.0, 18.0)) < 9.0 ? 1.0f : 0.1f;
  });
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(0.3));
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 128);
  std::vector<ViewSample> samples;
  std::uint32_t state = 12345u;
  auto uniform = [&] {
    state = state * 1664525u + 1013904223u;
    return static_cast<double>(state >> 8) / static_cast<double>(1u << 24);
  };
  const glm::dvec3 lo = v.boundsMin() - 2.0, hi = v.boundsMax() + 2.0;
  for (int i = 0; i < 6000; ++i) {
    ViewSample s{};
    s.position = glm::vec3(lo + glm::dvec3(uniform(), uniform(), uniform()) * (hi - lo));
    samples.push_back(s);
  }
  for (int i = 0; i < 8; ++i) {  // corners and face centres
    ViewSample s{};
    s.position = glm::vec3(glm::mix(v.boundsMin(), v.boundsMax(), glm::dvec3(i & 1, (i >> 1) & 1, 0.5 * (i >> 2))));
    samples.push_back(s);
  }
  const std::vector<glm::dvec3> directions = {{1, 0, 0},        {-1, 0, 0},       {0, 1, 0},
                                              {0, -1, 0},       {0, 0, 1},        {0, 0, -1},
                                              {0.4, -0.3, 1.0}, {-0.7, 0.5, 0.2}, {0.3, 0.9, -0.4}};
  for (const glm::dvec3& l : directions)
    for (double aperture : {0.0, kPi / 3, kPi / 2}) {
      const LightVolume lv = buildLightVolume(grid, l, aperture);
      const std::vector<float> swept = sweepShadingIlluminance(grid, l, aperture, 2.0, samples);
      ASSERT_EQ(swept.size(), samples.size());
      int shadowed = 0;
      for (std::size_t i = 0; i < samples.size(); ++i) {
        const float stored = lv.shadingIlluminanceAt(glm::dvec3(samples[i].position), 2.0);
        ASSERT_EQ(swept[i], stored) << "sample " << i << " direction " << l.x << "," << l.y << "," << l.z
                                    << " aperture " << aperture;
        shadowed += stored < 0.5f;
      }
      EXPECT_GT(shadowed, 100) << "the comparison must include shadowed samples";
    }
}

TEST(LightVolume, EveryInstructionSetSweepsTheScalarTargetsFloats) {
  // The cone sweep's rows and the swept lookups of each slab are Highway code dispatched
  // at run time; every target this machine runs (AVX-512, AVX2, SSE4, ...) must give
  // Highway's scalar target's floats, and those the stored volume's lookup, so that a plan
  // does not depend on the processor it ran on.
  const Volume v = test::makeVolume({37, 29, 33}, glm::dvec3(1.0, 1.25, 0.8), [](const glm::dvec3& p) {
    return glm::length(p - glm::dvec3(17.0, 15.0, 13.0)) < 8.0 ? 1.0f : 0.15f;
  });
  const ExtinctionGrid grid = buildExtinctionGrid(classifyVolume(v, test::stepTransferFunction(0.3)), 64);
  std::vector<ViewSample> samples;
  for (int i = 0; i < 2000; ++i) {
    ViewSample s{};
    const glm::dvec3 u((i * 37 % 101) / 100.0, (i * 59 % 103) / 102.0, (i * 83 % 107) / 106.0);
    s.position = glm::vec3(glm::mix(v.boundsMin(), v.boundsMax(), u));
    samples.push_back(s);
  }
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_EQ(targets.back(), HWY_SCALAR);  // the list runs from the best target to the scalar one
  EXPECT_GE(targets.size(), 2u);
  for (const glm::dvec3& l : {glm::dvec3(0.4, -0.3, 1.0), glm::dvec3(-0.7, 0.5, 0.2), glm::dvec3(0.0, 1.0, 0.0)})
    for (double aperture : {0.0, kPi / 3}) {
      hwy::SetSupportedTargetsForTest(HWY_SCALAR);
      const std::vector<float> scalar = sweepShadingIlluminance(grid, l, aperture, 2.0, samples);
      const LightVolume stored = buildLightVolume(grid, l, aperture);
      for (std::size_t i = 0; i < samples.size(); ++i)
        ASSERT_EQ(scalar[i], stored.shadingIlluminanceAt(glm::dvec3(samples[i].position), 2.0)) << "sample " << i;
      int shadowed = 0;
      for (const float ill : scalar) shadowed += ill < 0.5f;
      EXPECT_GT(shadowed, 50) << "the comparison must include shadowed samples";
      for (const std::int64_t target : targets) {
        hwy::SetSupportedTargetsForTest(target);
        const std::vector<float> swept = sweepShadingIlluminance(grid, l, aperture, 2.0, samples);
        for (std::size_t i = 0; i < samples.size(); ++i)
          ASSERT_EQ(swept[i], scalar[i]) << hwy::TargetName(target) << ", sample " << i << ", aperture " << aperture;
      }
      hwy::SetSupportedTargetsForTest(0);
    }
}

// The swept lookup stops at the last slab holding a sample: samples only in the half of
// the box that faces the light (as a planner view's surfaces do) read the same values as
// the stored volume, down to the stopping slab's upper slice.
TEST(LightVolume, TheSweptLookupThatStopsEarlyEqualsTheStoredVolume) {
  const Volume v = test::makeVolume({33, 29, 37}, glm::dvec3(1.0), [](const glm::dvec3& p) {
    return glm::length(p - glm::dvec3(16.0, 14.0, 18.0)) < 8.0 ? 1.0f : 0.05f;
  });
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(0.3));
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 64);
  for (const glm::dvec3& l : {glm::dvec3(0.2, -0.1, 1.0), glm::dvec3(-0.3, 0.2, -1.0), glm::dvec3(1.0, 0.4, 0.3)}) {
    const LightVolume lv = buildLightVolume(grid, l, kPi / 3);
    const glm::dvec3 centre = 0.5 * (v.boundsMin() + v.boundsMax());
    // Samples on planes facing the light, from well inside the lit half to the centre;
    // the last plane lies on the centre so that the stopping slab is mid-grid.
    std::vector<ViewSample> samples;
    const glm::dvec3 n = glm::normalize(l);
    const glm::dvec3 u = glm::normalize(glm::cross(n, std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0)));
    const glm::dvec3 w = glm::cross(n, u);
    for (double depth : {9.0, 5.5, 2.25, 0.0})
      for (int i = -12; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j) {
          ViewSample s{};
          s.position = glm::vec3(centre + depth * n + 0.9 * i * u + 0.9 * j * w);
          samples.push_back(s);
        }
    const std::vector<float> swept = sweepShadingIlluminance(grid, l, kPi / 3, 2.0, samples);
    int shadowed = 0;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      ASSERT_EQ(swept[i], lv.shadingIlluminanceAt(glm::dvec3(samples[i].position), 2.0)) << "sample " << i;
      shadowed += swept[i] < 0.5f;
    }
    EXPECT_GT(shadowed, 50) << "the samples nearest the centre lie in the sphere's shadow";
  }
}

TEST(LightVolume, RejectsBadArguments) {
  const Volume v = test::makeVolume({8, 8, 8}, glm::dvec3(1.0), [](const glm::dvec3&) { return 1.0f; });
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(0.1));
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 8);
  EXPECT_THROW(buildLightVolume(grid, {0, 0, 0}, 0.0), std::invalid_argument);
  EXPECT_THROW(buildLightVolume(grid, {0, 0, 1}, -0.1), std::invalid_argument);
  EXPECT_THROW(sweepShadingIlluminance(grid, {0, 0, 0}, 0.0, 2.0, {}), std::invalid_argument);
  EXPECT_THROW(buildExtinctionGrid(cv, 1), std::invalid_argument);
}

}  // namespace
}  // namespace keylight
