// No contraction of a * b + c into fused multiply-adds where a target allows them: the
// evaluator rounds as the reference of tests/support does.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("fp-contract=off")
#elif defined(__clang__)
#pragma clang fp contract(off)
#endif

#include <keylight/planner/perception.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/weighted_stats.h>

#include "kernels/key_terms.h"
#include "kernels/shadow_march.h"
#include "perception/shadow_march_lanes.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;

}  // namespace

SimplifiedEvaluator::SimplifiedEvaluator(const ViewContext& view, const LightingModel& model,
                                         const KeyObjectiveOptions& options, const SimplifiedSettings& settings)
    : view_(&view), options_(options) {
  prepare(basisIlluminance(view, model), settings);
}

SimplifiedEvaluator::SimplifiedEvaluator(const ViewContext& view, const BasisIlluminance& basis,
                                         const KeyObjectiveOptions& options, const SimplifiedSettings& settings)
    : view_(&view), options_(options) {
  prepare(basis, settings);
}

// The diffuse ratio each basis stands for: its direction's, or for the mean basis the
// mean of its six directions' ratios.
struct SimplifiedEvaluator::BasisRatios {
  std::array<std::vector<glm::vec3>, kMaxBasisCount> to_light;
  BasisRatios(const ViewContext& view, BasisLayout layout, int K) {
    const auto dirs = basisDirections(layout);
    for (int k = 0; k < K; ++k)
      for (const LonLat& d : dirs[k])
        to_light[k].push_back(glm::vec3(worldFromEye(view.frame, eyeVectorFromLonLat(d))));
  }
  float operator()(const ViewSample& s, int k) const {
    float r = 0.0f;
    for (const auto& l : to_light[k]) r += kernels::diffuseRatio(s.normal, l);
    return r / static_cast<float>(to_light[k].size());
  }
};

void SimplifiedEvaluator::prepare(const BasisIlluminance& basis, const SimplifiedSettings& settings) {
  const ViewContext& view = *view_;
  pixels_ = view.width * view.height;
  layout_ = basis.layout;
  basis_count_ = basis.count();
  const int K = basis_count_;
  const BasisRatios ratio(view, layout_, K);

  for (int k = 0; k < K; ++k) {
    pixel_ill_[k].assign(pixels_, 0.0f);
    pixel_luminance_[k].assign(pixels_, 0.0f);
  }
  surface_eye_.assign(pixels_, glm::vec3(0.0f));
  surface_world_.assign(pixels_, glm::vec3(0.0f));
  depth_buffer_.assign(pixels_, std::numeric_limits<float>::infinity());
  const int S = settings.normal_table_size;
  std::vector<std::array<double, kMaxBasisCount>> table(static_cast<std::size_t>(S) * S,
                                                        std::array<double, kMaxBasisCount>{});
  std::vector<glm::dvec3> table_normal(table.size(), glm::dvec3(0.0));
  preparePixels(basis, ratio, S, &table, &table_normal);
  prepareAerial(basis, ratio);
  prepareGradients();
  for (std::size_t b = 0; b < table.size(); ++b) {
    if (glm::length(table_normal[b]) == 0.0) continue;
    const glm::dvec3 ne = eyeFromWorld(view.frame, glm::normalize(table_normal[b]));
    bin_nx_.push_back(static_cast<float>(ne.x));
    bin_ny_.push_back(static_cast<float>(ne.y));
    bin_nz_.push_back(static_cast<float>(ne.z));
    for (int k = 0; k < K; ++k) bin_sum_[k].push_back(static_cast<float>(table[b][k]));
  }
  prepareShadow();
}

void SimplifiedEvaluator::preparePixels(const BasisIlluminance& basis, const BasisRatios& ratio, int S,
                                        std::vector<std::array<double, kMaxBasisCount>>* table_out,
                                        std::vector<glm::dvec3>* table_normal_out) {
  const ViewContext& view = *view_;
  const ViewSamples& vs = view.samples;
  const int K = basis_count_;
  std::vector<std::array<double, kMaxBasisCount>>& table = *table_out;
  std::vector<glm::dvec3>& table_normal = *table_normal_out;
  // The per-pixel quantities in parallel: the surface, the composites, and each sample's
  // term of the normal table; the table's sums then run bin by bin in scan order (as a
  // serial pass would), so the table is the same for any thread count.
  const std::size_t sample_count = vs.samples.size();
  // Each sample's normal-table bin (Eq. 7's sum regrouped by normal), and its place among
  // the bin's samples in scan order (pixel by pixel, each pixel's samples front to back).
  std::vector<int> sample_bin(sample_count, -1);
  tbb::parallel_for(std::size_t{0}, sample_count, [&](std::size_t i) {
    const ViewSample& s = vs.samples[i];
    if (glm::dot(s.normal, s.normal) == 0.0f) return;
    const glm::dvec3 ne = eyeFromWorld(view.frame, glm::dvec3(s.normal));
    const double theta = std::acos(std::clamp(ne.z, -1.0, 1.0)), phi = std::atan2(ne.y, ne.x);
    const int it = std::min(S - 1, static_cast<int>(theta / kPi * S));
    const int ip = std::min(S - 1, static_cast<int>((phi + kPi) / (2.0 * kPi) * S));
    sample_bin[i] = it * S + ip;
  });
  std::vector<std::size_t> bin_begin(table.size() + 1, 0);
  for (const int b : sample_bin)
    if (b >= 0) ++bin_begin[b + 1];
  for (std::size_t b = 0; b < table.size(); ++b) bin_begin[b + 1] += bin_begin[b];
  std::vector<std::uint32_t> slot(sample_count, 0);
  {
    std::vector<std::size_t> next(bin_begin.begin(), bin_begin.end() - 1);
    for (int p = 0; p < pixels_; ++p) {
      const PixelComposite& px = vs.pixels[p];
      for (std::uint32_t i = px.first_sample; i < px.first_sample + px.sample_count; ++i)
        if (sample_bin[i] >= 0) slot[i] = static_cast<std::uint32_t>(next[sample_bin[i]]++);
    }
  }
  // What each sample adds to its bin, written at its slot by the per-pixel pass below
  // and summed bin by bin in slot order after it: the sums of a serial pass in scan
  // order, bit for bit, for any thread count.
  struct BinTerm {
    glm::dvec3 normal;                         // visibility x normal
    std::array<double, kMaxBasisCount> local;  // visibility x Ill_k / dL_k
  };
  std::vector<BinTerm> bin_terms(bin_begin.back());
  const bool per_pixel_jnd = options_.jnd == JndReading::PerPixel;
  tbb::parallel_for(0, pixels_, [&](int p) {
    const PixelComposite& px = vs.pixels[p];
    if (view.surface_sample[p] >= 0) {
      surface_eye_[p] = kernels::surfaceEye(view, vs.samples[view.surface_sample[p]].position);
      surface_world_[p] = vs.samples[view.surface_sample[p]].position;
      depth_buffer_[p] = px.depth;
    }
    double vis_sum = 0.0;
    std::array<double, kMaxBasisCount> ill_sum{}, lum{};
    for (std::uint32_t i = px.first_sample; i < px.first_sample + px.sample_count; ++i) {
      const ViewSample& s = vs.samples[i];
      vis_sum += s.visibility;
      for (int k = 0; k < K; ++k) {
        ill_sum[k] += static_cast<double>(s.visibility) * basis.ill[k][i];
        lum[k] += static_cast<double>(s.visibility) * basis.ill[k][i] * ratio(s, k);  // Eq. 1
      }
    }
    std::array<double, kMaxBasisCount> pixel_jnd{};
    for (int k = 0; k < K; ++k) {
      pixel_ill_[k][p] = vis_sum > 0.0 ? static_cast<float>(ill_sum[k] / vis_sum) : 0.0f;
      pixel_luminance_[k][p] = static_cast<float>(lum[k]);
      if (per_pixel_jnd) pixel_jnd[k] = justNoticeableDifference(perceivedLuminance8(lum[k]));
    }
    for (std::uint32_t i = px.first_sample; i < px.first_sample + px.sample_count; ++i) {
      if (sample_bin[i] < 0) continue;
      const ViewSample& s = vs.samples[i];
      BinTerm& t = bin_terms[slot[i]];
      t.normal = static_cast<double>(s.visibility) * glm::dvec3(s.normal);
      for (int k = 0; k < K; ++k) {
        const double dl =
            per_pixel_jnd ? pixel_jnd[k]
                          : justNoticeableDifference(perceivedLuminance8(s.visibility * basis.ill[k][i] * ratio(s, k)));
        t.local[k] = static_cast<double>(s.visibility) * basis.ill[k][i] / dl;
      }
    }
  });
  tbb::parallel_for(std::size_t{0}, table.size(), [&](std::size_t b) {
    for (std::size_t j = bin_begin[b]; j < bin_begin[b + 1]; ++j) {
      table_normal[b] += bin_terms[j].normal;
      for (int k = 0; k < K; ++k) table[b][k] += bin_terms[j].local[k];
    }
  });
}

void SimplifiedEvaluator::prepareAerial(const BasisIlluminance& basis, const BasisRatios& ratio) {
  const ViewContext& view = *view_;
  const ViewSamples& vs = view.samples;
  const int K = basis_count_;
  // Aerial pixels (Eq. 10): the view's layers (aerialPerception's pixels, in pixel order)
  // with each basis's veil and surface illuminance.
  std::vector<AerialLayer> scratch;
  const std::vector<AerialLayer>& layers = aerialLayersFor(view, options_.aerial_translucent_only, scratch);
  aerial_.resize(layers.size());
  tbb::parallel_for(std::size_t{0}, layers.size(), [&](std::size_t j) {
    const AerialLayer& layer = layers[j];
    const PixelComposite& px = vs.pixels[layer.pixel];
    AerialPixel& a = aerial_[j];
    a = AerialPixel{};
    for (std::uint32_t i = px.first_sample; i < static_cast<std::uint32_t>(layer.surface); ++i) {
      if (options_.aerial_translucent_only && !view.translucent[i]) continue;
      const ViewSample& s = vs.samples[i];
      for (int k = 0; k < K; ++k) a.veil[k] += s.visibility * basis.ill[k][i] * ratio(s, k);
    }
    a.dep = layer.dep;
    a.weight = layer.weight;
    a.transmittance = layer.transmittance;
    a.surface_normal = vs.samples[layer.surface].normal;
    for (int k = 0; k < K; ++k) a.surface_ill[k] = basis.ill[k][layer.surface];
  });
}

void SimplifiedEvaluator::prepareGradients() {
  const ViewContext& view = *view_;
  const int K = basis_count_;
  // Image gradients of each basis Ill image: central differences where both neighbours
  // are foreground, one-sided at the edges of the foreground (as shadowPerception).
  {
    const int W = view.width, H = view.height;
    auto fg = [&](int x, int y) { return view.inImage(x, y) && view.surface_sample[y * W + x] >= 0; };
    tbb::parallel_for(0, K, [&](int k) {
      grad_x_[k].assign(pixels_, 0.0f);
      grad_y_[k].assign(pixels_, 0.0f);
      const std::vector<float>& ill = pixel_ill_[k];
      auto derivative = [&](int x, int y, int dx, int dy) {
        const bool a = fg(x - dx, y - dy), b = fg(x + dx, y + dy);
        const float c = ill[y * W + x];
        if (a && b) return 0.5f * (ill[(y + dy) * W + x + dx] - ill[(y - dy) * W + x - dx]);
        if (b) return ill[(y + dy) * W + x + dx] - c;
        if (a) return c - ill[(y - dy) * W + x - dx];
        return 0.0f;
      };
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          if (!fg(x, y)) continue;
          grad_x_[k][y * W + x] = derivative(x, y, 1, 0);
          grad_y_[k][y * W + x] = derivative(x, y, 0, 1);
        }
    });
  }
}

void SimplifiedEvaluator::prepareShadow() {
  const ViewContext& view = *view_;
  const int W = view.width, H = view.height;
  const int K = basis_count_;
  const double voxel = view.volume->minSpacing();
  for (int p = 0; p < pixels_; ++p) {
    if (view.surface_sample[p] < 0) continue;
    fg_pixel_.push_back(p);
    for (int k = 0; k < K; ++k) {
      fg_grad_x_[k].push_back(grad_x_[k][p]);
      fg_grad_y_[k].push_back(grad_y_[k][p]);
      fg_luminance_[k].push_back(pixel_luminance_[k][p]);
    }
    const double depth_p = depth_buffer_[p];
    fg_step_.push_back(kernels::shadowMarchStep(voxel, depth_p, view.tan_half, H));
    for (int a = 0; a < 3; ++a) {
      fg_eye_[a].push_back(static_cast<double>(surface_eye_[p][a]));
      fg_world_[a].push_back(static_cast<double>(surface_world_[p][a]));
    }
  }
  // Room for the vector lanes' loads past the last pixel (kernels::ForegroundPixels).
  const std::size_t padded = fg_pixel_.size() + kernels::MarchRays::kPadding;
  fg_step_.resize(padded, 0.0);
  for (int a = 0; a < 3; ++a) fg_eye_[a].resize(padded, 0.0), fg_world_[a].resize(padded, 0.0);
  std::vector<float> dilated(pixels_, std::numeric_limits<float>::infinity());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float m = std::numeric_limits<float>::infinity();
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (view.inImage(x + dx, y + dy)) m = std::min(m, depth_buffer_[(y + dy) * W + x + dx]);
      dilated[y * W + x] = m;
    }
  wedge_min_depth_.assign(static_cast<std::size_t>(8) * pixels_, 0.0f);
  tbb::parallel_for(0, 8, [&](int o) {
    kernels::wedgeMinDepth(dilated.data(), W, H, o, wedge_min_depth_.data() + static_cast<std::size_t>(o) * pixels_);
  });
}

void SimplifiedEvaluator::setVectorMarch(bool on) { vector_march_ = on; }

double SimplifiedEvaluator::localTerm(const BasisWeights& beta, const int* used, int n_used,
                                      const glm::dvec3& le) const {
  // C_local from the normal table (Eq. 7), the eye ray taken as the view axis.
  double local = 0.0;
  const std::size_t bins = bin_nx_.size();
  if (options_.local.tangent_plane) {
    // localShapeWeightViewAxis's tangent-plane form, in float: the weight of each bin once
    // (this loop vectorises), then per basis the sum over bins in bin order, the bases
    // side by side (each sum in the same order and precision as one at a time).
    const float lx = static_cast<float>(le.x), ly = static_cast<float>(le.y), lz = static_cast<float>(le.z);
    const bool gate = options_.local.gate_attached_shadow;
    thread_local std::vector<float> weight;
    weight.resize(bins);
    float* wb = weight.data();
    const float* nx = bin_nx_.data();
    const float* ny = bin_ny_.data();
    const float* nzs = bin_nz_.data();
    for (std::size_t b = 0; b < bins; ++b)
      wb[b] = kernels::viewAxisTangentWeight(nx[b], ny[b], nzs[b], lx, ly, lz, gate);
    float total[kMaxBasisCount] = {};
    int j = 0;
    for (; j + 3 <= n_used; j += 3) {
      const float *s0 = bin_sum_[used[j]].data(), *s1 = bin_sum_[used[j + 1]].data(),
                  *s2 = bin_sum_[used[j + 2]].data();
      float t0 = 0.0f, t1 = 0.0f, t2 = 0.0f;
      for (std::size_t b = 0; b < bins; ++b) {
        t0 += wb[b] * s0[b];
        t1 += wb[b] * s1[b];
        t2 += wb[b] * s2[b];
      }
      total[j] = t0, total[j + 1] = t1, total[j + 2] = t2;
    }
    for (; j + 2 <= n_used; j += 2) {
      const float *s0 = bin_sum_[used[j]].data(), *s1 = bin_sum_[used[j + 1]].data();
      float t0 = 0.0f, t1 = 0.0f;
      for (std::size_t b = 0; b < bins; ++b) {
        t0 += wb[b] * s0[b];
        t1 += wb[b] * s1[b];
      }
      total[j] = t0, total[j + 1] = t1;
    }
    for (; j < n_used; ++j) {
      const float* s0 = bin_sum_[used[j]].data();
      float t0 = 0.0f;
      for (std::size_t b = 0; b < bins; ++b) t0 += wb[b] * s0[b];
      total[j] = t0;
    }
    for (j = 0; j < n_used; ++j) local += beta.w[used[j]] * static_cast<double>(total[j]);
  } else {
    for (std::size_t b = 0; b < bins; ++b) {
      const double w = localShapeWeightViewAxis(glm::dvec3(bin_nx_[b], bin_ny_[b], bin_nz_[b]), le, options_.local);
      if (w == 0.0) continue;
      double sum = 0.0;
      for (int j = 0; j < n_used; ++j) sum += beta.w[used[j]] * bin_sum_[used[j]][b];
      local += w * sum;
    }
  }
  return local;
}

double SimplifiedEvaluator::aerialTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& l,
                                       int* pixels) const {
  // C_aerial (Eq. 10). The buffers are the thread's, reused from direction to direction.
  thread_local std::vector<double> dep, logc, wa;
  dep.clear(), logc.clear(), wa.clear();
  const glm::vec3 lf(l);
  for (const AerialPixel& a : aerial_) {
    double veil = 0.0, surface_ill = 0.0;
    for (int j = 0; j < n_used; ++j) {
      veil += beta.w[used[j]] * a.veil[used[j]];
      surface_ill += beta.w[used[j]] * a.surface_ill[used[j]];
    }
    dep.push_back(a.dep);
    logc.push_back(
        kernels::aerialLogContrast(veil, surface_ill, kernels::diffuseRatio(a.surface_normal, lf), a.transmittance));
    wa.push_back(a.weight);
  }
  *pixels = static_cast<int>(dep.size());
  return aerialTermOfPixels(dep, logc, wa, options_);
}

SimplifiedEvaluator::DirectionInputs SimplifiedEvaluator::directionInputs(LonLat direction) const {
  DirectionInputs in;
  in.beta = basisWeights(direction, layout_);
  for (int k = 0; k < basis_count_; ++k)
    if (in.beta.w[k] != 0.0f) in.used[in.n_used++] = k;
  in.le = eyeVectorFromLonLat(direction);
  in.to_light = worldFromEye(view_->frame, in.le);
  in.l_eye = kernels::shadowMarchFrame(*view_, in.to_light, options_).l_eye;
  return in;
}

KeyLightTerms SimplifiedEvaluator::evaluate(LonLat direction) const {
  const DirectionInputs in = directionInputs(direction);
  const BasisWeights& beta = in.beta;
  const int* used = in.used.data();
  const int n_used = in.n_used;
  KeyLightTerms t;
  t.local = localTerm(beta, used, n_used, in.le);
  t.shadow = shadowTerm(beta, used, n_used, in.to_light, &t.shadow_pairs);
  t.aerial = aerialTerm(beta, used, n_used, in.to_light, &t.aerial_pixels);
  t.key = kernels::keyLightObjective(t.local, t.shadow, t.aerial, options_.alpha);  // Eq. 3
  return t;
}

double SimplifiedEvaluator::shadowTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& l,
                                       int* pairs) const {
  const ViewContext& view = *view_;
  // C_shadow on the depth buffer (Eqs. 8-9), over the foreground pixels only (the others
  // never enter), in scan order as the reference.
  const int W = view.width, H = view.height;
  const std::size_t F = fg_pixel_.size();
  // The image gradient of the interpolated Ill is the interpolation of the basis
  // gradients (the derivative is linear), precomputed per basis in prepare(); summed in
  // the same order and precision as the reference.
  thread_local std::vector<float> grad_x, grad_y;  // the thread's, reused from direction to direction
  grad_x.assign(F + kernels::MarchRays::kPadding, 0.0f), grad_y.assign(F + kernels::MarchRays::kPadding, 0.0f);
  for (int j = 0; j < n_used; ++j) {
    const float w = beta.w[used[j]];
    const float* gxk = fg_grad_x_[used[j]].data();
    const float* gyk = fg_grad_y_[used[j]].data();
    for (std::size_t i = 0; i < F; ++i) {
      grad_x[i] += w * gxk[i];
      grad_y[i] += w * gyk[i];
    }
  }
  thread_local std::vector<double> ds, dv, ws;
  ds.clear(), dv.clear(), ws.clear();
  const kernels::ShadowMarchFrame frame = kernels::shadowMarchFrame(view, l, options_);
  const double sx = frame.sx, sy = frame.sy, tolerance = frame.tolerance, thickness = frame.thickness;
  const double min_contrast2 = options_.contour_min_contrast * options_.contour_min_contrast;
  // The contour pixels (in scan order) and their marches toward the light, in eye
  // coordinates (right, up, depth), one pixel's footprint at a time.
  thread_local kernels::MarchRays rays;
  thread_local kernels::MarchHits hits;
  thread_local std::vector<double> ray_pixel;
  rays.reset(F);
  ray_pixel.resize(F + kernels::MarchRays::kPadding);
  kernels::ForegroundPixels fg;
  for (int a = 0; a < 3; ++a) fg.eye[a] = fg_eye_[a].data(), fg.world[a] = fg_world_[a].data();
  fg.step = fg_step_.data(), fg.count = F;
  if (vector_march_)
    kernels::shadowContourRaysInLanes(fg, grad_x.data(), grad_y.data(), min_contrast2, frame, pixels_, &rays,
                                      ray_pixel.data());
  else
    kernels::shadowContourRays(fg, grad_x.data(), grad_y.data(), min_contrast2, frame, pixels_, &rays,
                               ray_pixel.data());
  hits.found.assign(rays.size(), 0);
  hits.q.resize(rays.size());
  // The early stop needs a falling depth along the ray (de.z < 0, the same sign for all).
  const float* wedge = frame.l_eye.z < 0.0 ? wedge_min_depth_.data() : nullptr;
  if (vector_march_)
    kernels::shadowMarchRaysInLanes(rays, depth_buffer_.data(), wedge, W, H, sx, sy, tolerance, thickness, &hits);
  else
    kernels::shadowMarchRays(rays, depth_buffer_.data(), wedge, W, H, sx, sy, tolerance, thickness, &hits);
  for (std::size_t r = 0; r < rays.size(); ++r) {
    if (!hits.found[r]) continue;
    const std::size_t i = static_cast<std::size_t>(ray_pixel[r]);
    const int p = fg_pixel_[i];
    kernels::ShadowPair pair;
    if (!kernels::shadowPairAt(hits.q[r], p % W, p / W, depth_buffer_[p], options_.min_shadow_length_px, &pair))
      continue;
    const double gx = grad_x[i], gy = grad_y[i];
    const double contrast = std::sqrt(gx * gx + gy * gy);
    double lum = 0.0;
    for (int j = 0; j < n_used; ++j) lum += beta.w[used[j]] * fg_luminance_[used[j]][i];
    ds.push_back(pair.ds);
    dv.push_back(pair.dv);
    ws.push_back(kernels::shadowPairWeight(view.surface_transmittance[p], contrast, lum));  // Eq. 8
  }
  *pairs = static_cast<int>(ds.size());
  // Eq. 9 with the guard and the amount factor, as the accurate evaluator has it.
  return shadowTermOfPairs(ds, dv, ws, static_cast<int>(fg_pixel_.size()), options_);
}

}  // namespace keylight
