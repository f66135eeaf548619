#include <keylight/planner/view_context.h>
#include <keylight/render/lights.h>
#include <keylight/render/ray_caster.h>

#include <keylight/render/transfer_function.h>

#include <tbb/parallel_for.h>

#include <cmath>
#include <numbers>

namespace keylight {

glm::dvec3 ViewContext::project(const glm::dvec3& world) const {
  const glm::dvec3 e = world - camera.position;
  const double depth = -glm::dot(e, frame.back);
  if (depth <= 1e-12) return {0.0, 0.0, depth};
  const double aspect = static_cast<double>(width) / height;
  const double sx = glm::dot(e, frame.right) / depth / (tan_half * aspect);
  const double sy = glm::dot(e, frame.up) / depth / tan_half;
  return {(sx + 1.0) * 0.5 * width, (1.0 - sy) * 0.5 * height, depth};
}

ViewContext makeViewContext(const ClassifiedVolume& volume, const Camera& camera_in,
                            const ViewContextSettings& settings) {
  ViewContext view;
  view.camera = normalizedCamera(camera_in);
  view.frame = eyeFrame(view.camera);
  view.width = settings.width;
  view.height = settings.height;
  view.tan_half = std::tan(0.5 * view.camera.view_angle_deg * std::numbers::pi / 180.0);
  view.volume = &volume;
  view.step_world = settings.sample_step * volume.minSpacing();

  RayCastSettings rs;
  rs.width = settings.width;
  rs.height = settings.height;
  rs.sample_step = settings.sample_step;
  rs.collect_samples = true;
  rs.min_sample_visibility = 0.0f;  // keep the layer complete for the aerial term
  // The light does not matter for the samples' geometry; a headlight without a light
  // volume is the cheapest pass.
  RenderResult pass =
      renderVolume(volume, view.camera, {{lightPreset("headlight")[0], nullptr}}, rs, LightingSettings{});
  view.samples = std::move(*pass.samples);

  const std::size_t n = view.samples.pixels.size();
  view.surface_sample.assign(n, -1);
  view.surface_transmittance.assign(n, 1.0f);
  view.translucent.assign(view.samples.samples.size(), 0);
  view.opaque_sample.assign(n, -1);
  const double margin = settings.translucent_margin_voxels * volume.minSpacing();
  // Opaque: a slab one voxel thick would have opacity >= 0.5.
  const float opaque_tau = static_cast<float>(std::log(2.0) / volume.minSpacing());
  auto nearOpaque = [&](const glm::dvec3& p) {
    // The point itself, and `margin` away along the 6 axes and the 8 diagonals.
    if (extinctionAt(volume, p) >= opaque_tau) return true;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nonzero = (dx != 0) + (dy != 0) + (dz != 0);
          if (nonzero != 1 && nonzero != 3) continue;
          const glm::dvec3 d = glm::normalize(glm::dvec3(dx, dy, dz));
          if (extinctionAt(volume, p + margin * d) >= opaque_tau) return true;
        }
    return false;
  };
  // Pixels are independent (each writes its own entries): in parallel.
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t p) {
    const PixelComposite& px = view.samples.pixels[p];
    if (px.sample_count == 0) return;
    float transmittance = 1.0f;
    int surface = -1, dominant = -1;
    float best = -1.0f, before_surface = 1.0f;
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      const ViewSample& s = view.samples.samples[k];
      if (s.visibility > best) best = s.visibility, dominant = static_cast<int>(k);
      const float next = transmittance * (1.0f - s.alpha);
      if (surface < 0 && next <= 0.5f) {
        surface = static_cast<int>(k);
        before_surface = transmittance;
      }
      transmittance = next;
    }
    if (surface < 0) {
      surface = dominant;
      before_surface =
          view.samples.samples[dominant].visibility / std::max(1e-12f, view.samples.samples[dominant].alpha);
    }
    view.surface_sample[p] = surface;
    view.surface_transmittance[p] = before_surface;
    // Opaque surface: first sample whose extinction (recovered from its step opacity)
    // reaches opaque_tau.
    int opaque = -1;
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count && opaque < 0; ++k) {
      const double alpha = std::min(0.999999, static_cast<double>(view.samples.samples[k].alpha));
      if (-std::log1p(-alpha) / view.step_world >= opaque_tau) opaque = static_cast<int>(k);
    }
    view.opaque_sample[p] = opaque;
    if (opaque < 0) return;
    const float surface_depth = view.samples.samples[opaque].depth;
    for (std::uint32_t k = px.first_sample; k < static_cast<std::uint32_t>(opaque); ++k) {
      const ViewSample& s = view.samples.samples[k];
      if (s.depth >= surface_depth - static_cast<float>(margin)) break;
      view.translucent[k] = nearOpaque(glm::dvec3(s.position)) ? 0 : 1;
    }
  });
  for (const bool translucent_only : {false, true})
    view.aerial_layers[translucent_only] = aerialLayers(view, translucent_only);
  view.has_aerial_layers = true;
  return view;
}

std::vector<AerialLayer> aerialLayers(const ViewContext& view, bool translucent_only) {
  const std::size_t n = view.samples.pixels.size();
  std::vector<AerialLayer> per_pixel(n);
  std::vector<std::uint8_t> present(n, 0);
  auto material = [](const ViewSample& s) {
    const glm::dvec3 lab = linearRgbToLab(glm::dvec3(s.color));
    return glm::dvec3(lab.y / 128.0, lab.z / 128.0, s.alpha);
  };
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t p) {
    // The opaque surface seen through the layer; with the literal reading, the pixel's
    // surface (opacity 0.5) and every sample in front of it.
    const int surface = translucent_only ? view.opaque_sample[p] : view.surface_sample[p];
    if (surface < 0) return;
    const PixelComposite& px = view.samples.pixels[p];
    double transmittance = 1.0, wsum = 0.0;
    glm::dvec3 mean(0.0), mean_sq(0.0);
    int layer_samples = 0;
    for (std::uint32_t k = px.first_sample; k < static_cast<std::uint32_t>(surface); ++k) {
      if (translucent_only && !view.translucent[k]) continue;
      const ViewSample& s = view.samples.samples[k];
      transmittance *= 1.0 - s.alpha;
      const glm::dvec3 m = material(s);
      mean += static_cast<double>(s.visibility) * m;
      mean_sq += static_cast<double>(s.visibility) * m * m;
      wsum += s.visibility;
      ++layer_samples;
    }
    if (layer_samples == 0) return;
    const ViewSample& s = view.samples.samples[surface];
    const glm::dvec3 m = material(s);
    mean += static_cast<double>(s.visibility) * m;
    mean_sq += static_cast<double>(s.visibility) * m * m;
    wsum += s.visibility;
    if (wsum <= 0.0) return;
    mean /= wsum;
    const glm::dvec3 var = glm::max(mean_sq / wsum - mean * mean, glm::dvec3(0.0));
    per_pixel[p] = {static_cast<std::uint32_t>(p), surface, layer_samples * view.step_world,
                    1.0 / (var.x + var.y + var.z + 1e-3), transmittance};
    present[p] = 1;
  });
  std::vector<AerialLayer> layers;  // in pixel order, as Eq. 10's sums run
  for (std::size_t p = 0; p < n; ++p)
    if (present[p]) layers.push_back(per_pixel[p]);
  return layers;
}

const std::vector<AerialLayer>& aerialLayersFor(const ViewContext& view, bool translucent_only,
                                                std::vector<AerialLayer>& scratch) {
  if (view.has_aerial_layers) return view.aerial_layers[translucent_only];
  scratch = aerialLayers(view, translucent_only);
  return scratch;
}

}  // namespace keylight
