#pragma once
// What one view of the volume gives the planner (Eqs. 1-16 of the paper): for every
// pixel, the samples that contribute to it, with the light-independent quantities of
// each, and per-pixel composites. Light-dependent values (Ill of a direction, ratio of
// a direction) are computed from these by the planner for any candidate light.

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace keylight {

// One ray sample that contributes to a pixel.
struct ViewSample {
  glm::vec3 position;  // world
  glm::vec3 normal;    // unit, -gradient direction (outward from dense material); 0 if none
  glm::vec3 color;     // transfer-function colour
  float visibility;    // Eq. 1: visibility_acc(i) * alpha_i, the compositing weight
  float alpha;         // opacity of the sample for the step length
  float depth;         // distance from the eye along the view axis (eye-space z), world units
  float gradient_magnitude;
};

// Per-pixel composites of the same pass.
struct PixelComposite {
  float opacity = 0.0f;             // accumulated opacity, 1 - visibility_acc at the ray's end
  float depth = 0.0f;               // eye-space depth where opacity first reaches 0.5, else of the
                                    // dominant sample; +inf for an empty pixel
  glm::vec3 dominant_normal{0.0f};  // normal of the sample with the largest visibility
  float dominant_visibility = 0.0f;
  std::uint32_t first_sample = 0;  // range [first_sample, first_sample + sample_count)
  std::uint32_t sample_count = 0;
};

// Samples of all pixels, pixel-major; row 0 is the top of the image.
struct ViewSamples {
  int width = 0;
  int height = 0;
  std::vector<PixelComposite> pixels;  // width * height
  std::vector<ViewSample> samples;

  const PixelComposite& pixel(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
};

}  // namespace keylight
