// End to end through the library on the shared engine data set: read, classify, light
// volumes, ray cast. Checks that the frame shows the engine, that an oblique key light
// casts shadows a headlight does not, and that those shadows lie on the far side of the
// structures from the light.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>

#include "test_data.h"

namespace keylight {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kLightLon = 135.0 * kDeg, kLightLat = 50.0 * kDeg;  // upper left, behind-ish the viewer
const glm::dvec3 kBackground(0.08, 0.08, 0.1);

double luminance(const glm::vec3& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

// The engine rendered once per suite at 160x160 from a 3/4 view, with the headlight and
// with an oblique key light.
struct Frames {
  RenderResult headlight, oblique;
};

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto data = test::dataDir();
    if (!std::filesystem::exists(data / "engine_256x256x110_uint8.nrrd")) return;
    const Volume volume = readVolume(data / "engine_256x256x110_uint8.nrrd");
    const ClassifiedVolume cv = classifyVolume(volume, loadTransferFunction(data / "tf/engine.json"));
    const ExtinctionGrid grid = buildExtinctionGrid(cv, 128);
    const Camera camera = frameVolume(volume, 30.0, 30.0, 25.0);
    RayCastSettings rs;
    rs.width = rs.height = 160;
    rs.background = kBackground;
    const LightingSettings lighting;
    frames_ = std::make_unique<Frames>();
    frames_->headlight = renderFrame(cv, grid, camera, lightPreset("headlight"), rs, lighting);
    frames_->oblique = renderFrame(cv, grid, camera, {Light{{kLightLon, kLightLat}, 1.0, LightRole::Key}}, rs, lighting);
  }
  static void TearDownTestSuite() { frames_.reset(); }
  void SetUp() override {
    if (!frames_) GTEST_SKIP() << "no engine data set under " << test::dataDir();
  }

  static inline std::unique_ptr<Frames> frames_;
};

bool foreground(const RenderResult& r, std::size_t i) { return r.opacity[i] > 0.5f; }
bool shadowed(const RenderResult& r, std::size_t i) { return foreground(r, i) && r.illuminance[i] < 0.4f; }

double shadowedShare(const RenderResult& r) {
  std::size_t fg = 0, dark = 0;
  for (std::size_t i = 0; i < r.opacity.size(); ++i) {
    fg += foreground(r, i);
    dark += shadowed(r, i);
  }
  return fg ? double(dark) / double(fg) : 0.0;
}

// The engine fills part of the frame, and is lit: brighter than the background.
// Measured: foreground share 0.361, mean foreground luminance 0.335 (headlight) and
// 0.232 (oblique) against background 0.080.
TEST_F(EndToEnd, FrameShowsTheLitVolume) {
  const double bg = luminance(glm::vec3(kBackground));
  for (const RenderResult* r : {&frames_->headlight, &frames_->oblique}) {
    std::size_t fg = 0;
    double sum = 0.0;
    for (std::size_t i = 0; i < r->opacity.size(); ++i) {
      if (!foreground(*r, i)) continue;
      ++fg;
      sum += luminance(r->over(i, kBackground));
    }
    const double share = double(fg) / double(r->opacity.size());
    EXPECT_GT(share, 0.05);
    EXPECT_LT(share, 0.95);
    ASSERT_GT(fg, 0u);
    EXPECT_GT(sum / double(fg), 2.0 * bg) << "foreground share " << share;
    std::printf("MEASURE share %.4f fglum %.4f bg %.4f\n", share, sum / double(fg), bg);
  }
}

// Headlight shadows are hidden behind the surfaces that cast them; an oblique key
// light shows them. Measured shadowed share of the foreground (illuminance < 0.4):
// headlight 0.000, oblique 0.246.
TEST_F(EndToEnd, ObliqueKeyLightCastsShadowsTheHeadlightDoesNot) {
  const double head = shadowedShare(frames_->headlight), oblique = shadowedShare(frames_->oblique);
  std::printf("MEASURE head %.4f oblique %.4f\n", head, oblique);
  EXPECT_LT(head, 0.01);
  EXPECT_GT(oblique, 0.05);
  EXPECT_GT(oblique, head + 0.05);
}

// Shadowed pixels are darker in the image than lit pixels facing the light equally well
// (diffuse ratio > 0.5 for both), so the dark is the shadow, not the surface orientation.
// Measured mean luminance: shadowed 0.000, lit 0.000.
TEST_F(EndToEnd, ShadowedPixelsAreDarkerThanLitOnesWithSimilarNormals) {
  const RenderResult& r = frames_->oblique;
  double dark_sum = 0.0, lit_sum = 0.0;
  std::size_t dark = 0, lit = 0;
  for (std::size_t i = 0; i < r.opacity.size(); ++i) {
    if (!foreground(r, i) || r.ratio[i] <= 0.5f) continue;
    const double y = luminance(r.over(i, kBackground));
    if (r.illuminance[i] < 0.4f) {
      dark_sum += y;
      ++dark;
    } else if (r.illuminance[i] > 0.7f) {
      lit_sum += y;
      ++lit;
    }
  }
  ASSERT_GT(dark, 20u);
  ASSERT_GT(lit, 20u);
  std::printf("MEASURE dark %.4f (%zu) lit %.4f (%zu)\n", dark_sum / dark, dark, lit_sum / lit, lit);
  EXPECT_LT(dark_sum / double(dark), 0.7 * lit_sum / double(lit)) << dark << " shadowed, " << lit << " lit pixels";
}

// The light comes from image direction (cos lon, sin lon) (x right, y up); shadows are
// cast away from it, so shadowed pixels project further toward -direction than lit ones.
// Measured mean projection (pixels from the image centre): shadowed 0.0, lit 0.0.
TEST_F(EndToEnd, ShadowsFallOnTheFarSideFromTheLight) {
  const RenderResult& r = frames_->oblique;
  const glm::dvec2 toward(std::cos(kLightLon), std::sin(kLightLon));
  double dark_sum = 0.0, lit_sum = 0.0;
  std::size_t dark = 0, lit = 0;
  for (int y = 0; y < r.height; ++y) {
    for (int x = 0; x < r.width; ++x) {
      const std::size_t i = std::size_t(y) * r.width + x;
      if (!foreground(r, i)) continue;
      // Row 0 is the top of the image: image y up is -row.
      const glm::dvec2 p(x + 0.5 - 0.5 * r.width, 0.5 * r.height - (y + 0.5));
      const double along = glm::dot(p, toward);
      if (r.illuminance[i] < 0.4f) {
        dark_sum += along;
        ++dark;
      } else {
        lit_sum += along;
        ++lit;
      }
    }
  }
  ASSERT_GT(dark, 20u);
  ASSERT_GT(lit, 20u);
  std::printf("MEASURE along dark %.3f (%zu) lit %.3f (%zu)\n", dark_sum / dark, dark, lit_sum / lit, lit);
  EXPECT_LT(dark_sum / double(dark), lit_sum / double(lit) - 3.0) << dark << " shadowed, " << lit << " lit pixels";
}

}  // namespace
}  // namespace keylight
