// The ray caster on analytic scenes: transmittance, empty volumes, thread invariance,
// and consistency of the per-pixel data the planner reads.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <numbers>

#include "analytic_scenes.h"

namespace keylight {
namespace {

Camera lookingDown(const Volume& v, double distance, double view_angle_deg) {
  Camera c;
  c.focal_point = v.center();
  c.position = v.center() + glm::dvec3(0.0, 0.0, distance);
  c.view_up = {0.0, 1.0, 0.0};
  c.view_angle_deg = view_angle_deg;
  return c;
}

TEST(RayCaster, HomogeneousSlabTransmittanceIsBeerLambert) {
  // The ray through the image centre crosses the box along z: d = 32 world units
  // (spacing 2 in z), so the accumulated opacity must be 1 - exp(-tau d).
  const Volume v = test::makeVolume({17, 17, 17}, {1.0, 1.0, 2.0}, [](const glm::dvec3&) { return 1.0f; });
  const double opacity = 0.05;
  const double tau = -std::log(1.0 - opacity);
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(opacity));
  for (double step : {0.5, 1.0, 0.37}) {
    RayCastSettings rs;
    rs.width = rs.height = 9;
    rs.sample_step = step;
    rs.early_termination = 0.0;
    const RenderResult r =
        renderVolume(cv, lookingDown(v, 200.0, 1.0), {{lightPreset("headlight")[0], nullptr}}, rs, LightingSettings{});
    const double expected = 1.0 - std::exp(-tau * 32.0);
    EXPECT_NEAR(r.opacity[4 * 9 + 4], expected, 1e-3) << "step " << step;
    // No gradient inside a homogeneous medium: unshaded, so colour = opacity * white.
    EXPECT_NEAR(r.rgba[4 * 9 + 4].r, expected, 1e-3);
  }
}

TEST(RayCaster, EmptyVolumeRendersTheBackground) {
  const Volume v = test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [](const glm::dvec3&) { return 0.0f; });
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(0.5));
  RayCastSettings rs;
  rs.width = 32;
  rs.height = 24;
  const glm::dvec3 background(0.2, 0.3, 0.4);
  const RenderResult r =
      renderVolume(cv, lookingDown(v, 40.0, 40.0), {{lightPreset("headlight")[0], nullptr}}, rs, LightingSettings{});
  for (std::size_t i = 0; i < r.rgba.size(); ++i) {
    ASSERT_EQ(r.opacity[i], 0.0f);
    const glm::vec3 c = r.over(i, background);
    ASSERT_FLOAT_EQ(c.r, 0.2f);
    ASSERT_FLOAT_EQ(c.b, 0.4f);
    ASSERT_TRUE(std::isinf(r.depth[i]));
  }
}

struct SphereFixture {
  Volume volume = test::sphereAbovePlane({48, 48, 40}, {24.0, 24.0, 24.0}, 7.0, 6.0);
  ClassifiedVolume classified = classifyVolume(volume, test::stepTransferFunction(0.6, {0.9, 0.8, 0.7}));
  ExtinctionGrid grid = buildExtinctionGrid(classified, 128);
  Camera camera = frameVolume(volume, 30.0, 20.0, 35.0);
};

TEST(RayCaster, OutputIsIdenticalWithOneAndTwoThreads) {
  const SphereFixture f;
  RayCastSettings rs;
  rs.width = 96;
  rs.height = 80;
  rs.collect_samples = true;
  const std::vector<Light> rig = {
      {{2.0, 0.8}, 1.0, LightRole::Key}, {{-1.0, 0.5}, 0.4, LightRole::Fill}, {{0.5, 1.2}, 0.3, LightRole::Detail}};
  auto renderWith = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    return renderFrame(f.classified, f.grid, f.camera, rig, rs, LightingSettings{});
  };
  const RenderResult one = renderWith(1);
  const RenderResult two = renderWith(2);
  ASSERT_EQ(one.rgba.size(), two.rgba.size());
  for (std::size_t i = 0; i < one.rgba.size(); ++i) {
    ASSERT_EQ(one.rgba[i], two.rgba[i]) << "pixel " << i;
    ASSERT_EQ(one.illuminance[i], two.illuminance[i]);
    ASSERT_EQ(one.ratio[i], two.ratio[i]);
  }
  ASSERT_EQ(one.samples->samples.size(), two.samples->samples.size());
  for (std::size_t i = 0; i < one.samples->samples.size(); ++i) {
    ASSERT_EQ(one.samples->samples[i].visibility, two.samples->samples[i].visibility);
    ASSERT_EQ(one.samples->samples[i].position, two.samples->samples[i].position);
  }
}

// A detail light adds only its diffuse ratio (local effects only), so it reads no light
// volume: whatever volume it is given, the image is the same, and renderFrame builds none
// for it (one per direction of the key and fill lights).
TEST(RayCaster, DetailLightsReadNoLightVolume) {
  const SphereFixture f;
  RayCastSettings rs;
  rs.width = 64;
  rs.height = 56;
  const std::vector<Light> rig = {
      {{2.0, 0.8}, 1.0, LightRole::Key}, {{-1.0, 0.5}, 0.4, LightRole::Fill}, {{0.5, 1.2}, 0.3, LightRole::Detail}};
  EXPECT_EQ(lightVolumeCount(rig), 2);
  EXPECT_EQ(lightVolumeCount({rig[0], Light{rig[0].direction, 0.5, LightRole::Fill}, rig[2]}), 1);
  const auto volumeToward = [&](const Light& light) {
    return buildLightVolume(f.grid, worldLightDirection(f.camera, light.direction), LightingSettings{}.cone_aperture);
  };
  const LightVolume key = volumeToward(rig[0]), fill = volumeToward(rig[1]);
  const RenderResult without = renderVolume(
      f.classified, f.camera, {{rig[0], &key}, {rig[1], &fill}, {rig[2], nullptr}}, rs, LightingSettings{});
  // The key's volume given to the detail light: another direction's shadows entirely.
  const RenderResult misgiven =
      renderVolume(f.classified, f.camera, {{rig[0], &key}, {rig[1], &fill}, {rig[2], &key}}, rs, LightingSettings{});
  const RenderResult framed = renderFrame(f.classified, f.grid, f.camera, rig, rs, LightingSettings{});
  ASSERT_EQ(without.rgba.size(), misgiven.rgba.size());
  for (std::size_t i = 0; i < without.rgba.size(); ++i) {
    ASSERT_EQ(without.rgba[i], misgiven.rgba[i]) << "pixel " << i;
    ASSERT_EQ(without.rgba[i], framed.rgba[i]) << "pixel " << i;
  }
}

TEST(RayCaster, ViewSamplesComposeToThePixel) {
  // Eq. 1: the visibilities of a pixel's samples are its compositing weights, so they sum
  // to the accumulated opacity, and the depth lies among the samples' depths.
  const SphereFixture f;
  RayCastSettings rs;
  rs.width = rs.height = 64;
  rs.collect_samples = true;
  rs.min_sample_visibility = 0.0f;
  const RenderResult r = renderFrame(f.classified, f.grid, f.camera, lightPreset("headlight"), rs, LightingSettings{});
  const ViewSamples& vs = *r.samples;
  int foreground = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const PixelComposite& p = vs.pixel(x, y);
      double sum = 0.0;
      float nearest = INFINITY, farthest = 0.0f;
      for (std::uint32_t k = p.first_sample; k < p.first_sample + p.sample_count; ++k) {
        sum += vs.samples[k].visibility;
        nearest = std::min(nearest, vs.samples[k].depth);
        farthest = std::max(farthest, vs.samples[k].depth);
      }
      ASSERT_NEAR(sum, p.opacity, 1e-4) << x << "," << y;
      if (p.sample_count > 0) {
        ++foreground;
        ASSERT_GE(p.depth, nearest - 1e-3f);
        ASSERT_LE(p.depth, farthest + 1e-3f);
      }
    }
  EXPECT_GT(foreground, 64 * 64 / 6);
}

TEST(RayCaster, HeadlightShadesByTheNormalTowardTheEye) {
  // Facing surfaces are brighter than grazing ones under a headlight (ratio = n . v).
  const SphereFixture f;
  RayCastSettings rs;
  rs.width = rs.height = 128;
  const RenderResult r = renderFrame(f.classified, f.grid, f.camera, lightPreset("headlight"), rs, LightingSettings{});
  double facing = 0.0, grazing = 0.0;
  int n_facing = 0, n_grazing = 0;
  const EyeFrame frame = eyeFrame(f.camera);
  for (std::size_t i = 0; i < r.rgba.size(); ++i) {
    if (r.opacity[i] < 0.9f || glm::length(r.normal[i]) < 0.5f) continue;
    const double nv = glm::dot(glm::dvec3(r.normal[i]), frame.back);
    if (nv > 0.9) facing += r.ratio[i], ++n_facing;
    if (nv < 0.4 && nv > 0.0) grazing += r.ratio[i], ++n_grazing;
  }
  ASSERT_GT(n_facing, 20);
  ASSERT_GT(n_grazing, 5);
  EXPECT_GT(facing / n_facing, grazing / n_grazing + 0.2);
}

TEST(RayCaster, EmptySpaceSkippingIsExact) {
  // Skipping only passes over samples whose opacity is exactly zero: with every
  // macrocell marked visible (no skipping) the image is bit-identical.
  const SphereFixture f;
  ClassifiedVolume no_skipping = f.classified;
  std::fill(no_skipping.macrocell_empty_distance.begin(), no_skipping.macrocell_empty_distance.end(), 0);
  int empty_cells = 0;
  for (auto d : f.classified.macrocell_empty_distance) empty_cells += d > 0;
  ASSERT_GT(empty_cells, 100);  // the scene does have empty space to skip
  RayCastSettings rs;
  rs.width = 80;
  rs.height = 64;
  const std::vector<Light> rig = {{{2.0, 0.8}, 1.0, LightRole::Key}};
  const RenderResult skipped = renderFrame(f.classified, f.grid, f.camera, rig, rs, LightingSettings{});
  const RenderResult full = renderFrame(no_skipping, f.grid, f.camera, rig, rs, LightingSettings{});
  for (std::size_t i = 0; i < full.rgba.size(); ++i) {
    ASSERT_EQ(skipped.rgba[i], full.rgba[i]) << "pixel " << i;
    ASSERT_EQ(skipped.depth[i], full.depth[i]);
  }
}

TEST(RayCaster, RejectsRigsWithoutKeyLight) {
  const SphereFixture f;
  RayCastSettings rs;
  rs.width = rs.height = 8;
  EXPECT_THROW(
      renderVolume(f.classified, f.camera, {{{{0.0, 0.0}, 1.0, LightRole::Fill}, nullptr}}, rs, LightingSettings{}),
      std::invalid_argument);
  rs.width = 0;
  EXPECT_THROW(renderVolume(f.classified, f.camera, {{lightPreset("headlight")[0], nullptr}}, rs, LightingSettings{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace keylight
