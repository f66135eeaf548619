#include <keylight/planner/objectives.h>

#include <tbb/parallel_for.h>

#include <stdexcept>

namespace keylight {
namespace {

void checkSizes(const ViewSamples& view, std::span<const float> ill) {
  if (ill.size() != view.samples.size())
    throw std::invalid_argument("objectives: one illuminance per view sample is needed");
}

}  // namespace

std::vector<float> sampleIlluminance(const ViewSamples& view, const LightVolume& light, double offset_cells) {
  std::vector<float> ill(view.samples.size());
  tbb::parallel_for(std::size_t{0}, view.samples.size(), [&](std::size_t i) {
    ill[i] = light.shadingIlluminanceAt(glm::dvec3(view.samples[i].position), offset_cells);
  });
  return ill;
}

std::vector<float> pixelPerceivedLuminance(const ViewSamples& view, std::span<const float> ill,
                                           const glm::dvec3& to_light) {
  checkSizes(view, ill);
  std::vector<float> luminance(view.pixels.size(), 0.0f);
  const glm::vec3 l(to_light);
  tbb::parallel_for(std::size_t{0}, view.pixels.size(), [&](std::size_t p) {
    const PixelComposite& px = view.pixels[p];
    double sum = 0.0;
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const ViewSample& s = view.samples[k];
      const bool has_normal = glm::dot(s.normal, s.normal) > 0.0f;
      const float ratio = has_normal ? std::max(0.0f, glm::dot(s.normal, l)) : 1.0f;
      sum += static_cast<double>(s.visibility) * ill[k] * ratio;  // Eq. 1
    }
    luminance[p] = static_cast<float>(sum);
  });
  return luminance;
}

double localShapePerception(const ViewSamples& view, std::span<const float> ill, const glm::dvec3& to_light,
                            const glm::dvec3& eye, JndReading jnd, const LocalShapeReading& reading) {
  checkSizes(view, ill);
  const std::vector<float> pixel_luminance =
      jnd == JndReading::PerPixel ? pixelPerceivedLuminance(view, ill, to_light) : std::vector<float>{};
  return localShapePerception(view, ill, to_light, eye, jnd, reading, pixel_luminance);
}

double localShapePerception(const ViewSamples& view, std::span<const float> ill, const glm::dvec3& to_light,
                            const glm::dvec3& eye, JndReading jnd, const LocalShapeReading& reading,
                            std::span<const float> pixel_luminance) {
  checkSizes(view, ill);
  if (jnd == JndReading::PerPixel && pixel_luminance.size() != view.pixels.size())
    throw std::invalid_argument("localShapePerception: one perceived luminance per pixel is needed");
  // Sum per pixel row, then over rows in order: the same result for any thread count.
  std::vector<double> row_sums(view.height, 0.0);
  tbb::parallel_for(0, view.height, [&](int y) {
    double row = 0.0;
    for (int x = 0; x < view.width; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * view.width + x;
      const PixelComposite& px = view.pixels[p];
      if (px.sample_count == 0) continue;
      const double pixel_jnd =
          jnd == JndReading::PerPixel ? justNoticeableDifference(perceivedLuminance8(pixel_luminance[p])) : 0.0;
      for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
        const ViewSample& s = view.samples[k];
        if (glm::dot(s.normal, s.normal) == 0.0f) continue;  // no surface, no diffuse gradient
        const glm::dvec3 n(s.normal);
        // Reading 2's gate before the angles: w_l would be 0 (localShapeWeight).
        if (reading.gate_attached_shadow && glm::dot(n, to_light) <= 0.0) continue;
        const glm::dvec3 v = glm::normalize(eye - glm::dvec3(s.position));
        const TangentAngles angles = tangentAngles(n, to_light, v);
        const double w = localShapeWeight(angles, reading);  // Eq. 6
        if (w == 0.0) continue;
        const double dl =
            jnd == JndReading::PerPixel
                ? pixel_jnd
                : justNoticeableDifference(perceivedLuminance8(s.visibility * ill[k] * std::max(0.0, angles.cos_ln)));
        row += s.visibility * ill[k] * w / dl;  // Eq. 7
      }
    }
    row_sums[y] = row;
  });
  double total = 0.0;
  for (double r : row_sums) total += r;
  return total;
}

}  // namespace keylight
