// The render overlay: where the light-direction gizmo paints, in which colours, and that
// it leaves the rest of the image alone.

#include <keylight/plot/overlay.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace keylight {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kW = 320, kH = 240;

// A mid-dark grey image with a faint pattern, so that "unchanged" means something.
std::vector<std::uint8_t> testImage() {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(kW) * kH * 3);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      for (int c = 0; c < 3; ++c)
        img[(static_cast<std::size_t>(y) * kW + x) * 3 + c] = static_cast<std::uint8_t>(40 + (x + 3 * y + 7 * c) % 23);
  return img;
}

struct Px {
  int r, g, b;
};
Px at(const std::vector<std::uint8_t>& img, int x, int y) {
  const std::size_t i = (static_cast<std::size_t>(y) * kW + x) * 3;
  return {img[i], img[i + 1], img[i + 2]};
}
bool redDominant(Px p) { return p.r > 120 && p.r > p.g + 60 && p.r > p.b + 60; }
bool greenDominant(Px p) { return p.g > 120 && p.g > p.r + 60 && p.g > p.b + 40; }

// Counts pixels in [x0, x1) x [y0, y1) (clipped to the image) that satisfy pred.
template <class Pred>
int count(const std::vector<std::uint8_t>& img, double x0, double x1, double y0, double y1, Pred pred) {
  int n = 0;
  for (int y = std::max(0, int(std::floor(y0))); y < std::min(kH, int(std::ceil(y1))); ++y)
    for (int x = std::max(0, int(std::floor(x0))); x < std::min(kW, int(std::ceil(x1))); ++x) n += pred(at(img, x, y));
  return n;
}

TEST(Overlay, KeyLightToTheRightPaintsRedRightOfCentreOnly) {
  auto img = testImage();
  const std::vector<Light> lights{Light{{0.0, 60.0 * kDeg}, 0.75, LightRole::Key}};
  drawLightOverlay(img, kW, kH, lights, OverlayOptions{});
  const GizmoLayout g = lightGizmoLayout(kW, kH, OverlayOptions{});
  ASSERT_GT(g.radius, 20.0);
  // The arrow runs right along the centre row to R sin 60 deg; the label is beyond it.
  EXPECT_GT(count(img, g.cx + 3, g.cx + g.radius, g.cy - 3, g.cy + 4, redDominant), 20);
  EXPECT_EQ(count(img, 0, g.cx - 2, 0, kH, redDominant), 0);
}

TEST(Overlay, FillLightUpPaintsGreenAboveCentre) {
  auto img = testImage();
  const std::vector<Light> lights{Light{{90.0 * kDeg, 45.0 * kDeg}, 0.25, LightRole::Fill}};
  drawLightOverlay(img, kW, kH, lights, OverlayOptions{});
  const GizmoLayout g = lightGizmoLayout(kW, kH, OverlayOptions{});
  EXPECT_GT(count(img, g.cx - 3, g.cx + 4, g.cy - g.radius, g.cy - 3, greenDominant), 15);
  EXPECT_EQ(count(img, 0, kW, g.cy + 2, kH, greenDominant), 0);
  EXPECT_EQ(count(img, 0, kW, 0, kH, redDominant), 0);
}

TEST(Overlay, HeadlightIsADotAtTheCentre) {
  auto img = testImage();
  const std::vector<Light> lights{Light{{0.0, 0.0}, 1.0, LightRole::Key}};
  drawLightOverlay(img, kW, kH, lights, OverlayOptions{});
  const GizmoLayout g = lightGizmoLayout(kW, kH, OverlayOptions{});
  const int cx = int(std::lround(g.cx)), cy = int(std::lround(g.cy));
  EXPECT_TRUE(redDominant(at(img, cx, cy)));
  // A compact dot, no arrow: nothing red far from the centre except the label, which
  // sits up and to the right.
  EXPECT_GT(count(img, g.cx - 3, g.cx + 4, g.cy - 3, g.cy + 4, redDominant), 20);
  EXPECT_EQ(count(img, 0, g.cx - 0.2 * g.radius, 0, kH, redDominant), 0);
  EXPECT_EQ(count(img, 0, kW, g.cy + 0.2 * g.radius, kH, redDominant), 0);
}

TEST(Overlay, LightBehindAndDetailColours) {
  auto img = testImage();
  const std::vector<Light> lights{Light{{180.0 * kDeg, 110.0 * kDeg}, 0.2, LightRole::Detail}};
  drawLightOverlay(img, kW, kH, lights, OverlayOptions{});
  const GizmoLayout g = lightGizmoLayout(kW, kH, OverlayOptions{});
  auto lightBlue = [](Px p) { return p.b > 200 && p.b > p.r + 60 && p.g > p.r + 40; };
  EXPECT_GT(count(img, g.cx - g.radius, g.cx - 3, g.cy - 3, g.cy + 4, lightBlue), 5);
  EXPECT_EQ(count(img, g.cx + 2, kW, 0, kH, lightBlue), 0);
}

TEST(Overlay, ImageAwayFromTheGizmoIsUnchanged) {
  const auto before = testImage();
  auto img = before;
  const std::vector<Light> lights{
      Light{{10.0 * kDeg, 50.0 * kDeg}, 0.75, LightRole::Key},
      Light{{-90.0 * kDeg, 75.0 * kDeg}, 0.25, LightRole::Fill}, Light{{0.0, 110.0 * kDeg}, 0.21, LightRole::Detail},
      Light{{180.0 * kDeg, 110.0 * kDeg}, 0.21, LightRole::Detail}, Light{{0.0, 0.0}, 0.25, LightRole::Key}};
  OverlayOptions opt;
  opt.show_key_grid = opt.show_accessory_grid = true;
  drawLightOverlay(img, kW, kH, lights, opt);
  EXPECT_NE(img, before);
  const GizmoLayout g = lightGizmoLayout(kW, kH, opt);
  // Everything right of the gizmo plus its margin (room for a label, as left of it), and
  // everything above it likewise, is byte-identical.
  const int x_clear = int(std::ceil(g.cx + g.radius + (g.cx - g.radius))) + 2;
  const int y_clear = int(std::floor(g.cy - g.radius - (kH - g.cy - g.radius))) - 2;
  ASSERT_LT(x_clear, kW);
  ASSERT_GT(y_clear, 0);
  int changed = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      if (x >= x_clear || y < y_clear) {
        const Px a = at(before, x, y), b = at(img, x, y);
        changed += a.r != b.r || a.g != b.g || a.b != b.b;
      }
  EXPECT_EQ(changed, 0);
}

TEST(Overlay, EmptyLightListChangesNothing) {
  const auto before = testImage();
  auto img = before;
  OverlayOptions opt;
  opt.show_key_grid = opt.show_accessory_grid = true;
  drawLightOverlay(img, kW, kH, {}, opt);
  EXPECT_EQ(img, before);
}

TEST(Overlay, RejectsMismatchedBuffers) {
  std::vector<std::uint8_t> img(10);
  const std::vector<Light> lights{Light{{0.0, 0.0}, 1.0, LightRole::Key}};
  EXPECT_THROW(drawLightOverlay(img, kW, kH, lights, OverlayOptions{}), std::invalid_argument);
  auto ok = testImage();
  OverlayOptions bad;
  bad.scale = 0.0;
  EXPECT_THROW(drawLightOverlay(ok, kW, kH, lights, bad), std::invalid_argument);
}

}  // namespace
}  // namespace keylight
