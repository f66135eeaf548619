#pragma once
// Everything about one view that the objectives need and that does not depend on the
// light: the camera, the ray caster's ViewSamples, the visible surface of each pixel, and
// the pixel's translucent layer in front of that surface (the aerial term's material).

#include <keylight/camera_paths/camera.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/view_samples.h>

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace keylight {

// One pixel of Eq. 10 (C_aerial): a pixel with a layer in front of its surface, and what
// of it does not depend on the light.
struct AerialLayer {
  std::uint32_t pixel = 0;
  int surface = -1;            // the sample seen through the layer
  double dep = 0.0;            // path length through the layer, world units
  double weight = 0.0;         // w_aerial: 1 / (variance of normalised (a*, b*, opacity) + 1e-3)
  double transmittance = 1.0;  // prod (1 - alpha) over the layer's samples
};

struct ViewContext {
  Camera camera;
  EyeFrame frame;
  int width = 0, height = 0;
  double tan_half = 0.0;    // tan(view angle / 2)
  double step_world = 1.0;  // ray step of the samples, world units
  const ClassifiedVolume* volume = nullptr;
  ViewSamples samples;
  // Per pixel: the sample where accumulated opacity first reaches 0.5 (else the one with
  // the largest visibility); -1 for an empty pixel.
  std::vector<int> surface_sample;
  // Per pixel: the first sample of opaque material (a voxel-thick slab of it would have
  // opacity >= 0.5), the surface that the aerial term sees through translucent layers;
  // -1 when the ray meets none.
  std::vector<int> opaque_sample;
  // Per pixel: visibility_acc in front of the surface sample (Eq. 8's visibility_acc(p)).
  std::vector<float> surface_transmittance;
  // Per sample: 1 if it belongs to a genuinely translucent layer in front of its pixel's
  // opaque surface (docs/objectives.md, reading 5 (translucent margin)): more than
  // `translucent_margin_voxels` in front of it along the ray, and no opaque material (a
  // voxel-thick slab of opacity >= 0.5) within that distance in 3D, which excludes the
  // soft edge ramp of opaque surfaces that grazing rays cross at silhouettes.
  std::vector<std::uint8_t> translucent;
  // The pixels of Eq. 10 in pixel order, for either reading of the layer (index:
  // KeyObjectiveOptions::aerial_translucent_only): aerialLayers(*this, reading).
  std::array<std::vector<AerialLayer>, 2> aerial_layers;
  bool has_aerial_layers = false;  // set by makeViewContext

  bool inImage(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  // Continuous pixel coordinates (x right, y down, pixel centres at +0.5) and eye-space
  // depth of a world point; depth <= 0 means behind the eye.
  glm::dvec3 project(const glm::dvec3& world) const;
};

struct ViewContextSettings {
  int width = 128, height = 128;           // the planner's image (the paper's depth buffer is 128^2)
  double sample_step = 0.5;                // voxels
  double translucent_margin_voxels = 1.5;  // docs/objectives.md, reading 5 (translucent margin)
};

ViewContext makeViewContext(const ClassifiedVolume& volume, const Camera& camera, const ViewContextSettings& settings);

// The pixels of Eq. 10 with their light-independent parts. translucent_only
// (docs/objectives.md, reading 5 (translucent margin)): the layer is the translucent
// samples in front of the opaque surface; otherwise every sample in front of the pixel's
// surface sample (the literal reading).
std::vector<AerialLayer> aerialLayers(const ViewContext& view, bool translucent_only);
// The view's stored layers for a reading (ViewContext::aerial_layers), or, for a view that
// makeViewContext did not make, aerialLayers computed into `scratch`.
const std::vector<AerialLayer>& aerialLayersFor(const ViewContext& view, bool translucent_only,
                                                std::vector<AerialLayer>& scratch);

}  // namespace keylight
