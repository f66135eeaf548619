#include <keylight/render/ray_caster.h>
#include <keylight/render/sampling.h>
#include <keylight/render/shading.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace keylight {
namespace {

constexpr int kTileSize = 16;

// A light prepared for the inner loop: direction in world, grid-coordinate scale from
// the volume's grid to its light volume's grid.
struct PreparedLight {
  glm::vec3 to_light;
  float intensity;
  LightRole role;
  LightVolumeView ill;
  glm::vec3 grid_scale;  // volume grid coordinate -> light grid coordinate
  glm::vec3 lookup_offset;  // light grid units, toward the light (see below)
  bool has_volume;
};

// Colour and opacity of one full step, indexed by the sample value.
struct StepTable {
  std::vector<glm::vec4> entries;  // rgb, alpha for the step length
  float bins_per_value;
  float bin_offset;
};

inline glm::vec4 lookupStep(const StepTable& table, float value) {
  return interpolateTable(table.entries, value * table.bins_per_value + table.bin_offset);
}

struct Accumulator {
  glm::vec3 color{0.0f};
  float transmittance = 1.0f;
  float ill_sum = 0.0f, ratio_sum = 0.0f, vis_sum = 0.0f;
  float dominant_vis = 0.0f;
  glm::vec3 dominant_normal{0.0f};
  float dominant_depth = std::numeric_limits<float>::infinity();
  float half_depth = std::numeric_limits<float>::infinity();
};


// The rig's lights by role, prepared for the inner loop.
struct PreparedRig {
  const PreparedRig rig = prepareRig(volume, frame, lights, settings);

  const int W = settings.width, H = settings.height;
  const double step_world = settings.sample_step * volume.minSpacing();
  const float ambient = static_cast<float>(settings.ambient);
  const float t_stop = static_cast<float>(settings.early_termination);
  const glm::vec3 inv_spacing(1.0 / volume.spacing);
  const glm::dvec3 view_dir = -frame.back;
  // Gradient magnitudes below this are "no surface" (ratio 1): a millionth of the value
  // range per voxel.
  const float min_gradient =
      1e-6f * std::max(1e-12f, volume.max_value - volume.min_value) / static_cast<float>(volume.minSpacing());

  const StepTable step_lookup = stepTableFor(volume.transfer, step_world);

  RenderResult result;
  result.width = W;
  result.height = H;
  const std::size_t n_pixels = static_cast<std::size_t>(W) * H;
  result.rgba.assign(n_pixels, glm::vec4(0.0f));
  result.depth.assign(n_pixels, std::numeric_limits<float>::infinity());
  result.illuminance.assign(n_pixels, 0.0f);
  result.ratio.assign(n_pixels, 0.0f);
  result.normal.assign(n_pixels, glm::vec3(0.0f));
  result.opacity.assign(n_pixels, 0.0f);

  const int tiles_x = (W + kTileSize - 1) / kTileSize, tiles_y = (H + kTileSize - 1) / kTileSize;
  const int n_tiles = tiles_x * tiles_y;
  std::vector<std::vector<ViewSample>> tile_samples(settings.collect_samples ? n_tiles : 0);
  std::vector<PixelComposite> composites(settings.collect_samples ? n_pixels : 0);

  const glm::dvec3 box_max(volume.dims - 1);
  const double tan_half = std::tan(0.5 * camera.view_angle_deg * 3.14159265358979323846 / 180.0);
  const double aspect = static_cast<double>(W) / static_cast<double>(H);
  const int cell_shift = ClassifiedVolume::kMacrocellShift;
  const glm::vec3 grid_max(volume.dims - 1);

  const PixelRect cull = projectedBoxRect(volume, camera, frame, W, H);

  // The ray loop is compiled once per sample type; the samples are read in their own type.
  dispatchScalarType(volume.volume.source_type, [&](auto sample_type) {
  using T = decltype(sample_type);
  const GridView<T> samples = volume.grid<T>();
  tbb::parallel_for(0, n_tiles, [&](int tile) {
    const int tx0 = (tile % tiles_x) * kTileSize, ty0 = (tile / tiles_x) * kTileSize;
    for (int py = ty0; py < std::min(ty0 + kTileSize, H); ++py) {
      for (int px = tx0; px < std::min(tx0 + kTileSize, W); ++px) {
        const std::size_t pixel = static_cast<std::size_t>(py) * W + px;
        if (px < cull.x0 || px > cull.x1 || py < cull.y0 || py > cull.y1) continue;
        const double sx = (2.0 * (px + 0.5) / W - 1.0) * tan_half * aspect;
        const double sy = (1.0 - 2.0 * (py + 0.5) / H) * tan_half;
        const glm::dvec3 dir = glm::normalize(view_dir + sx * frame.right + sy * frame.up);
        // The ray in grid coordinates: g(t) = og + t * dg, t in world units.
        const glm::dvec3 og = (camera.position - volume.origin) / volume.spacing;
        const glm::dvec3 dg = dir / volume.spacing;
        double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
        bool hit = true;
        for (int a = 0; a < 3 && hit; ++a) {
          if (std::abs(dg[a]) < 1e-300) {
            if (og[a] < 0.0 || og[a] > box_max[a]) hit = false;
          } else {
            double ta = (0.0 - og[a]) / dg[a], tb = (box_max[a] - og[a]) / dg[a];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
          }
        }
        if (!hit || !(t1 > t0)) {
          if (settings.collect_samples) composites[pixel].depth = std::numeric_limits<float>::infinity();
          continue;
        }
        const double cos_view = glm::dot(dir, view_dir);  // world t -> eye-space depth
        const long n_steps = static_cast<long>(std::ceil((t1 - t0) / step_world - 1e-9));
        Accumulator acc;
        std::vector<ViewSample>* out = settings.collect_samples ? &tile_samples[tile] : nullptr;
        const std::uint32_t first_sample = out ? static_cast<std::uint32_t>(out->size()) : 0;

        // March in float grid coordinates: sample k sits at the midpoint of its segment,
        // u = k + 0.5 steps from the entry point (the last, shorter segment at its own
        // midpoint).
        const glm::vec3 p0(og + t0 * dg);
        const glm::vec3 dp(dg * step_world);
        const glm::vec3 inv_dp(dp.x != 0.0f ? 1.0f / dp.x : INFINITY, dp.y != 0.0f ? 1.0f / dp.y : INFINITY,
                               dp.z != 0.0f ? 1.0f / dp.z : INFINITY);
        const float last_fraction = static_cast<float>((t1 - t0) / step_world - (n_steps - 1));
        for (long k = 0; k < n_steps; ++k) {
          const bool last_step = k == n_steps - 1;
          const float u = last_step ? static_cast<float>(k) + 0.5f * last_fraction : static_cast<float>(k) + 0.5f;
          const glm::vec3 g = glm::clamp(p0 + u * dp, glm::vec3(0.0f), grid_max);
          // Empty-space skipping: jump to the first sample past the cube of empty
          // macrocells around this one (exact: the transfer function is zero for every
          // value those cells can produce).
          const glm::ivec3 c = glm::min(glm::ivec3(g) >> cell_shift, volume.macrocell_dims - 1);
          if (const int empty = volume.emptyDistance(c.x, c.y, c.z); empty > 0) {
            float u_exit = INFINITY;
            for (int a = 0; a < 3; ++a) {
              if (dp[a] > 0.0f)
                u_exit = std::min(u_exit, (static_cast<float>((c[a] + empty) << cell_shift) - p0[a]) * inv_dp[a]);
              else if (dp[a] < 0.0f)
                u_exit = std::min(u_exit, (static_cast<float>((c[a] - empty + 1) << cell_shift) - p0[a]) * inv_dp[a]);
            }
            if (!(u_exit < static_cast<float>(n_steps))) break;
            const long next = static_cast<long>(std::ceil(u_exit - 0.5f));
            k = std::max(k, next - 1);  // the loop's ++k makes it max(k + 1, next)
            continue;
          }
          const double t = t0 + static_cast<double>(u) * step_world;
          glm::vec4 sample = lookupStep(step_lookup, sampleValue(samples, g));
          if (sample.w <= 0.0f) continue;
          const glm::vec4 vg = sampleValueGradient(samples, g);
          if (last_step && last_fraction < 1.0f) {  // the ray's last, shorter step
            sample.w = 1.0f - std::pow(1.0f - sample.w, last_fraction);
          }
          const float alpha = sample.w;
          const glm::vec3 grad = glm::vec3(vg.y, vg.z, vg.w) * inv_spacing;
          const float gmag = std::sqrt(glm::dot(grad, grad));
          const bool has_normal = gmag > min_gradient;
          const glm::vec3 n = has_normal ? grad * (-1.0f / gmag) : glm::vec3(0.0f);

          const SampleShade shade = shadeSample(rig, g, n, has_normal);
          const float vis = acc.transmittance * alpha;
          acc.color += vis * shadeFactor(shade.diffuse, ambient) * glm::vec3(sample);
          acc.ill_sum += vis * shade.ill_after;
          acc.ratio_sum += vis * shade.ratio_after;
          acc.vis_sum += vis;
          const float depth = static_cast<float>(t * cos_view);
          if (vis > acc.dominant_vis) {
            acc.dominant_vis = vis;
            acc.dominant_normal = n;
            acc.dominant_depth = depth;
          }
          const float before = acc.transmittance;
          acc.transmittance *= 1.0f - alpha;
          if (before > 0.5f && acc.transmittance <= 0.5f) acc.half_depth = depth;
          if (out && vis >= settings.min_sample_visibility) {
            out->push_back(ViewSample{glm::vec3(volume.origin + glm::dvec3(g) * volume.spacing), n,
                                      glm::vec3(sample), vis, alpha, depth, gmag});
          }
          if (acc.transmittance < t_stop) break;
        }

        result.rgba[pixel] = glm::vec4(acc.color, 1.0f - acc.transmittance);
        result.opacity[pixel] = 1.0f - acc.transmittance;
        const float depth = std::isfinite(acc.half_depth) ? acc.half_depth : acc.dominant_depth;
        result.depth[pixel] = depth;
        result.normal[pixel] = acc.dominant_normal;
        if (acc.vis_sum > 0.0f) {
          result.illuminance[pixel] = acc.ill_sum / acc.vis_sum;
          result.ratio[pixel] = acc.ratio_sum / acc.vis_sum;
        }
        if (out) {
          PixelComposite& pc = composites[pixel];
          pc.opacity = 1.0f - acc.transmittance;
          pc.depth = depth;
          pc.dominant_normal = acc.dominant_normal;
          pc.dominant_visibility = acc.dominant_vis;
          pc.first_sample = first_sample;
          pc.sample_count = static_cast<std::uint32_t>(out->size()) - first_sample;
        }
      }
    }
  });
  });

  if (settings.collect_samples) result.samples = gatherViewSamples(tile_samples, composites, W, H, tiles_x);
  return result;
}

}  // namespace keylight
