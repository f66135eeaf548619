#include <keylight/render/renderer.h>

#include <algorithm>
#include <chrono>
#include <memory>

namespace keylight {

RenderResult renderFrame(const ClassifiedVolume& volume, const ExtinctionGrid& extinction, const Camera& camera,
                         const std::vector<Light>& lights, const RayCastSettings& settings,
                         const LightingSettings& lighting, FrameTimings* timings) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  std::vector<std::unique_ptr<LightVolume>> volumes;
  std::vector<LitLight> lit;
  for (const Light& light : lights) {
    // A detail light adds only its diffuse ratio (section 3: local effects only) and reads
    // no illuminance, so it needs no light volume.
    if (light.role == LightRole::Detail) {
      lit.push_back({light, nullptr});
      continue;
    }
    const glm::dvec3 dir = worldLightDirection(camera, light.direction);
    const LightVolume* shared = nullptr;
    for (const auto& lv : volumes) {
      if (glm::length(lv->to_light - dir) < 1e-12) shared = lv.get();
    }
    if (!shared) {
      volumes.push_back(std::make_unique<LightVolume>(buildLightVolume(extinction, dir, lighting.cone_aperture)));
      shared = volumes.back().get();
    }
    lit.push_back({light, shared});
  }
  const auto t1 = Clock::now();
  RenderResult result = renderVolume(volume, camera, lit, settings, lighting);
  const auto t2 = Clock::now();
  if (timings) {
    timings->light_volumes_s = std::chrono::duration<double>(t1 - t0).count();
    timings->ray_cast_s = std::chrono::duration<double>(t2 - t1).count();
  }
  return result;
}

MemoryEstimate frameMemoryEstimate(const Volume& volume, const Scene& scene, int light_volumes, SweepAxes axes) {
  const int resolution = scene.lighting.light_volume_resolution;
  // The z copy is built first, whatever the axes, and the others from it.
  const int copies = 1 + int(axes[0]) + int(axes[1]);
  MemoryEstimate estimate;
  estimate.add("volume samples", volume.sampleBytes())
      .add("macrocells and tables", volume.voxelCount() / 64 + (std::size_t{1} << 20))
      .add("extinction grid", extinctionGridBytes(volume.dims, resolution, copies))
      .add("light volumes",
           static_cast<std::size_t>(std::max(light_volumes, 1)) * lightVolumeBytes(volume.dims, resolution))
      .add("image buffers", frameBufferBytes(scene.render.width, scene.render.height));
  return estimate;
}

int lightVolumeCount(const std::vector<Light>& lights) {
  std::vector<LonLat> seen;
  for (const Light& light : lights) {
    if (light.role == LightRole::Detail) continue;
    bool known = false;
    for (const LonLat& d : seen) known = known || (d.lon == light.direction.lon && d.lat == light.direction.lat);
    if (!known) seen.push_back(light.direction);
  }
  return static_cast<int>(seen.size());
}

}  // namespace keylight
