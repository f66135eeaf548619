// End to end through the library on the shared engine data set: read, classify, light
// volumes, ray cast. Checks that the frame shows the engine, that an oblique key light
// casts far more shadow than the headlight, and that those shadows lie on the far side
// of the structures from the light, whichever side it comes from.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <utility>
#include <vector>

#include "test_data.h"

namespace keylight {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kLightLon = 135.0 * kDeg, kLightLat = 50.0 * kDeg;  // upper left, 50 deg off the view axis
const glm::dvec3 kBackground(0.08, 0.08, 0.1);

double luminance(const glm::vec3& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

// The engine rendered once per suite at 160x160 from a 3/4 view: with the headlight,
// with an oblique key light, and with that light mirrored through the view axis.
struct Frames {
  RenderResult headlight, oblique, mirrored;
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
    auto key = [](double lon) { return std::vector<Light>{Light{{lon, kLightLat}, 1.0, LightRole::Key}}; };
    frames_->oblique = renderFrame(cv, grid, camera, key(kLightLon), rs, lighting);
    frames_->mirrored = renderFrame(cv, grid, camera, key(kLightLon - std::numbers::pi), rs, lighting);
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
// Measured: foreground share 0.157 in both frames; mean foreground luminance 0.291
// (headlight) and 0.216 (oblique) against the background's 0.081.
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
  }
}

// Headlight shadows are mostly hidden behind the surfaces that cast them; an oblique
// key light shows them. Measured shadowed share of the foreground (illuminance < 0.4):
// headlight 0.141, oblique 0.446. The headlight's share is not ~0: Ill is the
// visibility-weighted mean over the samples a ray crosses inside the material, and the
// 60-degree cone darkens crevices and grazing silhouettes (its foreground Ill peaks at
// 0.7-0.8, only 0.5 % of pixels reach 0.9); among pixels facing the light (ratio > 0.5)
// the shares are 0.039 and 0.166.
TEST_F(EndToEnd, ObliqueKeyLightCastsMoreShadowThanTheHeadlight) {
  const double head = shadowedShare(frames_->headlight), oblique = shadowedShare(frames_->oblique);
  EXPECT_LT(head, 0.25);
  EXPECT_GT(oblique, 0.30);
  EXPECT_GT(oblique, 2.0 * head);
}

// Shadowed pixels are darker in the image than lit pixels facing the light equally well
// (diffuse ratio > 0.5 for both), so the dark is the shadow, not the surface orientation.
// Measured mean luminance: shadowed 0.041 (380 pixels), unshadowed 0.416 (1905 pixels).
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
    } else {
      lit_sum += y;
      ++lit;
    }
  }
  ASSERT_GT(dark, 20u);
  ASSERT_GT(lit, 20u);
  EXPECT_LT(dark_sum / double(dark), 0.5 * lit_sum / double(lit)) << dark << " shadowed, " << lit << " lit pixels";
}

// Mean projection of shadowed and of lit foreground pixels (pixels from the image centre)
// onto the light's image-plane direction (cos lon, sin lon), x right and y up.
std::pair<double, double> meanProjection(const RenderResult& r, double lon) {
  const glm::dvec2 toward(std::cos(lon), std::sin(lon));
  double dark_sum = 0.0, lit_sum = 0.0;
  std::size_t dark = 0, lit = 0;
  for (int y = 0; y < r.height; ++y) {
    for (int x = 0; x < r.width; ++x) {
      const std::size_t i = std::size_t(y) * r.width + x;
      if (!foreground(r, i)) continue;
      // Row 0 is the top of the image: image y up is -row.
      const glm::dvec2 p(x + 0.5 - 0.5 * r.width, 0.5 * r.height - (y + 0.5));
      (shadowed(r, i) ? dark_sum : lit_sum) += glm::dot(p, toward);
      ++(shadowed(r, i) ? dark : lit);
    }
  }
  EXPECT_GT(dark, 20u);
  EXPECT_GT(lit, 20u);
  return {dark_sum / double(std::max<std::size_t>(dark, 1)), lit_sum / double(std::max<std::size_t>(lit, 1))};
}

// Shadows are cast away from the light: shadowed pixels lie further toward -direction
// than lit ones, for the upper-left light and for its lower-right mirror (so this is the
// light, not the engine's shape). Measured (shadowed, lit): upper left (-11.4, +5.9),
// lower right (-5.8, +14.2).
TEST_F(EndToEnd, ShadowsFallOnTheFarSideFromTheLight) {
  for (const auto& [frame, lon] :
       {std::pair{&frames_->oblique, kLightLon}, std::pair{&frames_->mirrored, kLightLon - std::numbers::pi}}) {
    const auto [dark, lit] = meanProjection(*frame, lon);
    EXPECT_LT(dark, lit - 5.0) << "light longitude " << lon / kDeg << " deg";
  }
}

}  // namespace
}  // namespace keylight
