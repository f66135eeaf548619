// The sub-pixel phases of a view (view_phases.h) and the key search on their mean
// objective (key_search.h), on the sphere-over-plane scene of test_key_search.cpp.

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_phases.h>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "analytic_scenes.h"
#include "planner_scenes.h"

namespace keylight {
namespace {

constexpr int kViewSize = 64;

struct PhaseScene : test::ObliqueShadowScene {
  PhaseScene() : test::ObliqueShadowScene(kViewSize) {}
  std::vector<ViewContext> phases(int m) const {
    return makePhaseViews(classified, test::obliqueShadowSceneCamera(),
                          ViewContextSettings{kViewSize, kViewSize, 0.5, 1.5}, m);
  }
};

const PhaseScene& scene() {
  static const PhaseScene s;
  return s;
}

TEST(ViewPhases, ThePhasesAreAnEvenGridOverOnePixel) {
  const std::vector<glm::dvec2> p = subpixelPhases(3);
  ASSERT_EQ(p.size(), 9u);
  EXPECT_EQ(p[0], glm::dvec2(0.0));
  EXPECT_EQ(p[1], glm::dvec2(1.0 / 3.0, 0.0));  // a fastest
  EXPECT_EQ(p[3], glm::dvec2(0.0, 1.0 / 3.0));
  glm::dvec2 mean(0.0);
  for (const auto& q : p) {
    EXPECT_GE(q.x, 0.0);
    EXPECT_LT(q.x, 1.0);
    EXPECT_GE(q.y, 0.0);
    EXPECT_LT(q.y, 1.0);
    mean += q / 9.0;
  }
  EXPECT_NEAR(mean.x, 1.0 / 3.0, 1e-12);  // (0 + 1/3 + 2/3) / 3
  EXPECT_NEAR(mean.y, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(subpixelPhases(1), std::vector<glm::dvec2>{glm::dvec2(0.0)});
  EXPECT_THROW(subpixelPhases(0), std::invalid_argument);
}

// A camera panned by one pixel (measured at the focal distance) moves the image of a
// point at the focal distance by exactly one pixel, and that of a point at eye depth z by
// focal distance / z pixels (parallax), left for a pan right and down for a pan up (image
// y runs down); its eye frame is the same.
TEST(ViewPhases, APanOfOnePixelMovesTheImageByOnePixelAtTheFocalDistance) {
  const Camera camera = test::obliqueShadowSceneCamera();
  const ViewContextSettings settings{kViewSize, kViewSize, 0.5, 1.5};
  const ViewContext base = makeViewContext(scene().classified, camera, settings);
  const ViewContext right = makeViewContext(scene().classified, pannedCamera(camera, {1.0, 0.0}, kViewSize), settings);
  const ViewContext up = makeViewContext(scene().classified, pannedCamera(camera, {0.0, 1.0}, kViewSize), settings);
  const ViewContext all[] = {base, right, up};
  EXPECT_TRUE(shareEyeFrame(all));
  const double focal = glm::length(camera.focal_point - camera.position);
  const glm::dvec3 f0 = base.project(camera.focal_point), f1 = right.project(camera.focal_point),
                   f2 = up.project(camera.focal_point);
  EXPECT_NEAR(f1.x - f0.x, -1.0, 1e-9);
  EXPECT_NEAR(f1.y - f0.y, 0.0, 1e-9);
  EXPECT_NEAR(f2.x - f0.x, 0.0, 1e-9);
  EXPECT_NEAR(f2.y - f0.y, 1.0, 1e-9);
  int checked = 0;
  for (int p = 0; p < kViewSize * kViewSize; p += 7) {
    if (base.surface_sample[p] < 0) continue;
    const glm::dvec3 w(base.samples.samples[base.surface_sample[p]].position);
    const glm::dvec3 q0 = base.project(w), q1 = right.project(w), q2 = up.project(w);
    EXPECT_NEAR(q1.x - q0.x, -focal / q0.z, 1e-6) << p;
    EXPECT_NEAR(q2.y - q0.y, focal / q0.z, 1e-6) << p;
    EXPECT_NEAR(q1.z, q0.z, 1e-9 * q0.z) << p;  // a sideways move keeps the depth
    ++checked;
  }
  EXPECT_GT(checked, 100);
  // A half-pixel pan moves it by half.
  const ViewContext half = makeViewContext(scene().classified, pannedCamera(camera, {0.5, 0.0}, kViewSize), settings);
  EXPECT_NEAR(half.project(camera.focal_point).x - f0.x, -0.5, 1e-9);
}

TEST(ViewPhases, PhaseZeroIsTheCamerasOwnView) {
  const std::vector<ViewContext> views = scene().phases(2);
  ASSERT_EQ(views.size(), 4u);
  const ViewContext& v = views[0];
  EXPECT_EQ(v.samples.samples.size(), scene().view.samples.samples.size());
  EXPECT_EQ(v.surface_sample, scene().view.surface_sample);
  EXPECT_EQ(v.camera.position, scene().view.camera.position);
  // The other phases look at other places.
  EXPECT_NE(views[3].samples.samples.size(), v.samples.samples.size());
}

TEST(ViewPhases, MeanTermsAreTheMeansOfTheTerms) {
  KeyLightTerms a, b;
  a.local = 1.0, a.shadow = 0.5, a.aerial = 0.0, a.key = 0.25, a.shadow_pairs = 3, a.aerial_pixels = 10;
  b.local = 3.0, b.shadow = 0.25, b.aerial = 1.0, b.key = 2.0, b.shadow_pairs = 4, b.aerial_pixels = 0;
  const KeyLightTerms both[] = {a, b};
  const KeyLightTerms m = meanKeyLightTerms(both);
  EXPECT_EQ(m.local, 2.0);
  EXPECT_EQ(m.shadow, 0.375);
  EXPECT_EQ(m.aerial, 0.5);
  EXPECT_EQ(m.key, 1.125);  // the mean of C_key, not C_local x (...) of the means (2 x 0.4375)
  EXPECT_EQ(m.shadow_pairs, 3);
  EXPECT_EQ(m.aerial_pixels, 5);
  const KeyLightTerms one[] = {b};
  EXPECT_EQ(meanKeyLightTerms(one).key, b.key);
  EXPECT_EQ(meanKeyLightTerms({}).key, 0.0);
}

// One set of basis light volumes for all phases: each view's basis is the one its own
// basisIlluminance gives, bit for bit, in both layouts.
TEST(ViewPhases, TheSharedBasisIsEachViewsOwn) {
  const std::vector<ViewContext> views = scene().phases(2);
  for (const BasisLayout layout : {BasisLayout::PaperMean, BasisLayout::TwoRings}) {
    SCOPED_TRACE(basisLayoutName(layout));
    const std::vector<BasisIlluminance> shared = basisIlluminance(views, scene().model, layout);
    ASSERT_EQ(shared.size(), views.size());
    for (std::size_t v = 0; v < views.size(); ++v) {
      const BasisIlluminance own = basisIlluminance(views[v], scene().model, layout);
      EXPECT_EQ(shared[v].layout, layout);
      for (int k = 0; k < kMaxBasisCount; ++k) {
        EXPECT_EQ(shared[v].ill[k], own.ill[k]) << "view " << v << ", basis " << k;
        EXPECT_EQ(shared[v].ill[k].empty(), k >= basisCount(layout)) << "view " << v << ", basis " << k;
      }
    }
  }
}

// Two copies of one view: every stacked lookup must give each copy what the view's own
// lookup gives, so the mean slice is the single view's, bit for bit ((t + t) / 2 = t), in
// both modes and with the check.
TEST(ViewPhases, TwoCopiesOfAViewGiveTheSingleViewSlice) {
  const ViewContext& view = scene().view;
  const std::vector<ViewContext> copies = {view, view};
  const SphericalGrid grid = keyLightGrid(3);
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  for (const SearchMode mode : {SearchMode::Accurate, SearchMode::Simplified}) {
    KeySearchSettings s;
    if (mode == SearchMode::Simplified) s.accurate_check = 3;
    const KeySlice one = searchKeyLight(view, scene().model, grid, options, mode, s);
    const KeySlice two = searchKeyLight(copies, scene().model, grid, options, mode, s);
    SCOPED_TRACE(mode == SearchMode::Accurate ? "accurate" : "simplified");
    EXPECT_EQ(two.value, one.value);
    test::expectSameAccurateCheck(two, one);
  }
}

// Distinct phases: each node's value is the mean of the phases' own values, and the
// result does not depend on the thread count.
TEST(ViewPhases, ThePhaseSliceIsTheMeanOfThePhaseSlices) {
  const std::vector<ViewContext> views = scene().phases(2);
  const SphericalGrid grid = keyLightGrid(3);
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  for (const SearchMode mode : {SearchMode::Accurate, SearchMode::Simplified}) {
    SCOPED_TRACE(mode == SearchMode::Accurate ? "accurate" : "simplified");
    const KeySlice mean = searchKeyLight(views, scene().model, grid, options, mode, KeySearchSettings{});
    std::vector<KeySlice> single;
    for (const ViewContext& v : views)
      single.push_back(searchKeyLight(v, scene().model, grid, options, mode, KeySearchSettings{}));
    bool differ = false;
    for (int i = 0; i < grid.size(); ++i) {
      double sum = 0.0;
      for (const KeySlice& s : single) sum += s.terms[i].key;
      EXPECT_NEAR(mean.terms[i].key, sum / views.size(), 1e-12 * std::max(1.0, std::abs(sum))) << i;
      differ = differ || single[1].value[i] != single[0].value[i];
    }
    EXPECT_TRUE(differ);  // the phases are different views
    KeySlice one_thread;
    tbb::task_arena arena(1);
    arena.execute([&] { one_thread = searchKeyLight(views, scene().model, grid, options, mode, KeySearchSettings{}); });
    EXPECT_EQ(one_thread.value, mean.value);
  }
}

TEST(ViewPhases, TheSearchRejectsViewsOfAnotherEyeFrame) {
  Camera turned = test::obliqueShadowSceneCamera();
  turned.position = turned.focal_point + 1.1 * (turned.position - turned.focal_point) + glm::dvec3(5.0, 0.0, 0.0);
  const std::vector<ViewContext> views = {
      scene().view, makeViewContext(scene().classified, turned, ViewContextSettings{kViewSize, kViewSize, 0.5, 1.5})};
  EXPECT_FALSE(shareEyeFrame(views));
  EXPECT_THROW(searchKeyLight(views, scene().model, keyLightGrid(2), KeyObjectiveOptions::defaults(),
                              SearchMode::Accurate, KeySearchSettings{}),
               std::invalid_argument);
  EXPECT_THROW(basisIlluminance(views, scene().model), std::invalid_argument);
  EXPECT_THROW(searchKeyLight(std::span<const ViewContext>(), scene().model, keyLightGrid(2),
                              KeyObjectiveOptions::defaults(), SearchMode::Accurate, KeySearchSettings{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace keylight
