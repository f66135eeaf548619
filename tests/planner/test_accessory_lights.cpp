// Fill and detail lights (sections 4.2, 4.3): the stop rules and the perceptibility terms.

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/objectives.h>
#include <keylight/planner/perception.h>
#include <keylight/render/classified_volume.h>

#include <gtest/gtest.h>
#include <hwy/targets.h>
#include <tbb/global_control.h>

#include <cstdint>
#include <numbers>
#include <vector>

#include "analytic_scenes.h"
#include "reference_planner.h"

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;

// A sphere above a plane seen obliquely, lit from the side: cast and attached shadows.
struct Scene {
  Volume volume = test::sphereAbovePlane({48, 48, 40}, {24.0, 24.0, 22.0}, 7.0, 7.0);
  ClassifiedVolume classified = classifyVolume(volume, test::stepTransferFunction(0.95));
  ExtinctionGrid grid = buildExtinctionGrid(classified, 48);
  ViewContext view;
  LightingModel model{&grid, kPi / 3, 2.0};
  Light key{{0.3, 50.0 * kPi / 180.0}, 1.0, LightRole::Key};
  Scene() {
    Camera camera;
    camera.focal_point = {24.0, 24.0, 14.0};
    camera.position = camera.focal_point + 180.0 * glm::normalize(glm::dvec3(0.0, -0.7, 1.0));
    camera.view_up = {0.0, 0.0, 1.0};
    camera.view_angle_deg = 20.0;
    view = makeViewContext(classified, camera, ViewContextSettings{48, 48, 0.5, 1.5});
  }
  IlluminanceSource source() const {
    return
        [this](LonLat d) { return accurateIlluminance(view, model, worldFromEye(view.frame, eyeVectorFromLonLat(d))); };
  }
  std::vector<float> keyIll() const { return source()(key.direction); }
};

TEST(AccessoryLights, StopRulesStop) {
  const Scene scene;
  const std::vector<float> key_ill = scene.keyIll();
  const SphericalGrid grid = accessoryLightGrid(2);
  AccessoryOptions options;
  options.min_gain = 1e9;  // no light can gain that much
  AccessoryResult r = planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), grid, options);
  EXPECT_TRUE(r.fills.empty());
  EXPECT_TRUE(r.details.empty());
  options.min_strength = -1.0;  // only the gain can stop the fill stage now
  r = planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), grid, options);
  EXPECT_TRUE(r.fills.empty());
  EXPECT_EQ(r.fill_stop, AccessoryStop::Gain);
  EXPECT_GE(r.fill_rejected.terms.value, 0.0);  // the candidate it turned down
  options = AccessoryOptions{};
  options.min_strength = 1.01;  // no correlation reaches it
  r = planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), grid, options);
  EXPECT_TRUE(r.fills.empty());
  EXPECT_TRUE(r.details.empty());
  EXPECT_EQ(r.fill_stop, AccessoryStop::Strength);
  EXPECT_LT(r.fill_rejected.terms.strength, 1.01);
  options = AccessoryOptions{};
  options.min_gain = -1.0;  // every candidate "gains": only the count limits stop it
  options.min_strength = -1.0;
  options.max_fill_lights = 2;
  options.max_detail_lights = 1;
  r = planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), grid, options);
  EXPECT_EQ(r.fills.size(), 2u);
  EXPECT_EQ(r.fill_stop, AccessoryStop::MaxLights);
  EXPECT_LT(r.fill_rejected.terms.value, 0.0);  // none turned down
  EXPECT_LE(r.details.size(), 1u);
}

TEST(AccessoryLights, AddedLightsImproveTheirObjectiveAndKeepTheirRoles) {
  const Scene scene;
  const std::vector<float> key_ill = scene.keyIll();
  const AccessoryResult r =
      planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), accessoryLightGrid(3), AccessoryOptions{});
  double previous = r.fill_without.value;
  for (const auto& f : r.fills) {
    EXPECT_EQ(f.light.role, LightRole::Fill);
    EXPECT_GE(f.terms.strength, 0.4);
    EXPECT_GT(f.terms.value, previous);
    EXPECT_LE(f.light.intensity, 0.5 + 1e-12);
    previous = f.terms.value;
  }
  previous = r.detail_without.value;
  for (const auto& d : r.details) {
    EXPECT_EQ(d.light.role, LightRole::Detail);
    EXPECT_GT(d.terms.value, previous);
    previous = d.terms.value;
  }
}

TEST(AccessoryLights, FillPerceptibilityAveragesOverTheChosenScope) {
  // Eq. 13 with the key alone: the visibility-weighted mean of Ill8 / dIll(Ill8) (Eq. 2
  // with Ill for L) over every visible sample (View, the paper's sum) or over Eq. 12's
  // scope, Ill_key < shadow_threshold (Shadowed). Computed here from perception.h; the
  // planner tabulates x / dL(x), to 4e-4 relative at worst (just above the 8-bit floor).
  const Scene scene;
  const std::vector<float> key_ill = scene.keyIll();
  double num_view = 0.0, den_view = 0.0, num_scope = 0.0, den_scope = 0.0;
  int in_scope = 0, outside = 0;
  for (std::size_t k = 0; k < scene.view.samples.samples.size(); ++k) {
    const double vis = scene.view.samples.samples[k].visibility;
    if (vis < 1e-4) continue;
    const double x8 = perceivedLuminance8(key_ill[k]);
    const double p = vis * x8 / justNoticeableDifference(x8);
    num_view += p, den_view += vis;
    if (key_ill[k] < 0.2f)
      num_scope += p, den_scope += vis, ++in_scope;
    else
      ++outside;
  }
  ASSERT_GT(in_scope, 20) << "the sphere must cast a shadow on the plane";
  ASSERT_GT(outside, 20);
  for (FillPerceptibilityScope scope : {FillPerceptibilityScope::View, FillPerceptibilityScope::Shadowed}) {
    AccessoryOptions options;
    options.fill_perceptibility_scope = scope;
    options.max_fill_lights = 0;
    options.max_detail_lights = 0;
    const AccessoryResult r =
        planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), accessoryLightGrid(2), options);
    const double expected = scope == FillPerceptibilityScope::View ? num_view / den_view : num_scope / den_scope;
    EXPECT_NEAR(r.fill_without.perceptibility, expected, 4e-4 * expected) << fillPerceptibilityScopeName(scope);
    EXPECT_EQ(r.fill_without.strength, 1.0);  // Ill_after = Ill_key: a perfect correlation
  }
  // The scope holds the darkest samples, so its mean perceptibility is the lower one.
  EXPECT_LT(num_scope / den_scope, 0.5 * num_view / den_view);
  EXPECT_EQ(fillPerceptibilityScopeFromName(fillPerceptibilityScopeName(FillPerceptibilityScope::Shadowed)),
            FillPerceptibilityScope::Shadowed);
  EXPECT_THROW(fillPerceptibilityScopeFromName("pixels"), std::invalid_argument);
}

TEST(AccessoryLights, AFillNoDarkerThanTheKeyNeverLowersPerceptibility) {
  // P_fill is measured on the normalised Ill_after = (Ill_key + I Ill_f) / (1 + I); a fill
  // whose Ill is at least the key's at every sample raises Ill_after everywhere, so P_fill
  // cannot fall, whatever its intensity. The fill's Ill here is the key's raised by a
  // direction-dependent amount (and capped at 1), so the precondition holds exactly.
  const Scene scene;
  const std::vector<float> key_ill = scene.keyIll();
  const IlluminanceSource brighter = [&](LonLat d) {
    std::vector<float> ill = key_ill;
    for (float& x : ill) x = std::min(1.0f, x + 0.3f * static_cast<float>(std::cos(d.lat)));
    return ill;
  };
  for (double intensity : {0.125, 0.25, 0.5}) {
    AccessoryOptions options;
    options.fill_intensities = {intensity};
    options.min_gain = -1.0;
    options.min_strength = -1.0;
    options.max_fill_lights = 1;
    options.max_detail_lights = 0;
    const AccessoryResult r =
        planAccessoryLights(scene.view, scene.key, key_ill, brighter, accessoryLightGrid(2), options);
    ASSERT_EQ(r.fills.size(), 1u);
    EXPECT_GE(r.fills[0].terms.perceptibility, r.fill_without.perceptibility) << "intensity " << intensity;
  }
}

TEST(AccessoryLights, SameRigWhateverTheThreadCount) {
  const Scene scene;
  const std::vector<float> key_ill = scene.keyIll();
  const BasisIlluminance basis = basisIlluminance(scene.view, scene.model);
  std::vector<AccessoryResult> results;
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    results.push_back(
        planAccessoryLightsSimplified(scene.view, basis, scene.key, accessoryLightGrid(3), AccessoryOptions{}));
  }
  ASSERT_EQ(results[0].fills.size(), results[1].fills.size());
  ASSERT_EQ(results[0].details.size(), results[1].details.size());
  for (std::size_t i = 0; i < results[0].fills.size(); ++i) {
    EXPECT_EQ(results[0].fills[i].light.direction.lon, results[1].fills[i].light.direction.lon);
    EXPECT_EQ(results[0].fills[i].terms.value, results[1].fills[i].terms.value);
  }
  for (std::size_t i = 0; i < results[0].details.size(); ++i)
    EXPECT_EQ(results[0].details[i].terms.value, results[1].details[i].terms.value);
}

}  // namespace
}  // namespace keylight

namespace keylight {
namespace {

TEST(AccessoryLights, FastSearchEqualsTheReferenceEvaluation) {
  // The accessory search's speed-ups (the candidate terms of four intensities side by
  // side, the Pearson parts shared by every candidate, the cached detail candidates) must
  // give the same lights and the same terms, bit for bit, as the straightforward
  // evaluation of every candidate: for both planners, with the default intensity set and
  // one of five (a last group of one), and a gain rule loose enough that both stages
  // place lights.
  const Scene scene;
  const BasisIlluminance basis = basisIlluminance(scene.view, scene.model);
  const std::vector<float> key_ill = scene.keyIll();
  auto expectSameStep = [](const AccessoryStep& a, const AccessoryStep& b, const char* what) {
    EXPECT_EQ(a.light.direction.lon, b.light.direction.lon) << what;
    EXPECT_EQ(a.light.direction.lat, b.light.direction.lat) << what;
    EXPECT_EQ(a.light.intensity, b.light.intensity) << what;
    EXPECT_EQ(a.terms.strength, b.terms.strength) << what;
    EXPECT_EQ(a.terms.perceptibility, b.terms.perceptibility) << what;
    EXPECT_EQ(a.terms.value, b.terms.value) << what;
  };
  AccessoryOptions loose;
  loose.min_gain = -1e9;
  loose.min_strength = -1.0;
  loose.shadow_threshold = 0.9;
  AccessoryOptions five;
  five.fill_intensities = five.detail_intensities = {0.1, 0.2, 0.3, 0.4, 0.5};
  AccessoryOptions shadowed = loose;  // P_fill over Eq. 12's scope: the lane loop's other index set
  shadowed.shadow_threshold = 0.5;
  shadowed.fill_perceptibility_scope = FillPerceptibilityScope::Shadowed;
  // The lane loops on every instruction set this machine runs (Highway's targets), each
  // against the one reference.
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  std::size_t placed = 0;
  for (AccessoryOptions options : {AccessoryOptions{}, five, loose, shadowed}) {
    for (bool accurate : {false, true}) {
      const SphericalGrid grid = accessoryLightGrid(3);
      const AccessoryResult ref =
          accurate ? planAccessoryLightsReference(scene.view, scene.key, key_ill, scene.source(), grid, options)
                   : planAccessoryLightsSimplifiedReference(scene.view, basis, scene.key, grid, options);
      for (const std::int64_t target : targets) {
        SCOPED_TRACE(hwy::TargetName(target));
        hwy::SetSupportedTargetsForTest(target);
        const AccessoryResult fast =
            accurate ? planAccessoryLights(scene.view, scene.key, key_ill, scene.source(), grid, options)
                     : planAccessoryLightsSimplified(scene.view, basis, scene.key, grid, options);
        hwy::SetSupportedTargetsForTest(0);
        ASSERT_EQ(fast.fills.size(), ref.fills.size());
        ASSERT_EQ(fast.details.size(), ref.details.size());
        placed += fast.fills.size() + fast.details.size();
        for (std::size_t i = 0; i < fast.fills.size(); ++i) expectSameStep(fast.fills[i], ref.fills[i], "fill");
        for (std::size_t i = 0; i < fast.details.size(); ++i) expectSameStep(fast.details[i], ref.details[i], "detail");
        EXPECT_EQ(fast.fill_stop, ref.fill_stop);
        expectSameStep(fast.fill_rejected, ref.fill_rejected, "rejected fill");
        EXPECT_EQ(fast.fill_without.value, ref.fill_without.value);
        EXPECT_EQ(fast.detail_without.value, ref.detail_without.value);
      }
    }
  }
  EXPECT_GT(placed, 6u);
}

}  // namespace
}  // namespace keylight

namespace keylight {
namespace {

TEST(AccessoryLights, NoStageUsesOneDirectionTwice) {
  // With every gain accepted the stages add lights up to their limits; each light must
  // point somewhere new (the latitude-0 row counts as one direction, the headlight).
  const Scene scene;
  const BasisIlluminance basis = basisIlluminance(scene.view, scene.model);
  AccessoryOptions options;
  options.min_gain = -1e9;  // any candidate, even one with a negative S, is accepted
  options.min_strength = -1.0;
  options.max_fill_lights = 6;
  options.max_detail_lights = 6;
  options.shadow_threshold = 0.9;  // Eq. 12 over most elements, so S_fill is defined
  const SphericalGrid grid = accessoryLightGrid(2);
  for (bool reference : {false, true}) {
    const AccessoryResult r = reference
                                  ? planAccessoryLightsSimplifiedReference(scene.view, basis, scene.key, grid, options)
                                  : planAccessoryLightsSimplified(scene.view, basis, scene.key, grid, options);
    for (const auto* stage : {&r.fills, &r.details}) {
      EXPECT_EQ(stage->size(), 6u);
      for (std::size_t a = 0; a < stage->size(); ++a)
        for (std::size_t b = a + 1; b < stage->size(); ++b) {
          const glm::dvec3 u = eyeVectorFromLonLat((*stage)[a].light.direction);
          const glm::dvec3 v = eyeVectorFromLonLat((*stage)[b].light.direction);
          EXPECT_LT(glm::dot(u, v), 1.0 - 1e-9) << a << " " << b;
        }
    }
  }
}

}  // namespace
}  // namespace keylight
