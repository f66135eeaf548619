#pragma once
// One frame, end to end: a light volume per light of the rig, then the ray cast.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/memory_budget.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/scene.h>

#include <vector>

namespace keylight {

struct FrameTimings {
  double light_volumes_s = 0.0;  // building every light volume of the frame
  double ray_cast_s = 0.0;
};

// Builds one light volume per key or fill light (lights sharing a direction share one;
// detail lights, which cast no shadow, need none) and renders.
RenderResult renderFrame(const ClassifiedVolume& volume, const ExtinctionGrid& extinction, const Camera& camera,
                         const std::vector<Light>& lights, const RayCastSettings& settings,
                         const LightingSettings& lighting, FrameTimings* timings = nullptr);

// What rendering frames of `scene` holds at its peak: the samples, the classification's
// tables and macrocells, the extinction grid, one light volume per distinct light
// direction (light_volumes), the frame's buffers. `axes`: the extinction grid's copies kept
// (buildExtinctionGrid).
MemoryEstimate frameMemoryEstimate(const Volume& volume, const Scene& scene, int light_volumes,
                                   SweepAxes axes = kAllSweepAxes);

// The number of light volumes renderFrame builds for these lights (one per direction of
// the key and fill lights).
int lightVolumeCount(const std::vector<Light>& lights);

}  // namespace keylight
