#pragma once
// Global effects (Ill) of candidate light directions at a view's samples: the accurate
// way renders a light volume per direction; the simplified way (section 5) renders 13
// light volumes once per view and interpolates the 8 basis directions they give.

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/light_volume.h>

#include <array>
#include <vector>

namespace keylight {

// How light volumes are built for the planner; the renderer's settings, so that the
// planner scores what is rendered.
struct LightingModel {
  const ExtinctionGrid* extinction = nullptr;
  double aperture = 1.0471975511965976;  // pi / 3
  double lookup_offset_cells = 2.0;      // RayCastSettings::shadow_offset_cells
};

// Accurate: Ill of one world direction at every sample (one light volume).
std::vector<float> accurateIlluminance(const ViewContext& view, const LightingModel& model, const glm::dvec3& to_light);

// Section 5: the 8 basis directions in the eye frame (latitude 0; six at latitude pi/6,
// longitudes k pi/3; and a "mean" standing for latitude pi/3 and beyond, the mean of six
// light volumes at latitude pi/3, longitudes k pi/3): 13 light volumes in all.
struct BasisIlluminance {
  // [0] pole, [1..6] ring at pi/6 (longitude (k - 1) pi/3), [7] mean of the pi/3 ring.
  std::array<std::vector<float>, 8> ill;
};
BasisIlluminance basisIlluminance(const ViewContext& view, const LightingModel& model);

// Bilinear interpolation in (latitude, longitude) between the basis directions: between
// the pole and the pi/6 ring for latitude below pi/6 (linear in longitude between the two
// ring neighbours), between the ring and the mean up to pi/3, the mean beyond.
struct BasisWeights {
  std::array<float, 8> w{};
};
BasisWeights basisWeights(LonLat direction);
std::vector<float> interpolatedIlluminance(const BasisIlluminance& basis, LonLat direction);

}  // namespace keylight
