// At the edges of what the readers accept, every pixel the renderer writes is finite: the
// largest light intensity, the smallest opacity unit distance, float data whose range
// reaches the largest the classifier accepts, and a float volume holding a range just
// wider than that is refused rather than rendered as NaN.

#include <keylight/render/classified_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "analytic_scenes.h"

namespace keylight {
namespace {

void expectFinite(const RenderResult& r) {
  std::size_t lit = 0;
  for (const glm::vec4& p : r.rgba) {
    ASSERT_TRUE(std::isfinite(p.r) && std::isfinite(p.g) && std::isfinite(p.b) && std::isfinite(p.a));
    lit += p.a > 0.5f;
  }
  EXPECT_GT(lit, 0u);  // the ball is in the picture
  for (float d : r.depth) ASSERT_FALSE(std::isnan(d));
  for (float v : r.illuminance) ASSERT_TRUE(std::isfinite(v));
}

RenderResult renderBall(const Volume& ball, const TransferFunction& tf, double intensity) {
  const ClassifiedVolume cv = classifyVolume(ball, tf);
  RayCastSettings rs;
  rs.width = rs.height = 32;
  const std::vector<Light> rig = {{{0.6, 0.5}, intensity, LightRole::Key}, {{-0.4, 0.3}, intensity, LightRole::Fill}};
  return renderFrame(cv, buildExtinctionGrid(cv, 16), frameVolume(ball), rig, rs, LightingSettings{});
}

// A float ball of `inside` in `outside`.
Volume ball(float inside, float outside) {
  return test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [&](const glm::dvec3& p) {
    return glm::length(p - glm::dvec3(7.5)) < 5.0 ? inside : outside;
  });
}

TEST(FiniteOutputs, LargestIntensityAndSmallestUnitDistance) {
  TransferFunction tf = test::stepTransferFunction(0.9);
  tf.opacity_unit_distance = 1e-6;  // the smallest the transfer-function reader accepts
  expectFinite(renderBall(ball(1.0f, 0.0f), tf, kMaxLightIntensity));
}

TEST(FiniteOutputs, FloatDataAtTheEdgeOfTheAcceptedRange) {
  // max - min = 3.2e38, just below the float range (3.4e38).
  const float big = 1.6e38f;
  TransferFunction tf;
  tf.color = {{-big, glm::dvec3(1.0)}, {big, glm::dvec3(0.8, 0.7, 0.6)}};
  tf.opacity = {{-big, 0.0}, {0.0, 0.0}, {big, 0.95}};
  expectFinite(renderBall(ball(big, -big), tf, 1.0));
}

TEST(FiniteOutputs, FloatDataWiderThanFloatArithmeticIsRefused) {
  const Volume v = ball(3e38f, -3e38f);
  EXPECT_THROW(classifyVolume(v, test::stepTransferFunction(0.9)), std::invalid_argument);
}

}  // namespace
}  // namespace keylight
