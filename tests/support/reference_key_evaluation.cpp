// The reference of SimplifiedEvaluator::evaluate() (reference_planner.h): the same terms
// from the same tables by the straightforward evaluation. Built as simplified_evaluator.cpp
// is, without multiply-add contraction (tests/CMakeLists.txt), so that the formulas of
// planner/src/kernels/ round here as they do in the library.

#include "reference_planner.h"

#include <keylight/planner/perception.h>
#include <keylight/planner/weighted_stats.h>

#include "kernels/key_terms.h"
#include "kernels/shadow_march.h"

#include <cmath>
#include <vector>

namespace keylight {

KeyLightTerms SimplifiedEvaluatorReference::evaluate(const SimplifiedEvaluator& e, LonLat direction) {
  const ViewContext& view = *e.view_;
  const BasisWeights beta = basisWeights(direction, e.layout_);
  int used[kMaxBasisCount], n_used = 0;
  for (int k = 0; k < e.basis_count_; ++k)
    if (beta.w[k] != 0.0f) used[n_used++] = k;
  const glm::dvec3 l = worldFromEye(view.frame, eyeVectorFromLonLat(direction));
  KeyLightTerms t;
  t.local = localTerm(e, beta, used, n_used, eyeVectorFromLonLat(direction));
  t.shadow = shadowTerm(e, beta, used, n_used, l, &t.shadow_pairs);
  t.aerial = aerialTerm(e, beta, used, n_used, l, &t.aerial_pixels);
  t.key = kernels::keyLightObjective(t.local, t.shadow, t.aerial, e.options_.alpha);  // Eq. 3
  return t;
}

double SimplifiedEvaluatorReference::localTerm(const SimplifiedEvaluator& e, const BasisWeights& beta, const int* used,
                                               int n_used, const glm::dvec3& le) {
  // C_local from the normal table (Eq. 7), the eye ray taken as the view axis.
  const KeyObjectiveOptions& options = e.options_;
  double local = 0.0;
  const std::size_t bins = e.bin_nx_.size();
  if (options.local.tangent_plane) {
    // localShapeWeightViewAxis's tangent-plane form, in float over the bins, one basis at
    // a time.
    const float lx = static_cast<float>(le.x), ly = static_cast<float>(le.y), lz = static_cast<float>(le.z);
    const bool gate = options.local.gate_attached_shadow;
    for (int j = 0; j < n_used; ++j) {
      const float beta_k = beta.w[used[j]];
      const float* sums = e.bin_sum_[used[j]].data();
      float total = 0.0f;
      for (std::size_t b = 0; b < bins; ++b)
        total += kernels::viewAxisTangentWeight(e.bin_nx_[b], e.bin_ny_[b], e.bin_nz_[b], lx, ly, lz, gate) * sums[b];
      local += beta_k * static_cast<double>(total);
    }
  } else {
    for (std::size_t b = 0; b < bins; ++b) {
      const double w =
          localShapeWeightViewAxis(glm::dvec3(e.bin_nx_[b], e.bin_ny_[b], e.bin_nz_[b]), le, options.local);
      if (w == 0.0) continue;
      double sum = 0.0;
      for (int j = 0; j < n_used; ++j) sum += beta.w[used[j]] * e.bin_sum_[used[j]][b];
      local += w * sum;
    }
  }
  return local;
}

double SimplifiedEvaluatorReference::shadowTerm(const SimplifiedEvaluator& e, const BasisWeights& beta, const int* used,
                                                int n_used, const glm::dvec3& l, int* pairs) {
  // C_shadow on the depth buffer (Eqs. 8-9), every pixel in scan order.
  const ViewContext& view = *e.view_;
  const KeyObjectiveOptions& options = e.options_;
  const int W = view.width, H = view.height;
  const int pixels = e.pixels_;
  // The image gradient of the interpolated Ill is the interpolation of the basis
  // gradients (the derivative is linear), precomputed per basis in prepare().
  std::vector<float> grad_x(pixels, 0.0f), grad_y(pixels, 0.0f);
  for (int j = 0; j < n_used; ++j) {
    const float w = beta.w[used[j]];
    const float* gxk = e.grad_x_[used[j]].data();
    const float* gyk = e.grad_y_[used[j]].data();
    for (int p = 0; p < pixels; ++p) {
      grad_x[p] += w * gxk[p];
      grad_y[p] += w * gyk[p];
    }
  }
  auto luminanceAt = [&](int p) {
    double lum = 0.0;
    for (int j = 0; j < n_used; ++j) lum += beta.w[used[j]] * e.pixel_luminance_[used[j]][p];
    return lum;
  };
  std::vector<double> ds, dv, ws;
  const double voxel = view.volume->minSpacing();
  const kernels::ShadowMarchFrame frame = kernels::shadowMarchFrame(view, l, options);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const int p = y * W + x;
      if (view.surface_sample[p] < 0) continue;
      const double gx = grad_x[p], gy = grad_y[p];
      if (gx * gx + gy * gy < options.contour_min_contrast * options.contour_min_contrast) continue;
      const double contrast = std::sqrt(gx * gx + gy * gy);
      const double depth_p = e.depth_buffer_[p];
      // March toward the light in eye coordinates (right, up, depth), one pixel's
      // footprint at a time, projecting with one division per step (no early stop).
      const double step = kernels::shadowMarchStep(voxel, depth_p, view.tan_half, H);
      kernels::ShadowPair pair;
      if (!kernels::depthBufferShadowPair(frame, e.depth_buffer_.data(), glm::dvec3(e.surface_eye_[p]),
                                          glm::dvec3(e.surface_world_[p]), depth_p, step, x, y,
                                          options.min_shadow_length_px, &pair))
        continue;
      ds.push_back(pair.ds);
      dv.push_back(pair.dv);
      ws.push_back(kernels::shadowPairWeight(view.surface_transmittance[p], contrast, luminanceAt(p)));  // Eq. 8
    }
  }
  *pairs = static_cast<int>(ds.size());
  // Eq. 9 with the guard and the amount factor, as the accurate evaluator has it.
  return shadowTermOfPairs(ds, dv, ws, static_cast<int>(e.fg_pixel_.size()), options);
}

MarchCensus SimplifiedEvaluatorReference::marchCensus(const SimplifiedEvaluator& e, LonLat direction) {
  const ViewContext& view = *e.view_;
  const KeyObjectiveOptions& options = e.options_;
  const SimplifiedEvaluator::DirectionInputs in = e.directionInputs(direction);
  const int W = view.width, H = view.height, pixels = e.pixels_;
  std::vector<float> grad_x(pixels, 0.0f), grad_y(pixels, 0.0f);
  for (int j = 0; j < in.n_used; ++j) {
    const float w = in.beta.w[in.used[j]];
    for (int p = 0; p < pixels; ++p) {
      grad_x[p] += w * e.grad_x_[in.used[j]][p];
      grad_y[p] += w * e.grad_y_[in.used[j]][p];
    }
  }
  const double voxel = view.volume->minSpacing();
  const kernels::ShadowMarchFrame f = kernels::shadowMarchFrame(view, in.to_light, options);
  const float* depth = e.depth_buffer_.data();
  MarchCensus census;
  for (int p = 0; p < pixels; ++p) {
    if (view.surface_sample[p] < 0) continue;
    const double gx = grad_x[p], gy = grad_y[p];
    if (gx * gx + gy * gy < options.contour_min_contrast * options.contour_min_contrast) continue;
    const double step = kernels::shadowMarchStep(voxel, e.depth_buffer_[p], view.tan_half, H);
    const kernels::ShadowRay ray =
        kernels::shadowRay(f, glm::dvec3(e.surface_eye_[p]), glm::dvec3(e.surface_world_[p]), step);
    const int octant = kernels::marchOctant(ray.e, f.l_eye, f.sx, f.sy, W, H);
    const float* wedge =
        ray.de.z < 0.0 ? e.wedge_min_depth_.data() + static_cast<std::size_t>(octant) * pixels : nullptr;
    // kl_shadow_march's steps, counted three ways.
    glm::dvec3 q = ray.e;
    bool left = false, stopped = false;
    long long k = 0, early = -1, last_possible = -1;
    for (; k < ray.steps; ++k, q += ray.de) {
      if (q.z <= 1e-9) break;
      const double inv = 1.0 / q.z;
      const double qx = (q.x * inv * f.sx + 1.0) * 0.5 * W, qy = (1.0 - q.y * inv * f.sy) * 0.5 * H;
      if (qx < 0.0 || qy < 0.0 || qx >= W || qy >= H) break;
      const int qi = static_cast<int>(qy) * W + static_cast<int>(qx);
      if (wedge && !stopped && q.z < static_cast<double>(wedge[qi]) - f.tolerance) stopped = true, early = k + 1;
      const double seen = depth[qi];
      if (!left) {
        left = q.z < seen - f.tolerance;
        last_possible = k;
        continue;
      }
      if (q.z >= seen - f.tolerance) last_possible = k;
      if (q.z >= seen - f.tolerance && q.z <= seen + f.thickness) break;
    }
    const bool hit = k < ray.steps && left && last_possible == k;
    const long long taken = hit ? k + 1 : k;
    ++census.rays;
    census.hits += hit;
    census.steps_no_stop += taken;
    census.steps_early_stop += early >= 0 && !hit ? early : taken;
    census.steps_oracle += hit ? taken : last_possible + 1;
  }
  return census;
}

double SimplifiedEvaluatorReference::aerialTerm(const SimplifiedEvaluator& e, const BasisWeights& beta, const int* used,
                                                int n_used, const glm::dvec3& l, int* pixels) {
  // C_aerial (Eq. 10) has no fast variant: the reference takes the evaluator's own.
  return e.aerialTerm(beta, used, n_used, l, pixels);
}

}  // namespace keylight
