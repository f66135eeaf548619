#include <keylight/planner/scene_budget.h>
#include <keylight/render/view_samples.h>
#include <keylight/render/volume_level.h>

#include <algorithm>
#include <cmath>

namespace keylight {

double boxFootprintPixels(const glm::dvec3& box_min, const glm::dvec3& box_max, const Camera& camera_in, int width,
                          int height) {
  const Camera camera = normalizedCamera(camera_in);
  const EyeFrame frame = eyeFrame(camera);
  const double tan_half = std::tan(0.5 * glm::radians(camera.view_angle_deg));
  const double aspect = static_cast<double>(width) / height;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? box_max.x : box_min.x, (c & 2) ? box_max.y : box_min.y,
                       (c & 4) ? box_max.z : box_min.z);
    const glm::dvec3 e = p - camera.position;
    const double depth = -glm::dot(e, frame.back);
    if (depth <= 1e-12) return std::max(width, height);  // the box surrounds the eye's plane
    const double px = (glm::dot(e, frame.right) / depth / (tan_half * aspect) + 1.0) * 0.5 * width;
    const double py = (1.0 - glm::dot(e, frame.up) / depth / tan_half) * 0.5 * height;
    x0 = std::min(x0, px), x1 = std::max(x1, px), y0 = std::min(y0, py), y1 = std::max(y1, py);
  }
  const double w = std::clamp(x1, 0.0, double(width)) - std::clamp(x0, 0.0, double(width));
  const double h = std::clamp(y1, 0.0, double(height)) - std::clamp(y0, 0.0, double(height));
  return std::max(w, h);
}

int lightVolumeResolutionFor(const glm::ivec3& volume_dims, const glm::dvec3& box_min, const glm::dvec3& box_max,
                             const Camera& camera, int image_width, int image_height, int max_resolution) {
  const int voxels = std::max({volume_dims.x, volume_dims.y, volume_dims.z});
  const int footprint =
      static_cast<int>(std::ceil(boxFootprintPixels(box_min, box_max, camera, image_width, image_height) - 1e-9));
  return std::max(2, std::min({max_resolution, voxels, footprint}));
}

int lightVolumeResolutionFor(const ClassifiedVolume& volume, const Camera& camera, int image_width, int image_height,
                             int max_resolution) {
  const glm::dvec3 box_max = volume.origin + glm::dvec3(volume.dims - 1) * volume.spacing;
  return lightVolumeResolutionFor(volume.dims, volume.origin, box_max, camera, image_width, image_height,
                                  max_resolution);
}

int plannerLightVolumeResolution(const ClassifiedVolume& volume, const Camera& camera, int view_size,
                                 int scene_resolution) {
  return lightVolumeResolutionFor(volume, camera, view_size, view_size,
                                  std::min(scene_resolution, kMaxBasisLightVolume));
}

int plannerVolumeMaxVoxels(int view_size, int max_voxels_per_axis) {
  return max_voxels_per_axis > 0 ? std::max(2, max_voxels_per_axis) : std::max(2, 2 * view_size);
}

Volume plannerVolumeLevel(const Volume& volume, int view_size, int max_voxels_per_axis) {
  return volumeLevel(volume, plannerVolumeMaxVoxels(view_size, max_voxels_per_axis));
}

MemoryEstimate planMemoryEstimate(const Volume& volume, const Volume& level, int light_volume_resolution, int view_size,
                                  int phases) {
  // Visible samples the ray caster keeps per pixel of the planner's view: a generous
  // bound for translucent scenes (opaque ones keep a few).
  constexpr std::size_t kSamplesPerPixel = 64;
  const std::size_t view_pixels = static_cast<std::size_t>(phases) * phases * view_size * view_size;
  MemoryEstimate need;
  need.add("volume samples", volume.sampleBytes())
      .add("planner level", level.dims != volume.dims ? level.sampleBytes() : 0)
      .add("extinction grids", 2 * extinctionGridBytes(level.dims, light_volume_resolution))
      .add("planner view", view_pixels * kSamplesPerPixel * sizeof(ViewSample));
  return need;
}

int plannerImageSizeFor(int output_image_size, int max_size) {
  return std::max(1, std::min(output_image_size, max_size));
}

}  // namespace keylight
