#pragma once
// One frame, end to end: a light volume per light of the rig, then the ray cast.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/scene.h>

#include <vector>

namespace keylight {

struct FrameTimings {
  double light_volumes_s = 0.0;  // building every light volume of the frame
  double ray_cast_s = 0.0;
};

// Builds one light volume per light (lights sharing a direction share one) and renders.
RenderResult renderFrame(const ClassifiedVolume& volume, const ExtinctionGrid& extinction,
                         const Camera& camera, const std::vector<Light>& lights,
                         const RayCastSettings& settings, const LightingSettings& lighting,
                         FrameTimings* timings = nullptr);

}  // namespace keylight
