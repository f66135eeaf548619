#include <keylight/render/ray_caster.h>
#include <keylight/render/sampling.h>
#include <keylight/render/shading.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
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
  glm::vec3 grid_scale;     // volume grid coordinate -> light grid coordinate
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
  std::vector<PreparedLight> keys, fills, details;
  float key_intensity_total = 0.0f;
};

PreparedRig prepareRig(const ClassifiedVolume& volume, const EyeFrame& frame, const std::vector<LitLight>& lights,
                       const LightingSettings& lighting) {
  PreparedRig rig;
  for (const auto& lit : lights) {
    if (!(lit.light.intensity >= 0.0)) throw std::invalid_argument("light intensity must be non-negative");
    PreparedLight p;
    p.to_light = glm::vec3(worldFromEye(frame, eyeVectorFromLonLat(lit.light.direction)));
    p.intensity = static_cast<float>(lit.light.intensity);
    p.role = lit.light.role;
    p.has_volume = lit.light_volume != nullptr;
    if (p.has_volume) {
      p.ill = lit.light_volume->view();
      p.grid_scale = glm::vec3(glm::dvec3(lit.light_volume->dims - 1) / glm::dvec3(volume.dims - 1));
      // Illuminance is read lookup_offset_cells light-grid cells toward the light, so that
      // a surface is not shadowed by its own voxels (self-shadowing "acne", which shows the
      // data's slice terraces as stripes); shadows move by as much.
      const glm::dvec3 to_light = lit.light_volume->to_light;
      const double cell =
          std::max({lit.light_volume->spacing.x, lit.light_volume->spacing.y, lit.light_volume->spacing.z});
      p.lookup_offset = glm::vec3(lighting.lookup_offset_cells * cell * to_light / lit.light_volume->spacing);
    }
    switch (p.role) {
      case LightRole::Key:
        rig.key_intensity_total += p.intensity;
        rig.keys.push_back(p);
        break;
      case LightRole::Fill:
        rig.fills.push_back(p);
        break;
      case LightRole::Detail:
        rig.details.push_back(p);
        break;
    }
  }
  if (!(rig.key_intensity_total > 0.0f))
    throw std::invalid_argument("a light rig needs a key light with positive intensity");
  return rig;
}

// Opacity of a full step, tabulated beside the colour so the inner loop needs no exp.
StepTable stepTableFor(const TransferTable& tf, double step_world) {
  std::vector<glm::vec4> step_table(tf.entries.size());
  for (std::size_t i = 0; i < step_table.size(); ++i)
    step_table[i] =
        glm::vec4(glm::vec3(tf.entries[i]), 1.0f - std::exp(-tf.entries[i].w * static_cast<float>(step_world)));
  return StepTable{std::move(step_table), static_cast<float>(tf.inv_bin), static_cast<float>(-tf.x_min * tf.inv_bin)};
}

// The pixel rectangle (inclusive) that the volume's box projects into: pixels outside see
// only the background (a cheap cull before any per-ray work). The whole image when the
// eye is close enough that a corner lies behind it.
struct PixelRect {
  int x0, x1, y0, y1;
};
PixelRect projectedBoxRect(const ClassifiedVolume& volume, const Camera& camera, const EyeFrame& frame, int W, int H) {
  const glm::dvec3 box_max(volume.dims - 1);
  const glm::dvec3 view_dir = -frame.back;
  const double tan_half = std::tan(0.5 * camera.view_angle_deg * 3.14159265358979323846 / 180.0);
  const double aspect = static_cast<double>(W) / static_cast<double>(H);
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::dvec3 w = volume.origin + glm::dvec3(corner & 1 ? box_max.x : 0.0, corner & 2 ? box_max.y : 0.0,
                                                    corner & 4 ? box_max.z : 0.0) *
                                             volume.spacing;
    const glm::dvec3 e = w - camera.position;
    const double depth = glm::dot(e, view_dir);
    if (depth <= 1e-9) return PixelRect{0, W - 1, 0, H - 1};
    const double sx = glm::dot(e, frame.right) / depth / (tan_half * aspect);
    const double sy = glm::dot(e, frame.up) / depth / tan_half;
    x0 = std::min(x0, (sx + 1.0) * 0.5 * W);
    x1 = std::max(x1, (sx + 1.0) * 0.5 * W);
    y0 = std::min(y0, (1.0 - sy) * 0.5 * H);
    y1 = std::max(y1, (1.0 - sy) * 0.5 * H);
  }
  return PixelRect{
      static_cast<int>(std::max(0.0, std::floor(x0) - 1.0)), static_cast<int>(std::min(W - 1.0, std::ceil(x1) + 1.0)),
      static_cast<int>(std::max(0.0, std::floor(y0) - 1.0)), static_cast<int>(std::min(H - 1.0, std::ceil(y1) + 1.0))};
}

// Section 3 shading of one sample with light roles: accessories first (fill lights add
// Ill, detail lights add ratio), then each key light mixes them in. The diffuse factor and
// the key-weighted Ill_after and ratio_after.
struct SampleShade {
  float diffuse = 0.0f, ill_after = 0.0f, ratio_after = 0.0f;
};
inline SampleShade shadeSample(const PreparedRig& rig, const glm::vec3& g, const glm::vec3& n, bool has_normal) {
  auto illAt = [&](const PreparedLight& L) {
    return L.has_volume ? sampleLightVolume(L.ill, g * L.grid_scale + L.lookup_offset) : 1.0f;
  };
  AccessoryTerms accessories;
  for (const auto& L : rig.fills) {
    accessories.fill_weighted_ill += L.intensity * illAt(L);
    accessories.fill_intensity += L.intensity;
  }
  for (const auto& L : rig.details) {
    accessories.detail_weighted_ratio += L.intensity * diffuseRatio(glm::dot(n, L.to_light), has_normal);
    accessories.detail_intensity += L.intensity;
  }
  SampleShade shade;
  for (const auto& L : rig.keys) {
    const float w = L.intensity / rig.key_intensity_total;
    const float ia = illuminanceAfter(L.intensity, illAt(L), accessories);
    const float ra = ratioAfter(L.intensity, diffuseRatio(glm::dot(n, L.to_light), has_normal), accessories);
    shade.diffuse += w * ia * ra;
    shade.ill_after += w * ia;
    shade.ratio_after += w * ra;
  }
  return shade;
}

// The tiles' samples concatenated in tile order (the layout is the same for any thread
// count), each pixel's first sample moved to its place in the whole.
ViewSamples gatherViewSamples(std::vector<std::vector<ViewSample>>& tile_samples,
                              std::vector<PixelComposite>& composites, int W, int H, int tiles_x) {
  ViewSamples vs;
  vs.width = W;
  vs.height = H;
  const int n_tiles = static_cast<int>(tile_samples.size());
  std::size_t total = 0;
  std::vector<std::size_t> tile_base(n_tiles);
  for (int t = 0; t < n_tiles; ++t) {
    tile_base[t] = total;
    total += tile_samples[t].size();
  }
  vs.samples.reserve(total);
  for (auto& s : tile_samples) vs.samples.insert(vs.samples.end(), s.begin(), s.end());
  for (int py = 0; py < H; ++py)
    for (int px = 0; px < W; ++px) {
      const int tile = (py / kTileSize) * tiles_x + px / kTileSize;
      composites[static_cast<std::size_t>(py) * W + px].first_sample += static_cast<std::uint32_t>(tile_base[tile]);
    }
  vs.pixels = std::move(composites);
  return vs;
}

// Empty-space skipping: the ray parameter u (in steps from p0) where the ray leaves the
// cube of `empty` macrocells around cell c (exact: the transfer function is zero for every
// value those cells can produce).
inline float emptyCubeExit(const glm::ivec3& c, int empty, int cell_shift, const glm::vec3& p0, const glm::vec3& dp,
                           const glm::vec3& inv_dp) {
  float u_exit = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (dp[a] > 0.0f)
      u_exit = std::min(u_exit, (static_cast<float>((c[a] + empty) << cell_shift) - p0[a]) * inv_dp[a]);
    else if (dp[a] < 0.0f)
      u_exit = std::min(u_exit, (static_cast<float>((c[a] - empty + 1) << cell_shift) - p0[a]) * inv_dp[a]);
  }
  return u_exit;
}

// Front-to-back compositing of one sample (Eq. 1's visibility: the transmittance so far
// times its opacity) with its shaded colour; returns that visibility.
inline float accumulate(Accumulator& acc, float alpha, float shade_factor, const glm::vec3& colour,
                        const SampleShade& shade, const glm::vec3& n, float depth) {
  const float vis = acc.transmittance * alpha;
  acc.color += vis * shade_factor * colour;
  acc.ill_sum += vis * shade.ill_after;
  acc.ratio_sum += vis * shade.ratio_after;
  acc.vis_sum += vis;
  if (vis > acc.dominant_vis) {
    acc.dominant_vis = vis;
    acc.dominant_normal = n;
    acc.dominant_depth = depth;
  }
  const float before = acc.transmittance;
  acc.transmittance *= 1.0f - alpha;
  if (before > 0.5f && acc.transmittance <= 0.5f) acc.half_depth = depth;
  return vis;
}

// A result of the background everywhere: no colour, depth +inf.
RenderResult backgroundResult(int W, int H) {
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
  return result;
}

// Clips the ray g(t) = og + t dg (grid coordinates, t >= t0) to the box [0, box_max]
// (slab method); false when it misses.
bool clipRayToBox(const glm::dvec3& og, const glm::dvec3& dg, const glm::dvec3& box_max, double& t0, double& t1) {
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dg[a]) < 1e-300) {
      if (og[a] < 0.0 || og[a] > box_max[a]) return false;
    } else {
      double ta = (0.0 - og[a]) / dg[a], tb = (box_max[a] - og[a]) / dg[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
  }
  return t1 > t0;
}

// The pixel's depth: where the ray's opacity passes one half, else its dominant sample's.
float pixelDepth(const Accumulator& acc) { return std::isfinite(acc.half_depth) ? acc.half_depth : acc.dominant_depth; }

void storePixel(const Accumulator& acc, std::size_t pixel, RenderResult& result) {
  result.rgba[pixel] = glm::vec4(acc.color, 1.0f - acc.transmittance);
  result.opacity[pixel] = 1.0f - acc.transmittance;
  result.depth[pixel] = pixelDepth(acc);
  result.normal[pixel] = acc.dominant_normal;
  if (acc.vis_sum > 0.0f) {
    result.illuminance[pixel] = acc.ill_sum / acc.vis_sum;
    result.ratio[pixel] = acc.ratio_sum / acc.vis_sum;
  }
}

// The pixel's composite for ViewSamples: its samples are [first_sample, end_sample) of its tile's.
PixelComposite pixelComposite(const Accumulator& acc, std::uint32_t first_sample, std::uint32_t end_sample) {
  PixelComposite pc;
  pc.opacity = 1.0f - acc.transmittance;
  pc.depth = pixelDepth(acc);
  pc.dominant_normal = acc.dominant_normal;
  pc.dominant_visibility = acc.dominant_vis;
  pc.first_sample = first_sample;
  pc.sample_count = end_sample - first_sample;
  return pc;
}

}  // namespace

glm::vec3 RenderResult::over(std::size_t pixel, const glm::dvec3& background) const {
  const glm::vec4 c = rgba[pixel];
  return glm::vec3(c) + (1.0f - c.a) * glm::vec3(background);
}

glm::dvec3 worldLightDirection(const Camera& camera, const LonLat& direction) {
  return worldFromEye(eyeFrame(camera), eyeVectorFromLonLat(direction));
}

Ray pixelRay(const Camera& camera, int width, int height, double x, double y) {
  const Camera cam = normalizedCamera(camera);
  const EyeFrame frame = eyeFrame(cam);
  const double tan_half = std::tan(0.5 * cam.view_angle_deg * 3.14159265358979323846 / 180.0);
  const double aspect = static_cast<double>(width) / static_cast<double>(height);
  const double sx = (2.0 * (x + 0.5) / width - 1.0) * tan_half * aspect;
  const double sy = (1.0 - 2.0 * (y + 0.5) / height) * tan_half;
  return {cam.position, glm::normalize(-frame.back + sx * frame.right + sy * frame.up)};
}

double samplesPerRay(const Volume& volume, const RayCastSettings& settings) {
  const double diagonal = glm::length(volume.boundsMax() - volume.boundsMin());
  const double smallest = std::min({volume.spacing.x, volume.spacing.y, volume.spacing.z});
  return diagonal / (settings.sample_step * smallest);
}

void checkSampling(const Volume& volume, const RayCastSettings& settings, const std::string& source) {
  const double samples = samplesPerRay(volume, settings);
  if (samples <= kMaxSamplesPerRay) return;
  char text[320];
  std::snprintf(text, sizeof text,
                "a ray through the volume takes %.3g samples (sample_step %g of the smallest spacing %g over a "
                "diagonal of %g), more than %.0f: raise \"sample_step\" or check the volume's spacing",
                samples, settings.sample_step, std::min({volume.spacing.x, volume.spacing.y, volume.spacing.z}),
                glm::length(volume.boundsMax() - volume.boundsMin()), kMaxSamplesPerRay);
  throw std::runtime_error(source + ": " + text);
}

RenderResult renderVolume(const ClassifiedVolume& volume, const Camera& camera_in, const std::vector<LitLight>& lights,
                          const RayCastSettings& settings, const LightingSettings& lighting) {
  if (settings.width <= 0 || settings.height <= 0) throw std::invalid_argument("image size must be positive");
  if (!(settings.sample_step > 0.0)) throw std::invalid_argument("sample step must be positive");
  const Camera camera = normalizedCamera(camera_in);
  const EyeFrame frame = eyeFrame(camera);

  const PreparedRig rig = prepareRig(volume, frame, lights, lighting);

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

  RenderResult result = backgroundResult(W, H);
  const std::size_t n_pixels = static_cast<std::size_t>(W) * H;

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
          if (!clipRayToBox(og, dg, box_max, t0, t1)) {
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
            // Empty-space skipping (emptyCubeExit).
            const glm::ivec3 c = glm::min(glm::ivec3(g) >> cell_shift, volume.macrocell_dims - 1);
            if (const int empty = volume.emptyDistance(c.x, c.y, c.z); empty > 0) {
              const float u_exit = emptyCubeExit(c, empty, cell_shift, p0, dp, inv_dp);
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
            const float depth = static_cast<float>(t * cos_view);
            const float vis =
                accumulate(acc, alpha, shadeFactor(shade.diffuse, ambient), glm::vec3(sample), shade, n, depth);
            if (out && vis >= settings.min_sample_visibility) {
              out->push_back(ViewSample{glm::vec3(volume.origin + glm::dvec3(g) * volume.spacing), n, glm::vec3(sample),
                                        vis, alpha, depth, gmag});
            }
            if (acc.transmittance < t_stop) break;
          }

          storePixel(acc, pixel, result);
          if (out) composites[pixel] = pixelComposite(acc, first_sample, static_cast<std::uint32_t>(out->size()));
        }
      }
    });
  });

  if (settings.collect_samples) result.samples = gatherViewSamples(tile_samples, composites, W, H, tiles_x);
  return result;
}

}  // namespace keylight
