#pragma once
// CPU ray caster: perspective camera, front-to-back emission-absorption with trilinear
// sampling, opacity correction for the step length, early ray termination, empty-space
// skipping over the macrocell grid, multidirectional-occlusion lighting through one
// light volume per light, multithreaded over image tiles (deterministic: every pixel is
// computed by one thread in a fixed order, whatever the thread count).

#include <keylight/camera_paths/camera.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/view_samples.h>

#include <glm/glm.hpp>

#include <optional>
#include <string>
#include <vector>

namespace keylight {

struct RayCastSettings {
  int width = 512;
  int height = 512;
  double sample_step = 0.5;         // in units of the smallest voxel spacing
  double early_termination = 0.02;  // stop when visibility_acc falls below this
  double ambient = 0.0;
  glm::dvec3 background{0.0};
  bool collect_samples = false;         // fill RenderResult::samples
  float min_sample_visibility = 1e-4f;  // samples kept in ViewSamples
};

// The most samples one ray may take across the volume's bounding box: a 2048^3 volume's
// diagonal at the default step of half a voxel is about 7,100; a step so small (or a
// spacing so anisotropic) that a ray needs more is a mistake that would run for hours.
inline constexpr double kMaxSamplesPerRay = 65536.0;
// Samples a ray through the volume's bounding box diagonal takes at settings.sample_step.
double samplesPerRay(const Volume& volume, const RayCastSettings& settings);
// Throws std::runtime_error "SOURCE: ..." naming the need and what lowers it when a ray
// would take more than kMaxSamplesPerRay samples.
void checkSampling(const Volume& volume, const RayCastSettings& settings, const std::string& source);

// A light with its light volume (nullptr light volume: Ill = 1, no shadows).
struct LitLight {
  Light light;
  const LightVolume* light_volume = nullptr;
};

// Per-pixel images; row 0 is the top of the image.
struct RenderResult {
  int width = 0;
  int height = 0;
  std::vector<glm::vec4> rgba;         // linear, premultiplied by opacity, no background
  std::vector<float> depth;            // PixelComposite::depth
  std::vector<float> illuminance;      // visibility-weighted mean Ill_after
  std::vector<float> ratio;            // visibility-weighted mean ratio_after
  std::vector<glm::vec3> normal;       // dominant sample's normal
  std::vector<float> opacity;          // accumulated opacity
  std::optional<ViewSamples> samples;  // when RayCastSettings::collect_samples

  // Composited over a background colour, linear RGB.
  glm::vec3 over(std::size_t pixel, const glm::dvec3& background) const;
};

// World direction toward each light from its eye-frame longitude/latitude.
glm::dvec3 worldLightDirection(const Camera& camera, const LonLat& direction);

// `lighting` says how the light volumes are read (LightingSettings::lookup_offset_cells).
RenderResult renderVolume(const ClassifiedVolume& volume, const Camera& camera, const std::vector<LitLight>& lights,
                          const RayCastSettings& settings, const LightingSettings& lighting);

// Ray through the centre of pixel (x, y): origin at the eye, unit direction.
struct Ray {
  glm::dvec3 origin;
  glm::dvec3 direction;
};
Ray pixelRay(const Camera& camera, int width, int height, double x, double y);

}  // namespace keylight
