#pragma once
// The perception objectives of section 4 (Eqs. 1-16) over one view's samples. One named
// function per equation; readings of the ambiguous places are options, documented in
// docs/objectives.md with the reason for each default.

#include <keylight/planner/perception.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/view_samples.h>

#include <glm/glm.hpp>

#include <span>
#include <vector>

namespace keylight {

// Where the just-noticeable difference of Eq. 2 is evaluated (docs/objectives.md,
// reading 1 (per-pixel JND)): per sample, from L(i) = visibility(i) diffuse(i) (the
// literal reading, which clamps most samples to L = 1), or per pixel, from the pixel's composited
// perceived luminance (what the eye sees there), used for every sample of that pixel.
enum class JndReading { PerSample, PerPixel };

// Ill of one light direction at every sample of a view, as the renderer shades with it.
std::vector<float> sampleIlluminance(const ViewSamples& view, const LightVolume& light, double offset_cells);

// Eq. 1: perceived luminance L(i) = visibility(i) * Ill(i) * ratio(i) of every sample
// for one light, and the per-pixel composite sum_i L(i).
std::vector<float> pixelPerceivedLuminance(const ViewSamples& view, std::span<const float> ill,
                                           const glm::dvec3& to_light);

// Eq. 7: C_local = sum_i visibility(i) Ill(i) w_l(i) / dL(i), with w_l of Eq. 6. eye is
// the camera position (the eye ray of a sample points from it toward the eye).
double localShapePerception(const ViewSamples& view, std::span<const float> ill, const glm::dvec3& to_light,
                            const glm::dvec3& eye, JndReading jnd, const LocalShapeReading& reading);
// The same, given pixelPerceivedLuminance(view, ill, to_light) (read with
// JndReading::PerPixel only), for callers that have it already.
double localShapePerception(const ViewSamples& view, std::span<const float> ill, const glm::dvec3& to_light,
                            const glm::dvec3& eye, JndReading jnd, const LocalShapeReading& reading,
                            std::span<const float> pixel_luminance);

}  // namespace keylight
