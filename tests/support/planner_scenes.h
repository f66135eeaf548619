#pragma once
// Analytic scenes ready for the planner (tests of planner/ only: this header includes
// planner headers, unlike analytic_scenes.h, which the render tests share).

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>

#include <gtest/gtest.h>

#include "analytic_scenes.h"

namespace keylight::test {

// The sphere above a plane of obliqueShadowSceneCamera(), seen by it: the cast shadow
// makes the landscape depend on the light's side and height. Its classified volume,
// extinction grid (64^3), lighting model (pi/3 cone) and view context (view_size^2).
struct ObliqueShadowScene {
  Volume volume = sphereAbovePlane({64, 64, 48}, {32.0, 32.0, 26.0}, 8.0, 8.0);
  ClassifiedVolume classified = classifyVolume(volume, stepTransferFunction(0.95));
  ExtinctionGrid grid = buildExtinctionGrid(classified, 64);
  LightingModel model{&grid};
  ViewContext view;
  explicit ObliqueShadowScene(int view_size)
      : view(makeViewContext(classified, obliqueShadowSceneCamera(),
                             ViewContextSettings{view_size, view_size, 0.5, 1.5})) {}
};

// Two searches made the same accurate check: the same directions, in the same order, with
// the same C_key.
inline void expectSameAccurateCheck(const KeySlice& a, const KeySlice& b) {
  EXPECT_EQ(a.best, b.best);
  ASSERT_EQ(a.accurate_checked.size(), b.accurate_checked.size());
  for (std::size_t k = 0; k < a.accurate_checked.size(); ++k) {
    EXPECT_EQ(a.accurate_checked[k].first, b.accurate_checked[k].first) << k;
    EXPECT_EQ(a.accurate_checked[k].second.key, b.accurate_checked[k].second.key) << k;
  }
}

}  // namespace keylight::test
