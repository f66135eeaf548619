// Coarse-to-fine key search (key_search.h; docs/speed-accuracy.md) against the exhaustive
// search of section 5.3, and the scene-derived resolutions (scene_budget.h), on analytic
// scenes.

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/scene.h>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <utility>
#include <vector>

#include "analytic_scenes.h"
#include "planner_scenes.h"

namespace keylight {
namespace {

// A sphere above a plane, seen obliquely from above (test_objectives.cpp's ShadowScene):
// the cast shadow makes the landscape depend on the light's side and height.
struct ShadowScene : test::ObliqueShadowScene {
  BasisIlluminance basis = basisIlluminance(view, model);
  ShadowScene() : test::ObliqueShadowScene(96) {}
  KeySlice search(int n, const KeySearchSettings& settings, SearchMode mode = SearchMode::Simplified) const {
    return searchKeyLight(view, model, keyLightGrid(n), KeyObjectiveOptions::defaults(), mode, settings, {}, &basis);
  }
};

const ShadowScene& scene() {
  static const ShadowScene s;
  return s;
}

TEST(KeySearch, TheOldSignatureIsTheExhaustiveSearch) {
  const KeySlice a = searchKeyLight(scene().view, scene().model, keyLightGrid(5), KeyObjectiveOptions::defaults(),
                                    SearchMode::Simplified, {}, &scene().basis);
  const KeySlice b = scene().search(5, KeySearchSettings{});
  EXPECT_EQ(a.value, b.value);
  EXPECT_EQ(a.best, b.best);
  for (auto e : a.evaluated) EXPECT_EQ(e, 1);
  // The pole row is one direction: evaluations of equal inputs are shared.
  const SphericalGrid g = keyLightGrid(5);
  EXPECT_LT(a.evaluations, g.size() - g.lon_count / 2);
}

TEST(KeySearch, CoarseToFineFindsTheExhaustiveOptimumWithFarFewerEvaluations) {
  for (int n : {6, 7}) {
    const KeySlice full = scene().search(n, KeySearchSettings{});
    for (int coarse_n : {3, 4}) {
      KeySearchSettings s;
      s.coarse_n = coarse_n;
      const KeySlice c2f = scene().search(n, s);
      SCOPED_TRACE("n " + std::to_string(n) + ", coarse n " + std::to_string(coarse_n));
      EXPECT_EQ(c2f.best, full.best);
      EXPECT_EQ(c2f.value[c2f.best], full.value[full.best]);
      EXPECT_LT(c2f.evaluations, full.evaluations / 3);
      int exact = 0;
      for (int i = 0; i < full.grid.size(); ++i) {
        if (!c2f.evaluated[i]) continue;
        ++exact;
        EXPECT_EQ(c2f.value[i], full.value[i]) << i;
        EXPECT_EQ(c2f.terms[i].shadow_pairs, full.terms[i].shadow_pairs) << i;
      }
      EXPECT_GE(exact, c2f.evaluations);
      // Filled nodes are finite interpolations within the coarse slice's range.
      for (int i = 0; i < full.grid.size(); ++i) EXPECT_TRUE(std::isfinite(c2f.value[i])) << i;
    }
  }
}

TEST(KeySearch, CoarseToFineIsTheSameForAnyThreadCount) {
  KeySearchSettings s;
  s.coarse_n = 4;
  const KeySlice many = scene().search(7, s);
  KeySlice one;
  tbb::task_arena arena(1);
  arena.execute([&] { one = scene().search(7, s); });
  EXPECT_EQ(one.value, many.value);
  EXPECT_EQ(one.evaluated, many.evaluated);
  EXPECT_EQ(one.best, many.best);
  EXPECT_EQ(one.evaluations, many.evaluations);
}

TEST(KeySearch, CoarseToFineMatchesTheAccurateExhaustiveSearchToo) {
  const KeySlice full = scene().search(4, KeySearchSettings{}, SearchMode::Accurate);
  KeySearchSettings s;
  s.coarse_n = 2;
  const KeySlice c2f = scene().search(4, s, SearchMode::Accurate);
  EXPECT_EQ(c2f.best, full.best);
  EXPECT_LT(c2f.evaluations, full.evaluations);
  for (int i = 0; i < full.grid.size(); ++i) {
    if (c2f.evaluated[i]) {
      EXPECT_EQ(c2f.value[i], full.value[i]) << i;
    }
  }
}

// The accurate check of the simplified optimum (KeySearchSettings::accurate_check): its
// accurate values are the accurate search's, its choice is the best of what it checked,
// never below the simplified choice by the accurate objective, and the climb ends on a
// local maximum of the accurate slice.
TEST(KeySearch, TheAccurateCheckPicksTheAccuratelyBestOfTheSimplifiedMaxima) {
  const KeySlice accurate = scene().search(4, KeySearchSettings{}, SearchMode::Accurate);
  const KeySlice plain = scene().search(4, KeySearchSettings{});
  EXPECT_TRUE(plain.accurate_checked.empty());
  const SphericalGrid& g = plain.grid;
  for (const bool climb : {false, true}) {
    SCOPED_TRACE(climb ? "with climb" : "re-rank only");
    KeySearchSettings s;
    s.accurate_check = 3, s.accurate_climb = climb;
    const KeySlice checked = scene().search(4, s);
    EXPECT_EQ(checked.value, plain.value);  // the landscape stays the simplified one
    ASSERT_FALSE(checked.accurate_checked.empty());
    bool best_checked = false;
    for (const auto& [node, terms] : checked.accurate_checked) {
      EXPECT_FLOAT_EQ(static_cast<float>(terms.key), accurate.value[node]) << node;
      EXPECT_LE(accurate.value[node], accurate.value[checked.best]) << node;
      best_checked = best_checked || node == checked.best;
    }
    EXPECT_TRUE(best_checked);
    EXPECT_GE(accurate.value[checked.best], accurate.value[plain.best]);
    if (!climb) {
      EXPECT_LE(checked.accurate_checked.size(), 3u);
      continue;
    }
    const int i = g.lonIndex(checked.best), j = g.latIndex(checked.best);
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (j + dj < 0 || j + dj >= g.lat_count || i + di < 0 || i + di >= g.lon_count) continue;
        EXPECT_LE(accurate.value[g.index(i + di, j + dj)], accurate.value[checked.best]) << di << " " << dj;
      }
  }
  // One candidate and no climb: the simplified optimum itself.
  KeySearchSettings one;
  one.accurate_check = 1;
  EXPECT_EQ(scene().search(4, one).best, plain.best);
}

// KeySearchSettings::check_separation: the checked maxima lie that far apart, the best one
// always among them; without it the best maxima are checked wherever they lie.
TEST(KeySearch, TheCheckedMaximaKeepTheirSeparation) {
  const KeySlice plain = scene().search(6, KeySearchSettings{});
  const SphericalGrid& g = plain.grid;
  auto angleOf = [&](int a, int b) {
    return std::acos(std::clamp(glm::dot(g.eyeVector(a), g.eyeVector(b)), -1.0, 1.0));
  };
  auto closestPair = [&](const KeySlice& k) {
    double closest = 10.0;
    for (std::size_t a = 0; a < k.accurate_checked.size(); ++a)
      for (std::size_t b = a + 1; b < k.accurate_checked.size(); ++b)
        closest = std::min(closest, angleOf(k.accurate_checked[a].first, k.accurate_checked[b].first));
    return closest;
  };
  KeySearchSettings s;
  s.accurate_check = 4, s.accurate_climb = false;
  const KeySlice close = scene().search(6, s);
  const double separation = 20.0 * std::numbers::pi / 180.0;
  ASSERT_EQ(close.accurate_checked.size(), 4u);
  ASSERT_LT(closestPair(close), separation);  // the case the setting is for
  s.check_separation = separation;
  const KeySlice apart = scene().search(6, s);
  ASSERT_GE(apart.accurate_checked.size(), 2u);
  EXPECT_LE(apart.accurate_checked.size(), 4u);
  EXPECT_GE(closestPair(apart), separation);
  bool has_best = false;
  for (const auto& [node, terms] : apart.accurate_checked) has_best = has_best || node == plain.best;
  EXPECT_TRUE(has_best);
  EXPECT_EQ(apart.value, plain.value);
}

// fitCheckCorrection recovers a lean it is given exactly: accurate = simplified x
// exp(c0 + c . l) at scattered nodes gives back c0 and c, up to the ridge's pull on c.
TEST(KeySearch, TheCheckCorrectionRecoversAnExactLean) {
  const SphericalGrid g = keyLightGrid(5);
  std::vector<float> simplified(g.size(), std::numeric_limits<float>::quiet_NaN());
  const std::array<double, 4> lean = {0.05, -0.2, 0.15, 0.1};
  std::vector<std::pair<int, double>> accurate;
  for (int i = 3; i < g.size(); i += 17) {
    simplified[i] = static_cast<float>(2.0 + std::sin(0.37 * i));
    const glm::dvec3 e = g.eyeVector(i);
    accurate.emplace_back(i, simplified[i] * std::exp(lean[0] + lean[1] * e.x + lean[2] * e.y + lean[3] * e.z));
  }
  ASSERT_GE(accurate.size(), 10u);
  const std::optional<std::array<double, 4>> fit = fitCheckCorrection(g, simplified, accurate);
  ASSERT_TRUE(fit.has_value());
  for (int k = 0; k < 4; ++k) EXPECT_NEAR((*fit)[k], lean[k], 0.02) << k;
  // Too few nodes with values both ways: nothing (a NaN, a zero and a negative one do not count).
  std::vector<std::pair<int, double>> few(accurate.begin(), accurate.begin() + 3);
  few.emplace_back(1, 1.0);                  // simplified NaN there
  few.emplace_back(accurate[3].first, 0.0);  // accurate 0
  EXPECT_FALSE(fitCheckCorrection(g, simplified, few).has_value());
}

// The corrected rounds only add candidates: the checked nodes of the plain check are all
// checked again, the choice is never below it by the accurate objective, rounds = 0 is
// the plain check, and the outcome does not depend on the thread count.
TEST(KeySearch, TheCorrectedRoundsNeverLowerTheCheckedChoice) {
  const KeySlice accurate = scene().search(4, KeySearchSettings{}, SearchMode::Accurate);
  KeySearchSettings s;
  s.accurate_check = 3, s.accurate_climb = true;
  const KeySlice plain = scene().search(4, s);
  s.check_correction_rounds = 0;
  test::expectSameAccurateCheck(scene().search(4, s), plain);
  s.check_correction_rounds = 4;
  const KeySlice rounds = scene().search(4, s);
  EXPECT_EQ(rounds.value, plain.value);
  ASSERT_GT(rounds.accurate_checked.size(), plain.accurate_checked.size()) << "the rounds must evaluate new maxima";
  for (std::size_t k = 0; k < plain.accurate_checked.size(); ++k)
    EXPECT_EQ(rounds.accurate_checked[k].first, plain.accurate_checked[k].first);  // the plain check comes first
  EXPECT_GE(accurate.value[rounds.best], accurate.value[plain.best]);
  for (const auto& [node, terms] : rounds.accurate_checked) EXPECT_LE(terms.key, accurate.value[rounds.best] + 1e-6);
  KeySlice one;
  tbb::task_arena arena(1);
  arena.execute([&] { one = scene().search(4, s); });
  test::expectSameAccurateCheck(one, rounds);
  // keylight plan runs them on the whole slice only (key_search.h).
  EXPECT_EQ(checkCorrectionRoundsFor(0), kDefaultCheckCorrectionRounds);
  EXPECT_EQ(checkCorrectionRoundsFor(kDefaultCoarseN), 0);
}

// keylight plan searches on coarser light volumes than it checks on: the check's terms
// are the accurate objective of its own model (here a 24^3 grid against the search's 64^3),
// and the landscape stays the search's.
TEST(KeySearch, TheAccurateCheckEvaluatesItsOwnModel) {
  const ExtinctionGrid coarse = buildExtinctionGrid(scene().classified, 24);
  LightingModel check_model = scene().model;
  check_model.extinction = &coarse;
  KeySearchSettings s;
  s.accurate_check = 3, s.accurate_climb = true, s.accurate_check_model = &check_model;
  const KeySlice checked = scene().search(4, s);
  EXPECT_EQ(checked.value, scene().search(4, KeySearchSettings{}).value);
  ASSERT_FALSE(checked.accurate_checked.empty());
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  bool differs = false;
  for (const auto& [node, terms] : checked.accurate_checked) {
    const glm::dvec3 l = worldFromEye(scene().view.frame, eyeVectorFromLonLat(checked.grid.node(node)));
    const double own =
        evaluateKeyLight(scene().view, accurateIlluminance(scene().view, check_model, l), l, options).key;
    const double search_model =
        evaluateKeyLight(scene().view, accurateIlluminance(scene().view, scene().model, l), l, options).key;
    EXPECT_DOUBLE_EQ(terms.key, own) << node;
    differs = differs || std::abs(own - search_model) > 1e-6 * std::abs(search_model);
  }
  EXPECT_TRUE(differs);  // the two models do give different objectives here
}

TEST(KeySearch, TheAccurateCheckIsTheSameForAnyThreadCount) {
  KeySearchSettings s;
  s.coarse_n = 3, s.accurate_check = 4, s.accurate_climb = true;
  const KeySlice many = scene().search(5, s);
  KeySlice one;
  tbb::task_arena arena(1);
  arena.execute([&] { one = scene().search(5, s); });
  test::expectSameAccurateCheck(one, many);
}

TEST(KeySearch, CoarseToFineHandlesAWrappingGrid) {
  // The accessory grid (longitude a full turn, wrapping): windows cross lon = -pi / pi.
  const SphericalGrid grid = accessoryLightGrid(5);
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  const KeySlice full = searchKeyLight(scene().view, scene().model, grid, options, SearchMode::Simplified,
                                       KeySearchSettings{}, {}, &scene().basis);
  const KeySlice c2f = searchKeyLight(scene().view, scene().model, grid, options, SearchMode::Simplified,
                                      KeySearchSettings::coarseToFine(3), {}, &scene().basis);
  EXPECT_EQ(c2f.best, full.best);
  EXPECT_LT(c2f.evaluations, full.evaluations);
  for (int i = 0; i < grid.size(); ++i) {
    if (c2f.evaluated[i]) {
      EXPECT_EQ(c2f.value[i], full.value[i]) << i;
    }
  }
}

TEST(KeySearch, CoarseToFineRejectsACoarseGridThatIsNotCoarser) {
  KeySearchSettings s;
  s.coarse_n = 5;
  EXPECT_THROW(scene().search(5, s), std::invalid_argument);
}

// A 2 x 2 x 2 cube at the origin seen from (0, 0, 10) with a 90-degree view: its front
// face (depth 9) spans +-1/9 of the half-image, i.e. 10 pixels of a 90-pixel image.
Camera cubeCamera() {
  Camera c;
  c.position = {0.0, 0.0, 10.0};
  c.focal_point = {0.0, 0.0, 0.0};
  c.view_up = {0.0, 1.0, 0.0};
  c.view_angle_deg = 90.0;
  return c;
}

TEST(SceneBudget, FootprintIsThePixelsSpannedByTheBoxProjection) {
  EXPECT_NEAR(boxFootprintPixels({-1, -1, -1}, {1, 1, 1}, cubeCamera(), 90, 90), 10.0, 1e-9);
  // Wider image, same vertical angle: the horizontal extent in pixels is the same.
  EXPECT_NEAR(boxFootprintPixels({-1, -1, -1}, {1, 1, 1}, cubeCamera(), 180, 90), 10.0, 1e-9);
  // Larger than the image: clipped to it.
  EXPECT_NEAR(boxFootprintPixels({-50, -50, -1}, {50, 50, 1}, cubeCamera(), 90, 90), 90.0, 1e-9);
  // A corner behind the eye: the whole image.
  EXPECT_EQ(boxFootprintPixels({-1, -1, -1}, {1, 1, 20}, cubeCamera(), 64, 48), 64.0);
}

TEST(SceneBudget, LightVolumeIsNoFinerThanTheVolumeOrItsFootprint) {
  const Camera c = cubeCamera();
  EXPECT_EQ(lightVolumeResolutionFor({64, 64, 64}, {-1, -1, -1}, {1, 1, 1}, c, 90, 90, 256), 10);  // footprint
  EXPECT_EQ(lightVolumeResolutionFor({8, 6, 4}, {-1, -1, -1}, {1, 1, 1}, c, 90, 90, 256), 8);      // voxels
  EXPECT_EQ(lightVolumeResolutionFor({64, 64, 64}, {-1, -1, -1}, {1, 1, 1}, c, 90, 90, 6), 6);     // the maximum
  EXPECT_EQ(lightVolumeResolutionFor({128, 128, 128}, {-1, -1, -1}, {1, 1, 1}, c, 900, 900, 256), 100);
  EXPECT_EQ(lightVolumeResolutionFor({64, 64, 64}, {-1e-3, -1e-3, -1e-3}, {1e-3, 1e-3, 1e-3}, c, 90, 90, 256), 2);
  // From a classified volume: 64 x 64 x 48 voxels (spacing 1) framed by the shadow scene.
  EXPECT_LE(lightVolumeResolutionFor(scene().classified, scene().view.camera, 96, 96, 256), 64);
  // The planner's: the same rule at its square image, capped by the scene's resolution
  // and by kMaxBasisLightVolume.
  EXPECT_EQ(plannerLightVolumeResolution(scene().classified, scene().view.camera, 96, 256),
            lightVolumeResolutionFor(scene().classified, scene().view.camera, 96, 96, kMaxBasisLightVolume));
  EXPECT_EQ(plannerLightVolumeResolution(scene().classified, scene().view.camera, 96, 5), 5);
  // A 100^3 volume framed in a 512^2 planner image spans hundreds of pixels: the cap binds.
  const Volume big = test::makeVolume({100, 100, 100}, glm::dvec3(1.0), [](const glm::dvec3&) { return 1.0f; });
  const ClassifiedVolume big_classified = classifyVolume(big, test::stepTransferFunction(0.5));
  EXPECT_EQ(plannerLightVolumeResolution(big_classified, frameVolume(big, 30.0, 30.0, 20.0), 512, 128),
            kMaxBasisLightVolume);
  EXPECT_EQ(plannerImageSizeFor(512, 128), 128);
  EXPECT_EQ(plannerImageSizeFor(96, 128), 96);
}

}  // namespace
}  // namespace keylight
