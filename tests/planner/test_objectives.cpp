// Perception objectives on analytic scenes with known behaviour.

#include <keylight/planner/key_objective.h>
#include <keylight/planner/objectives.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/ray_caster.h>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "analytic_scenes.h"
#include "reference_planner.h"

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Perception, JustNoticeableDifferenceFollowsEq2) {
  // log10(dL / L) = 1 - 3/8 log10 L.
  for (double L : {1.0, 10.0, 100.0, 256.0}) {
    EXPECT_NEAR(std::log10(justNoticeableDifference(L) / L), 1.0 - 0.375 * std::log10(L), 1e-12);
  }
  EXPECT_EQ(justNoticeableDifference(0.2), justNoticeableDifference(1.0));  // clamped to [1, 256]
  EXPECT_EQ(perceivedLuminance8(2.0), 256.0);
}

TEST(Perception, LocalShapeWeightVanishesUnderAHeadlightOnAFacingSurface) {
  const glm::dvec3 n(0, 0, 1), v(0, 0, 1);
  const LocalShapeReading literal{false, false, 0.05};
  EXPECT_NEAR(localShapeWeight(tangentAngles(n, v, v), literal), 0.0, 1e-12);  // sin a_ln = 0
  // Tilting the light raises w_l with |sin a_ln| (facing surface: the root is 1).
  double previous = 0.0;
  for (double lat : {0.2, 0.5, 0.8, 1.1}) {
    const glm::dvec3 l(std::sin(lat), 0.0, std::cos(lat));
    const double w = localShapeWeight(tangentAngles(n, l, v), literal);
    EXPECT_NEAR(w, std::sin(lat), 1e-9);
    EXPECT_GT(w, previous);
    previous = w;
  }
}

TEST(Perception, ReadingsHandleSilhouettesAndAttachedShadow) {
  // A surface seen almost edge-on: the literal 1 / cos a_vn factor blows up (up to the
  // clamp); the tangent-plane reading stays bounded by |sin a_ln|.
  const glm::dvec3 n(1, 0, 0), v = glm::normalize(glm::dvec3(0.02, 0, 1)), l = glm::normalize(glm::dvec3(1, 1, 1));
  const TangentAngles a = tangentAngles(n, l, v);
  const double literal = localShapeWeight(a, {false, false, 0.05});
  const double tangent = localShapeWeight(a, {false, true, 0.05});
  EXPECT_GT(literal, 5.0 * a.sin_ln);
  EXPECT_LE(tangent, a.sin_ln + 1e-12);
  // Attached shadow: light behind the surface.
  const TangentAngles behind = tangentAngles(n, glm::normalize(glm::dvec3(-1, 1, 0)), v);
  EXPECT_EQ(localShapeWeight(behind, {true, true, 0.05}), 0.0);
  EXPECT_GT(localShapeWeight(behind, {false, true, 0.05}), 0.0);
}

TEST(Perception, ClosedFormWeightOnTheViewAxisMatchesEq6) {
  // localShapeWeightViewAxis is Eq. 6 with v = (0, 0, 1) in closed form; compare with the
  // geometric construction for many normals and lights, both readings.
  std::srand(7);
  auto unit = [] {
    glm::dvec3 u;
    do u = glm::dvec3(std::rand(), std::rand(), std::rand()) / static_cast<double>(RAND_MAX) * 2.0 - 1.0;
    while (glm::length(u) < 0.1 || glm::length(u) > 1.0);
    return glm::normalize(u);
  };
  const glm::dvec3 v(0, 0, 1);
  for (const LocalShapeReading& r : {LocalShapeReading{}, LocalShapeReading{false, false, 0.05},
                                     LocalShapeReading{true, false, 0.05}, LocalShapeReading{false, true, 0.05}}) {
    for (int i = 0; i < 2000; ++i) {
      const glm::dvec3 n = unit(), l = unit();
      EXPECT_NEAR(localShapeWeightViewAxis(n, l, r), localShapeWeight(tangentAngles(n, l, v), r), 1e-9);
    }
  }
}

// An opaque bumpy surface z = h(x, y) seen head-on from above.
struct BumpyScene {
  Volume volume = test::makeVolume({64, 64, 40}, glm::dvec3(1.0), [](const glm::dvec3& p) {
    const double h = 16.0 + 0.8 * std::sin(2 * kPi * p.x / 16.0) * std::sin(2 * kPi * p.y / 16.0);
    return static_cast<float>(std::clamp(0.5 + 0.5 * (h - p.z), 0.0, 1.0));
  });
  ClassifiedVolume classified = classifyVolume(volume, test::stepTransferFunction(0.95));
  ExtinctionGrid grid = buildExtinctionGrid(classified, 64);
  Camera camera;
  RenderResult view;
  BumpyScene() {
    camera.focal_point = volume.center();
    camera.position = volume.center() + glm::dvec3(0.0, 0.0, 300.0);
    camera.view_up = {0.0, 1.0, 0.0};
    camera.view_angle_deg = 10.0;
    RayCastSettings rs;
    rs.width = rs.height = 64;
    rs.collect_samples = true;
    view = renderVolume(classified, camera, {{lightPreset("headlight")[0], nullptr}}, rs, LightingSettings{});
  }
  double localShape(double lon, double lat, JndReading jnd, const LocalShapeReading& reading) const {
    const glm::dvec3 l = worldLightDirection(camera, {lon, lat});
    const LightVolume lv = buildLightVolume(grid, l, kPi / 3);
    const std::vector<float> ill = sampleIlluminance(*view.samples, lv, 2.0);
    return localShapePerception(*view.samples, ill, l, camera.position, jnd, reading);
  }
};

TEST(Objectives, LocalShapeIsNearZeroUnderAHeadlightAndGrowsWithLatitude) {
  const BumpyScene scene;
  for (const JndReading jnd : {JndReading::PerPixel, JndReading::PerSample}) {
    for (const LocalShapeReading& reading : {LocalShapeReading{}, LocalShapeReading{false, false, 0.05}}) {
      std::vector<double> c;
      for (double lat_deg : {0.0, 15.0, 30.0, 45.0})
        c.push_back(scene.localShape(0.3, lat_deg * kPi / 180.0, jnd, reading));
      EXPECT_LT(c[0], 0.35 * c[3]);
      for (std::size_t i = 1; i < c.size(); ++i) EXPECT_GT(c[i], c[i - 1]) << "latitude step " << i;
    }
  }
}

TEST(Objectives, LocalShapeRejectsMismatchedInputs) {
  const BumpyScene scene;
  std::vector<float> too_short(3, 1.0f);
  EXPECT_THROW(
      localShapePerception(*scene.view.samples, too_short, {0, 0, 1}, scene.camera.position, JndReading::PerPixel, {}),
      std::invalid_argument);
}

}  // namespace
}  // namespace keylight

namespace keylight {
namespace {

// A sphere above a plane, seen obliquely from above: a cast shadow is visible only when
// the light comes from the side.
struct ShadowScene {
  Volume volume = test::sphereAbovePlane({64, 64, 48}, {32.0, 32.0, 26.0}, 8.0, 8.0);
  ClassifiedVolume classified = classifyVolume(volume, test::stepTransferFunction(0.95));
  ExtinctionGrid grid = buildExtinctionGrid(classified, 64);
  ViewContext view;
  ShadowScene() {
    view = makeViewContext(classified, test::obliqueShadowSceneCamera(), ViewContextSettings{96, 96, 0.5, 1.5});
  }
  KeyLightTerms terms(double lon_deg, double lat_deg, const KeyObjectiveOptions& options) const {
    const glm::dvec3 l = worldLightDirection(view.camera, {lon_deg * kPi / 180.0, lat_deg * kPi / 180.0});
    const LightVolume lv = buildLightVolume(grid, l, kPi / 3);
    const std::vector<float> ill = sampleIlluminance(view.samples, lv, 2.0);
    return evaluateKeyLight(view, ill, l, options);
  }
};

TEST(Objectives, ShadowTermFavoursASideLightOverTheHeadlight) {
  const ShadowScene scene;
  const KeyLightTerms head = scene.terms(0.0, 0.0, KeyObjectiveOptions::defaults());
  const KeyLightTerms side = scene.terms(0.0, 45.0, KeyObjectiveOptions::defaults());
  EXPECT_GT(side.shadow_pairs, 20);
  EXPECT_GT(side.shadow, head.shadow + 0.2);
  EXPECT_LE(side.shadow, 1.0);
  // The term varies with the light direction (a reading that makes it constant is of no
  // use; docs/objectives.md, reading 4 (perceived shadow pairs)).
  const KeyLightTerms other = scene.terms(90.0, 30.0, KeyObjectiveOptions::defaults());
  EXPECT_NE(other.shadow, side.shadow);
}

TEST(Objectives, AerialTermIsZeroForAnOpaqueSceneAndPositiveBehindATranslucentSlab) {
  const ShadowScene opaque;
  const KeyLightTerms t = opaque.terms(30.0, 30.0, KeyObjectiveOptions::defaults());
  EXPECT_EQ(t.aerial_pixels, 0);
  EXPECT_EQ(t.aerial, 0.0);

  // An opaque floor under a translucent wedge (thicker toward +x), seen from above: the
  // deeper the translucent material in front, the more the floor's contrast drops.
  const Volume v = test::makeVolume({64, 64, 48}, glm::dvec3(1.0), [](const glm::dvec3& p) {
    if (p.z <= 10.0) return 1.0f;
    const double top = 24.0 + 16.0 * p.x / 63.0;
    return (p.z >= 18.0 && p.z <= top) ? 0.3f : 0.0f;
  });
  TransferFunction tf = test::stepTransferFunction(0.95);
  tf.opacity = {{0.0, 0.0, 0.5, 0.0},
                {0.25, 0.0, 0.5, 0.0},
                {0.3, 0.04, 0.5, 0.0},
                {0.35, 0.04, 0.5, 0.0},
                {0.9, 0.95, 0.5, 0.0}};
  const ClassifiedVolume cv = classifyVolume(v, tf);
  Camera camera;
  camera.focal_point = {32.0, 32.0, 20.0};
  camera.position = {32.0, 32.0, 260.0};
  camera.view_up = {0.0, 1.0, 0.0};
  camera.view_angle_deg = 12.0;
  const ViewContext view = makeViewContext(cv, camera, ViewContextSettings{64, 64, 0.5, 1.5});
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 64);
  const glm::dvec3 l = worldLightDirection(camera, {0.5, 0.6});
  const LightVolume lv = buildLightVolume(grid, l, kPi / 3);
  const std::vector<float> ill = sampleIlluminance(view.samples, lv, 2.0);
  int pixels = 0;
  const double aerial = aerialPerception(view, ill, l, KeyObjectiveOptions::defaults(), &pixels);
  EXPECT_GT(pixels, 100);
  EXPECT_GT(aerial, 0.3);
  // The layers makeViewContext stores are the ones the term would compute itself, for both
  // readings of the layer.
  ViewContext bare = view;
  bare.aerial_layers = {};
  bare.has_aerial_layers = false;
  for (const bool translucent_only : {true, false}) {
    KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
    options.aerial_translucent_only = translucent_only;
    int stored_pixels = 0, bare_pixels = 0;
    EXPECT_EQ(aerialPerception(view, ill, l, options, &stored_pixels),
              aerialPerception(bare, ill, l, options, &bare_pixels))
        << translucent_only;
    EXPECT_EQ(stored_pixels, bare_pixels);
  }
}

TEST(Objectives, KeyObjectiveCombinesTheTermsAsEq3) {
  const ShadowScene scene;
  KeyObjectiveOptions options;
  options.alpha = 0.25;
  const KeyLightTerms t = scene.terms(20.0, 40.0, options);
  EXPECT_NEAR(t.key, t.local * (0.25 * t.shadow + 0.75 * t.aerial), 1e-9 * std::abs(t.key) + 1e-12);
  EXPECT_GT(t.local, 0.0);
}

}  // namespace
}  // namespace keylight

#include <keylight/planner/key_search.h>

#include <tbb/global_control.h>

namespace keylight {
namespace {

TEST(KeySearch, ShadowOptimumOfASphereOverAPlaneIsAwayFromTheHeadlight) {
  const ShadowScene scene;
  const LightingModel model{&scene.grid, kPi / 3, 2.0};
  const KeySlice slice =
      searchKeyLight(scene.view, model, keyLightGrid(3), KeyObjectiveOptions::defaults(), SearchMode::Accurate);
  int best_shadow = 0;
  for (int i = 0; i < slice.grid.size(); ++i)
    if (slice.terms[i].shadow > slice.terms[best_shadow].shadow) best_shadow = i;
  EXPECT_GT(slice.grid.node(best_shadow).lat, 0.2);
  EXPECT_GT(slice.grid.node(slice.best).lat, 0.0);  // C_key's optimum is not the headlight either
}

TEST(KeySearch, SimplifiedAgreesWithAccurateOnAnAnalyticScene) {
  // The simplified planner (13 basis light volumes, normal table, depth buffer) must pick
  // a direction whose accurate objective is close to the accurate maximum.
  const ShadowScene scene;
  const LightingModel model{&scene.grid, kPi / 3, 2.0};
  const SphericalGrid grid = keyLightGrid(3);
  const KeySlice accurate =
      searchKeyLight(scene.view, model, grid, KeyObjectiveOptions::defaults(), SearchMode::Accurate);
  const KeySlice simplified =
      searchKeyLight(scene.view, model, grid, KeyObjectiveOptions::defaults(), SearchMode::Simplified);
  const double regret = 1.0 - accurate.value[simplified.best] / accurate.value[accurate.best];
  EXPECT_LT(regret, 0.05);  // measured 0.0006 (grid n = 3)
  // Same inputs, same slice, whatever the thread count.
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    const KeySlice again =
        searchKeyLight(scene.view, model, grid, KeyObjectiveOptions::defaults(), SearchMode::Simplified);
    EXPECT_EQ(again.value, simplified.value) << threads << " threads";
    const KeySlice again_accurate =
        searchKeyLight(scene.view, model, grid, KeyObjectiveOptions::defaults(), SearchMode::Accurate);
    EXPECT_EQ(again_accurate.value, accurate.value) << threads << " threads";
  }
}

}  // namespace
}  // namespace keylight

#include <keylight/planner/simplified_evaluator.h>

#include <hwy/targets.h>

namespace keylight {
namespace {

TEST(KeySearch, FastSimplifiedEvaluationEqualsTheReferenceBitForBit) {
  // The speed-ups of the simplified key search (early-stopping shadow march, the march in
  // vector lanes, one evaluation per distinct node) must not change a single value: they
  // are checked against the straightforward evaluation, the lanes on every instruction
  // set this machine runs (AVX-512, AVX2, SSE4, ..., Highway's scalar target).
  const ShadowScene scene;
  const LightingModel model{&scene.grid, kPi / 3, 2.0};
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  const SphericalGrid grid = keyLightGrid(4);
  SimplifiedEvaluator evaluator(scene.view, model, options);
  std::vector<KeyLightTerms> ref(grid.size());
  for (int i = 0; i < grid.size(); ++i) ref[i] = evaluateSimplifiedReference(evaluator, grid.node(i));
  auto expectReference = [&](const std::string& march) {
    int with_pairs = 0;
    for (int i = 0; i < grid.size(); ++i) {
      const KeyLightTerms fast = evaluator.evaluate(grid.node(i));
      ASSERT_EQ(fast.key, ref[i].key) << "node " << i << ", march " << march;
      ASSERT_EQ(fast.shadow, ref[i].shadow) << "node " << i << ", march " << march;
      ASSERT_EQ(fast.aerial, ref[i].aerial) << "node " << i;
      ASSERT_EQ(fast.local, ref[i].local) << "node " << i;
      ASSERT_EQ(fast.shadow_pairs, ref[i].shadow_pairs) << "node " << i << ", march " << march;
      with_pairs += fast.shadow_pairs > 0;
    }
    EXPECT_GT(with_pairs, grid.size() / 4);  // the comparison exercised the shadow march
  };
  evaluator.setVectorMarch(false);
  expectReference("ray by ray");
  evaluator.setVectorMarch(true);
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  EXPECT_GE(targets.size(), 2u);  // at least a vector target and the scalar one
  for (const std::int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    expectReference(hwy::TargetName(target));
  }
  hwy::SetSupportedTargetsForTest(0);
  // The search's slice is the evaluator's, node by node (copies of the pole row included).
  const KeySlice slice = searchKeyLight(scene.view, model, grid, options, SearchMode::Simplified);
  evaluator.setVectorMarch(true);
  for (int i = 0; i < grid.size(); ++i)
    EXPECT_EQ(slice.terms[i].key, evaluateSimplifiedReference(evaluator, grid.node(i)).key);
}

}  // namespace
}  // namespace keylight

#include <keylight/planner/global_effects.h>

namespace keylight {
namespace {

TEST(Objectives, ShadowAmountFactorIsZeroWithoutPairsAndGrowsWithThem) {
  KeyObjectiveOptions options;
  options.shadow_amount = ShadowAmount::PairCount;
  options.shadow_amount_n0_per_sqrt_px = 0.25;
  const int foreground = 6400;  // n0 = 0.25 * 80 = 20
  EXPECT_EQ(shadowAmountFactor(0.0, foreground, options), 0.0);
  double previous = 0.0;
  for (double n : {1.0, 3.0, 10.0, 20.0, 60.0, 200.0}) {
    const double f = shadowAmountFactor(n, foreground, options);
    EXPECT_GT(f, previous) << n;
    EXPECT_LT(f, 1.0 + 1e-15);
    previous = f;
  }
  EXPECT_NEAR(shadowAmountFactor(20.0, foreground, options), 1.0 - std::exp(-1.0), 1e-12);
  // Resolution independent: twice the image side, twice the contour pixels, same F.
  EXPECT_NEAR(shadowAmountFactor(40.0, 4 * foreground, options), shadowAmountFactor(20.0, foreground, options), 1e-12);
  // The gate reading has no factor.
  options.shadow_amount = ShadowAmount::None;
  EXPECT_EQ(shadowAmountFactor(0.0, foreground, options), 1.0);
  EXPECT_EQ(shadowAmountFactor(5.0, foreground, options), 1.0);
}

TEST(Objectives, ShadowTermOfPairsIsGradedInsteadOfAGate) {
  // Perfectly collinear pairs: |corr| = 1. Without the factor (and with the Fisher guard)
  // C_shadow jumps from 0 (n <= 3) to ~1 within a few pairs; with it, it grows smoothly.
  KeyObjectiveOptions gate;
  gate.shadow_amount = ShadowAmount::None;
  gate.fisher_guard = true;
  KeyObjectiveOptions graded = gate;
  graded.shadow_amount = ShadowAmount::PairCount;
  graded.fisher_guard = false;
  const int foreground = 6400;
  std::vector<double> ds, dv, w;
  double previous = 0.0;
  for (int n = 1; n <= 40; ++n) {
    ds.push_back(n);
    dv.push_back(0.5 * n + 0.01 * ((n * 7) % 3));
    w.push_back(1.0);
    const double g = shadowTermOfPairs(ds, dv, w, foreground, graded);
    if (n >= 2) {
      EXPECT_GT(g, previous) << n;
    }
    EXPECT_LE(g, shadowAmountFactor(n, foreground, graded) + 1e-12);
    previous = g;
    if (n == 3) {
      EXPECT_EQ(shadowTermOfPairs(ds, dv, w, foreground, gate), 0.0);
    }
    if (n == 8) {
      EXPECT_GT(shadowTermOfPairs(ds, dv, w, foreground, gate), 0.9);
    }  // the gate is open
    if (n == 8) {
      EXPECT_LT(g, 0.4);
    }  // graded: still small
  }
  // No pairs: 0, never NaN.
  EXPECT_EQ(shadowTermOfPairs({}, {}, {}, foreground, graded), 0.0);
}

TEST(Objectives, AerialGuardShrinksSmallSamplesAndKeepsLargeOnes) {
  // The same noisy linear relation between dep and logc over n pixels: unguarded, C_aerial
  // is the weighted Pearson; guarded, the Fisher lower bound for the effective number of
  // pixels: 0 for n_eff <= 3, below the unguarded value always, and closer to it as n grows.
  // One pixel holding almost all of the weight makes n_eff small whatever n is.
  KeyObjectiveOptions plain, guarded;
  plain.aerial_fisher_guard = false;
  guarded.aerial_fisher_guard = true;
  // logc = u + v over n pixels, u the centred dep and v a centred pattern orthogonal to
  // it, both of unit length: corr(dep, logc) = 1 / sqrt(2) for every n (equal weights).
  auto relation = [](int n, bool one_heavy, std::vector<double>& dep, std::vector<double>& logc,
                     std::vector<double>& w) {
    std::vector<double> u(n), v(n);
    for (int i = 0; i < n; ++i) u[i] = i - 0.5 * (n - 1), v[i] = (i % 2 ? 1.0 : -1.0) + 0.3 * (i % 3);
    auto dot = [&](const std::vector<double>& a, const std::vector<double>& b) {
      double s = 0.0;
      for (int i = 0; i < n; ++i) s += a[i] * b[i];
      return s;
    };
    double mean_v = 0.0;
    for (double x : v) mean_v += x / n;
    for (double& x : v) x -= mean_v;
    const double uv = dot(u, v) / dot(u, u);
    for (int i = 0; i < n; ++i) v[i] -= uv * u[i];
    const double nu = std::sqrt(dot(u, u)), nv = std::sqrt(dot(v, v));
    dep.assign(n, 0.0), logc.assign(n, 0.0), w.assign(n, 1.0);
    for (int i = 0; i < n; ++i) {
      dep[i] = i;
      logc[i] = u[i] / nu + v[i] / nv;
    }
    if (one_heavy) w[0] = 1e6;
  };
  std::vector<double> dep, logc, w;
  double previous_gap = 1.0;
  for (int n : {4, 8, 16, 64, 256, 1024}) {
    relation(n, false, dep, logc, w);
    const double r = aerialTermOfPixels(dep, logc, w, plain), g = aerialTermOfPixels(dep, logc, w, guarded);
    EXPECT_DOUBLE_EQ(r, std::max(0.0, weightedPearson(dep, logc, w))) << n;
    EXPECT_NEAR(r, std::sqrt(0.5), 1e-9) << n;
    EXPECT_LT(g, r) << n;
    EXPECT_GE(g, 0.0) << n;
    EXPECT_LT(r - g, previous_gap) << n;  // the bound tightens as the sample grows
    previous_gap = r - g;
    if (n == 4) {
      EXPECT_EQ(g, 0.0);
    }  // n_eff = 4: atanh(0.71) - 1.645 < 0
  }
  EXPECT_LT(previous_gap, 0.06);  // 1024 pixels: close to the plain correlation
  relation(256, true, dep, logc, w);
  EXPECT_LT(effectiveSampleSize(w), 1.01);
  EXPECT_EQ(aerialTermOfPixels(dep, logc, w, guarded), 0.0);  // n_eff ~ 1: no evidence
  // Without the clamp the sign of the correlation is kept, and the guard shrinks |r|.
  KeyObjectiveOptions signed_plain = plain, signed_guarded = guarded;
  signed_plain.aerial_clamp = signed_guarded.aerial_clamp = false;
  relation(256, false, dep, logc, w);
  for (double& x : logc) x = -x;
  const double rn = aerialTermOfPixels(dep, logc, w, signed_plain),
               gn = aerialTermOfPixels(dep, logc, w, signed_guarded);
  EXPECT_LT(rn, 0.0);
  EXPECT_LT(gn, 0.0);
  EXPECT_GT(gn, rn);
  // No pixels: 0, never NaN.
  EXPECT_EQ(aerialTermOfPixels({}, {}, {}, guarded), 0.0);
}

TEST(Objectives, TheTwoCasterRulesAgreeWhenTheDepthBufferSeesTheCaster) {
  // Sphere over plane: every cast shadow falls from the sphere, whose front the depth
  // buffer shows, so marching the volume (the physical occluder, wherever it lies in the
  // sphere) and marching the depth buffer (the first step at or just behind the visible
  // surface) find the same shadow pixels. Measured: 332 / 353, 170 / 164, 155 / 185 pairs.
  // The volume rule's visibility check (the occluder within caster_depth_tolerance_voxels
  // of the depth buffer) is stricter: the point where the optical depth reaches 1 lies
  // on the sphere's lit side, which the viewer often does not see (94, 54, 35 pairs).
  const ShadowScene scene;
  KeyObjectiveOptions volume_rule = KeyObjectiveOptions::defaults(), depth_rule = volume_rule;
  volume_rule.caster_search = CasterSearch::VolumeMarch;
  volume_rule.require_visible_caster = false;
  depth_rule.caster_search = CasterSearch::DepthBuffer;
  KeyObjectiveOptions visible_rule = volume_rule;
  visible_rule.require_visible_caster = true;
  for (const auto& [lon, lat] : {std::pair{0.0, 45.0}, std::pair{90.0, 40.0}, std::pair{150.0, 30.0}}) {
    const KeyLightTerms v = scene.terms(lon, lat, volume_rule), d = scene.terms(lon, lat, depth_rule);
    EXPECT_GT(v.shadow_pairs, 100) << lon << ", " << lat;
    EXPECT_LT(std::abs(d.shadow_pairs - v.shadow_pairs), 0.25 * std::max(d.shadow_pairs, v.shadow_pairs))
        << lon << ", " << lat;
    EXPECT_GT(d.shadow, 0.5) << lon << ", " << lat;
    EXPECT_GT(v.shadow, 0.5) << lon << ", " << lat;
    EXPECT_LT(scene.terms(lon, lat, visible_rule).shadow_pairs, d.shadow_pairs) << lon << ", " << lat;
    EXPECT_EQ(d.local, v.local);  // the rule touches C_shadow only
    EXPECT_EQ(d.aerial, v.aerial);
  }
  // The literal reading keeps the volume march and the bare Eq. 9.
  EXPECT_EQ(KeyObjectiveOptions::literal().caster_search, CasterSearch::VolumeMarch);
  EXPECT_EQ(KeyObjectiveOptions::literal().shadow_amount, ShadowAmount::None);
}

TEST(Objectives, DepthBufferRuleCountsTheSamePairsAsTheSimplifiedEvaluatorForTheSameIll) {
  // Give the simplified evaluator a basis whose eight directions all carry the exact Ill
  // of one direction: its interpolated Ill is then that Ill (to float rounding), and with
  // CasterSearch::DepthBuffer the two evaluators differ in nothing the shadow pairs
  // depend on.
  const ShadowScene scene;
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  ASSERT_EQ(options.caster_search, CasterSearch::DepthBuffer);
  for (const LonLat d : {LonLat{0.0, 0.7}, LonLat{1.6, 0.6}, LonLat{2.6, 0.5}, LonLat{0.8, 0.3}}) {
    const glm::dvec3 l = worldFromEye(scene.view.frame, eyeVectorFromLonLat(d));
    const LightVolume lv = buildLightVolume(scene.grid, l, kPi / 3);
    const std::vector<float> ill = sampleIlluminance(scene.view.samples, lv, 2.0);
    BasisIlluminance basis;
    for (auto& b : basis.ill) b = ill;
    const SimplifiedEvaluator simplified(scene.view, basis, options);
    const KeyLightTerms s = simplified.evaluate(d), a = evaluateKeyLight(scene.view, ill, l, options);
    EXPECT_GT(a.shadow_pairs, 5) << d.lon << ", " << d.lat;
    EXPECT_EQ(s.shadow_pairs, a.shadow_pairs) << d.lon << ", " << d.lat;
  }
}

}  // namespace
}  // namespace keylight
