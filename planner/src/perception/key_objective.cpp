#include <keylight/planner/key_objective.h>
#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>
#include <keylight/render/sampling.h>

#include "kernels/key_terms.h"
#include "kernels/shadow_march.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace keylight {
namespace {

// The first point toward the light where the optical depth from the surface reaches 1:
// the occluder that casts the shadow at the surface point (none: false).
bool findOccluder(const ClassifiedVolume& cv, const glm::dvec3& surface, const glm::dvec3& to_light,
                  glm::dvec3* occluder) {
  const double h = 0.5 * cv.minSpacing();
  const glm::dvec3 lo = cv.boundsMin(), hi = cv.boundsMax();
  // Leave the receiving surface first: two voxels toward the light.
  glm::dvec3 p = surface + 2.0 * cv.minSpacing() * to_light;
  double optical_depth = 0.0;
  for (int i = 0; i < 100000; ++i, p += h * to_light) {
    if (glm::any(glm::lessThan(p, lo)) || glm::any(glm::greaterThan(p, hi))) return false;
    optical_depth += extinctionAt(cv, p) * h;
    if (optical_depth >= 1.0) {
      *occluder = p;
      return true;
    }
  }
  return false;
}

}  // namespace

KeyObjectiveOptions KeyObjectiveOptions::literal() {
  KeyObjectiveOptions o;
  o.jnd = JndReading::PerSample;
  o.local = {false, false, 0.05};
  o.contour_min_contrast = 1e-6;
  o.min_shadow_length_px = 0.0;
  o.require_visible_caster = false;
  o.caster_search = CasterSearch::VolumeMarch;
  o.fisher_guard = false;
  o.shadow_amount = ShadowAmount::None;
  o.aerial_clamp = false;
  o.aerial_translucent_only = false;
  return o;
}

CandidateImage candidateImage(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light) {
  CandidateImage image;
  image.luminance = pixelPerceivedLuminance(view.samples, ill, to_light);
  image.illuminance.assign(view.samples.pixels.size(), 0.0f);
  tbb::parallel_for(std::size_t{0}, view.samples.pixels.size(), [&](std::size_t p) {
    const PixelComposite& px = view.samples.pixels[p];
    double num = 0.0, den = 0.0;
    for (std::uint32_t k = px.first_sample; k < px.first_sample + px.sample_count; ++k) {
      num += static_cast<double>(view.samples.samples[k].visibility) * ill[k];
      den += view.samples.samples[k].visibility;
    }
    image.illuminance[p] = den > 0.0 ? static_cast<float>(num / den) : 0.0f;
  });
  return image;
}

double shadowAmountFactor(double n, int foreground_pixels, const KeyObjectiveOptions& options) {
  return objective_math::kl_shadow_amount_factor(
      n, foreground_pixels, options.shadow_amount == ShadowAmount::None ? 0 : 1, options.shadow_amount_n0_per_sqrt_px);
}

double shadowTermOfPairs(std::span<const double> ds, std::span<const double> dv, std::span<const double> w,
                         int foreground_pixels, const KeyObjectiveOptions& options) {
  const double r = std::abs(weightedPearson(ds, dv, w));  // Eq. 9
  const double guarded = options.fisher_guard ? fisherLowerBound(r, effectiveSampleSize(w)) : r;
  double n = 0.0;
  if (options.shadow_amount == ShadowAmount::PairCount) n = static_cast<double>(ds.size());
  if (options.shadow_amount == ShadowAmount::EffectivePairCount) n = effectiveSampleSize(w);
  return guarded * shadowAmountFactor(n, foreground_pixels, options);
}

namespace {

// The view's depth buffer and visible surfaces as the simplified evaluator holds them
// (SimplifiedEvaluator::prepare, in the same float precision), so that
// CasterSearch::DepthBuffer marches exactly as the simplified planner does.
struct DepthBufferView {
  std::vector<float> depth;            // +inf where the ray meets nothing
  std::vector<glm::vec3> surface_eye;  // (right, up, depth) of the surface sample
  int foreground = 0;
};

DepthBufferView depthBufferView(const ViewContext& view) {
  const std::size_t n = static_cast<std::size_t>(view.width) * view.height;
  DepthBufferView d;
  d.depth.assign(n, std::numeric_limits<float>::infinity());
  d.surface_eye.assign(n, glm::vec3(0.0f));
  for (std::size_t p = 0; p < n; ++p) {
    if (view.surface_sample[p] < 0) continue;
    d.surface_eye[p] = kernels::surfaceEye(view, view.samples.samples[view.surface_sample[p]].position);
    d.depth[p] = view.samples.pixels[p].depth;
    ++d.foreground;
  }
  return d;
}

}  // namespace

double shadowPerception(const ViewContext& view, const CandidateImage& image, const glm::dvec3& to_light,
                        const KeyObjectiveOptions& options, int* pairs) {
  const int W = view.width, H = view.height;
  auto foreground = [&](int x, int y) { return view.inImage(x, y) && view.surface_sample[y * W + x] >= 0; };
  auto ill = [&](int x, int y) { return static_cast<double>(image.illuminance[y * W + x]); };
  // One derivative of Ill along an axis: central where both neighbours are foreground.
  auto derivative = [&](int x, int y, int dx, int dy) {
    const bool a = foreground(x - dx, y - dy), b = foreground(x + dx, y + dy);
    if (a && b) return 0.5 * (ill(x + dx, y + dy) - ill(x - dx, y - dy));
    if (b) return ill(x + dx, y + dy) - ill(x, y);
    if (a) return ill(x, y) - ill(x - dx, y - dy);
    return 0.0;
  };
  const bool depth_rule = options.caster_search == CasterSearch::DepthBuffer;
  const DepthBufferView db = depthBufferView(view);
  // The depth-buffer march's constants, as the simplified evaluator has them.
  const double voxel = view.volume->minSpacing();
  const kernels::ShadowMarchFrame frame = kernels::shadowMarchFrame(view, to_light, options);

  std::vector<double> ds, dv, w;
  std::vector<std::array<double, 3>> found(static_cast<std::size_t>(W) * H, {0.0, 0.0, -1.0});
  tbb::parallel_for(0, H, [&](int y) {
    for (int x = 0; x < W; ++x) {
      if (!foreground(x, y)) continue;
      const double contrast = std::hypot(derivative(x, y, 1, 0), derivative(x, y, 0, 1));
      if (contrast < options.contour_min_contrast) continue;
      const std::size_t p = static_cast<std::size_t>(y) * W + x;
      const ViewSample& s = view.samples.samples[view.surface_sample[p]];
      double length = 0.0, depth_difference = 0.0;
      if (depth_rule) {
        // CasterSearch::DepthBuffer: kernels::shadowMarch, set up as the simplified
        // evaluator sets it up (one pixel's footprint per step, from two voxels toward
        // the light, bounded by the volume's box); d_v reads the depth buffer at the
        // caster's projection: perceived depth.
        const double depth_p = db.depth[p];
        const double step = kernels::shadowMarchStep(voxel, depth_p, view.tan_half, H);
        kernels::ShadowPair pair;
        if (!kernels::depthBufferShadowPair(frame, db.depth.data(), glm::dvec3(db.surface_eye[p]),
                                            glm::dvec3(s.position), depth_p, step, x, y, options.min_shadow_length_px,
                                            &pair))
          continue;
        length = pair.ds;
        depth_difference = pair.dv;
      } else {
        const double receiver_depth = view.samples.pixels[p].depth;
        double caster_depth = 0.0;
        glm::dvec3 occluder;
        if (!findOccluder(*view.volume, glm::dvec3(s.position), to_light, &occluder)) continue;
        const glm::dvec3 iv = view.project(occluder);
        if (iv.z <= 0.0) continue;
        length = std::hypot(iv.x - (x + 0.5), iv.y - (y + 0.5));  // perceived d_s, pixels
        if (length < options.min_shadow_length_px) continue;
        const int cx = static_cast<int>(std::floor(iv.x)), cy = static_cast<int>(std::floor(iv.y));
        caster_depth = iv.z;  // geometric, when the caster is not required to be seen
        if (foreground(cx, cy)) {
          const double seen = view.samples.pixels[static_cast<std::size_t>(cy) * W + cx].depth;
          const bool visible = std::abs(seen - iv.z) <= options.caster_depth_tolerance_voxels * voxel;
          if (options.require_visible_caster && !visible) continue;
          if (visible) caster_depth = seen;  // perceived depth: what the depth buffer shows there
        } else if (options.require_visible_caster) {
          continue;
        }
        depth_difference = receiver_depth - caster_depth;
      }
      found[p] = {length, depth_difference,
                  kernels::shadowPairWeight(view.surface_transmittance[p], contrast, image.luminance[p])};  // Eq. 8
    }
  });
  for (const auto& f : found) {
    if (f[2] < 0.0) continue;
    ds.push_back(f[0]);
    dv.push_back(f[1]);
    w.push_back(f[2]);
  }
  if (pairs) *pairs = static_cast<int>(ds.size());
  return shadowTermOfPairs(ds, dv, w, db.foreground, options);  // Eq. 9, guarded, x F
}

double aerialPerception(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light,
                        const KeyObjectiveOptions& options, int* pixels) {
  const glm::vec3 l(to_light);
  // The layers are light-independent (ViewContext::aerial_layers).
  std::vector<AerialLayer> scratch;
  const std::vector<AerialLayer>& layers = aerialLayersFor(view, options.aerial_translucent_only, scratch);
  std::vector<double> dep(layers.size()), logc(layers.size()), w(layers.size());
  tbb::parallel_for(std::size_t{0}, layers.size(), [&](std::size_t j) {
    const AerialLayer& a = layers[j];
    const PixelComposite& px = view.samples.pixels[a.pixel];
    double veil = 0.0;
    for (std::uint32_t k = px.first_sample; k < static_cast<std::uint32_t>(a.surface); ++k) {
      if (options.aerial_translucent_only && !view.translucent[k]) continue;
      const ViewSample& s = view.samples.samples[k];
      veil += static_cast<double>(s.visibility) * ill[k] * kernels::diffuseRatio(s.normal, l);
    }
    const ViewSample& s = view.samples.samples[a.surface];
    dep[j] = a.dep;
    logc[j] = kernels::aerialLogContrast(veil, ill[a.surface], kernels::diffuseRatio(s.normal, l), a.transmittance);
    w[j] = a.weight;
  });
  if (pixels) *pixels = static_cast<int>(dep.size());
  return aerialTermOfPixels(dep, logc, w, options);
}

double aerialTermOfPixels(std::span<const double> dep, std::span<const double> logc, std::span<const double> w,
                          const KeyObjectiveOptions& options) {
  double r = weightedPearson(dep, logc, w);  // Eq. 10
  if (options.aerial_clamp) r = std::max(0.0, r);
  if (options.aerial_fisher_guard) r = std::copysign(fisherLowerBound(std::abs(r), effectiveSampleSize(w)), r);
  return r;
}

KeyLightTerms evaluateKeyLight(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light,
                               const KeyObjectiveOptions& options) {
  KeyLightTerms t;
  const CandidateImage image = candidateImage(view, ill, to_light);
  // The image's luminance is Eq. 1's per-pixel composite, which the per-pixel JND reads.
  t.local = localShapePerception(view.samples, ill, to_light, view.camera.position, options.jnd, options.local,
                                 image.luminance);
  t.shadow = shadowPerception(view, image, to_light, options, &t.shadow_pairs);
  t.aerial = aerialPerception(view, ill, to_light, options, &t.aerial_pixels);
  t.key = kernels::keyLightObjective(t.local, t.shadow, t.aerial, options.alpha);  // Eq. 3
  return t;
}

KeyLightTerms meanKeyLightTerms(std::span<const KeyLightTerms> terms) {
  if (terms.size() == 1) return terms[0];
  KeyLightTerms mean;
  if (terms.empty()) return mean;
  long long pairs = 0, pixels = 0;
  for (const KeyLightTerms& t : terms) {  // in view order, so the mean is the same for any thread count
    mean.local += t.local, mean.shadow += t.shadow, mean.aerial += t.aerial, mean.key += t.key;
    pairs += t.shadow_pairs, pixels += t.aerial_pixels;
  }
  const double n = static_cast<double>(terms.size());
  mean.local /= n, mean.shadow /= n, mean.aerial /= n, mean.key /= n;
  mean.shadow_pairs = static_cast<int>(pairs / static_cast<long long>(terms.size()));
  mean.aerial_pixels = static_cast<int>(pixels / static_cast<long long>(terms.size()));
  return mean;
}

}  // namespace keylight
