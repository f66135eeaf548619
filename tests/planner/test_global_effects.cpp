// The basis of the simplified planner (section 5, global_effects.h): its interpolation
// weights, and the two layouts (the paper's 8 directions with the "mean", and 13
// directions with the pi/3 ring kept apart) against the exact global effects.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "planner_scenes.h"

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr BasisLayout kLayouts[] = {BasisLayout::PaperMean, BasisLayout::TwoRings};

TEST(BasisWeights, AreAConvexCombinationOfAtMostThreeOrFourBases) {
  for (const BasisLayout layout : kLayouts) {
    const int count = basisCount(layout);
    const int most = layout == BasisLayout::TwoRings ? 4 : 3;
    for (int i = 0; i <= 72; ++i)
      for (int j = 0; j <= 36; ++j) {
        const LonLat d{-kPi + i * (2.0 * kPi / 72.0), j * (kPi / 2.0 / 36.0)};
        const BasisWeights b = basisWeights(d, layout);
        double sum = 0.0;
        int nonzero = 0;
        for (int k = 0; k < kMaxBasisCount; ++k) {
          ASSERT_GE(b.w[k], 0.0f);
          if (k >= count) {
            ASSERT_EQ(b.w[k], 0.0f) << basisLayoutName(layout) << " basis " << k;
          }
          sum += b.w[k];
          nonzero += b.w[k] != 0.0f;
        }
        EXPECT_NEAR(sum, 1.0, 1e-6);
        EXPECT_LE(nonzero, most);
      }
  }
}

TEST(BasisWeights, AreOneAtEachBasisDirection) {
  for (const BasisLayout layout : kLayouts) {
    const auto dirs = basisDirections(layout);
    ASSERT_EQ(static_cast<int>(dirs.size()), basisCount(layout));
    for (int k = 0; k < basisCount(layout); ++k)
      for (const LonLat& d : dirs[k]) {
        const BasisWeights b = basisWeights(d, layout);
        EXPECT_NEAR(b.w[k], 1.0f, 1e-6f) << basisLayoutName(layout) << " basis " << k;
      }
  }
  // The paper's mean stands for every direction from latitude pi/3 on.
  EXPECT_EQ(basisWeights({1.0, 1.3}, BasisLayout::PaperMean).w[7], 1.0f);
}

TEST(BasisWeights, AreContinuousAcrossTheRingsAndTheLongitudeSeam) {
  // Piecewise linear: a step of 1e-5 rad moves no weight by more than a few 1e-5.
  const double h = 1e-5;
  for (const BasisLayout layout : kLayouts)
    for (const LonLat d : {LonLat{0.4, kPi / 6.0}, LonLat{2.0, kPi / 3.0}, LonLat{kPi, 0.7}, LonLat{-kPi, 0.9},
                           LonLat{kPi / 3.0, 0.8}}) {
      const BasisWeights a = basisWeights({d.lon - h, d.lat - h}, layout);
      const BasisWeights b = basisWeights({d.lon + h, d.lat + h}, layout);
      for (int k = 0; k < kMaxBasisCount; ++k) EXPECT_NEAR(a.w[k], b.w[k], 1e-4f) << basisLayoutName(layout) << k;
    }
}

TEST(BasisLayout, NamesRoundTripAndUnknownNamesThrow) {
  for (const BasisLayout layout : kLayouts) EXPECT_EQ(basisLayoutFromName(basisLayoutName(layout)), layout);
  EXPECT_THROW(basisLayoutFromName("mean"), std::invalid_argument);
}

// A sphere over a plane seen obliquely: Ill depends on the light's longitude through the
// cast shadow, so a basis that averages over longitude loses something.
// The bases here use the render cone (basis_aperture = aperture), so that the layouts'
// tests compare interpolation alone; the basis cone has its own test below.
struct ShadowScene : test::ObliqueShadowScene {
  LightingModel matched = matchedCone(model);
  BasisIlluminance paper = basisIlluminance(view, matched, BasisLayout::PaperMean);
  BasisIlluminance rings = basisIlluminance(view, matched, BasisLayout::TwoRings);
  ShadowScene() : test::ObliqueShadowScene(64) {}
  static LightingModel matchedCone(LightingModel m) {
    m.basis_aperture = m.cone_aperture;
    return m;
  }
  std::vector<float> exact(LonLat d) const {
    return accurateIlluminance(view, model, worldFromEye(view.frame, eyeVectorFromLonLat(d)));
  }
};

const ShadowScene& scene() {
  static const ShadowScene s;
  return s;
}

double meanAbsDifference(const std::vector<float>& a, const std::vector<float>& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += std::abs(static_cast<double>(a[i]) - b[i]);
  return sum / static_cast<double>(a.size());
}

TEST(BasisIlluminance, TheLayoutsShareTheirVolumesAndThePaperMeanIsTheRingsMean) {
  const ShadowScene& s = scene();
  ASSERT_EQ(s.paper.count(), 8);
  ASSERT_EQ(s.rings.count(), 13);
  for (int k = 0; k < 7; ++k) EXPECT_EQ(s.paper.ill[k], s.rings.ill[k]) << k;
  const std::size_t n = s.paper.ill[7].size();
  ASSERT_GT(n, 0u);
  for (std::size_t i = 0; i < n; ++i) {
    double mean = 0.0;
    for (int k = 7; k < 13; ++k) mean += s.rings.ill[k][i] / 6.0f;
    ASSERT_NEAR(s.paper.ill[7][i], mean, 1e-5) << i;
  }
  // Below pi/6 both layouts blend the same bases with the same weights.
  EXPECT_EQ(interpolatedIlluminance(s.paper, {0.7, 0.3}), interpolatedIlluminance(s.rings, {0.7, 0.3}));
}

TEST(BasisIlluminance, TwoRingsIsExactOnThePiOverThreeRing) {
  const ShadowScene& s = scene();
  for (int k = 0; k < 6; ++k) {
    const LonLat d{k * kPi / 3.0, kPi / 3.0};
    // Exact up to the rounding of the longitude's position on the ring (k = 5).
    const std::vector<float> a = interpolatedIlluminance(s.rings, d), b = s.exact(d);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], 1e-6f) << k << " sample " << i;
  }
}

TEST(BasisIlluminance, TwoRingsFollowsTheCastShadowAboveThePiOverSixRing) {
  // At latitude 50 deg, light from the side: the mean of the pi/3 ring puts the sphere's
  // shadow on every side at once; the two rings keep it on the far side of the light.
  const ShadowScene& s = scene();
  for (const LonLat d : {LonLat{0.5, 50.0 * kPi / 180.0}, LonLat{2.0, 55.0 * kPi / 180.0}}) {
    const std::vector<float> exact = s.exact(d);
    const double paper = meanAbsDifference(interpolatedIlluminance(s.paper, d), exact);
    const double rings = meanAbsDifference(interpolatedIlluminance(s.rings, d), exact);
    EXPECT_LT(rings, 0.7 * paper) << "lon " << d.lon << ": two rings " << rings << ", paper " << paper;
  }
}

TEST(BasisIlluminance, TheBasisVolumesUseTheBasisConeAndTheAccurateOnesTheRenderCone) {
  const ShadowScene& s = scene();
  ASSERT_NE(s.model.basis_aperture, s.model.cone_aperture);  // the default planner cone is wider
  const BasisIlluminance wide = basisIlluminance(s.view, s.model, BasisLayout::TwoRings);
  LightingModel wide_render = s.model;
  wide_render.cone_aperture = s.model.basis_aperture;
  // Basis 8 is the direction (pi/3, pi/3): exactly the light volume of the basis cone.
  const LonLat d{kPi / 3.0, kPi / 3.0};
  const glm::dvec3 l = worldFromEye(s.view.frame, eyeVectorFromLonLat(d));
  EXPECT_EQ(wide.ill[8], accurateIlluminance(s.view, wide_render, l));
  // The accurate planner renders with the render cone whatever the basis cone.
  EXPECT_EQ(accurateIlluminance(s.view, s.model, l), accurateIlluminance(s.view, s.matched, l));
  // And the cone matters here: the sphere's cast shadow is softer under the wider cone.
  EXPECT_GT(meanAbsDifference(wide.ill[8], s.rings.ill[8]), 1e-3);
}

}  // namespace
}  // namespace keylight
