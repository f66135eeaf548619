#include "slice_engine/slice_tables.h"

#include <keylight/planner/weighted_stats.h>

#include "kernels/shadow_march.h"
#include "slice_engine/key_slice_layout.h"

namespace keylight {

SliceTables SliceTables::of(const SimplifiedEvaluator& e) {
  const ViewContext& view = *e.view_;
  const KeyObjectiveOptions& o = e.options_;
  const int K = e.basis_count_;
  SliceTables t;
  const kernels::ShadowMarchFrame frame = kernels::shadowMarchFrame(view, glm::dvec3(0.0, 0.0, 1.0), o);
  t.view_d.assign(KL_VD_COUNT, 0.0);
  t.view_d[KL_VD_SX] = frame.sx, t.view_d[KL_VD_SY] = frame.sy;
  t.view_d[KL_VD_TOLERANCE] = frame.tolerance, t.view_d[KL_VD_THICKNESS] = frame.thickness;
  for (int a = 0; a < 3; ++a)
    t.view_d[KL_VD_BOX_LO + a] = frame.box_lo[a], t.view_d[KL_VD_BOX_HI + a] = frame.box_hi[a];
  t.view_d[KL_VD_VOXEL] = view.volume->minSpacing();
  t.view_d[KL_VD_MIN_CONTRAST2] = o.contour_min_contrast * o.contour_min_contrast;
  t.view_d[KL_VD_MIN_LENGTH_PX] = o.min_shadow_length_px;
  t.view_d[KL_VD_ALPHA] = o.alpha;
  t.view_d[KL_VD_N0_PER_SQRT_PX] = o.shadow_amount_n0_per_sqrt_px;
  t.view_d[KL_VD_FISHER_Z] = kFisherBoundZ;
  t.view_d[KL_VD_SILHOUETTE_MIN_COS] = o.local.silhouette_min_cos;

  const int bins = static_cast<int>(e.bin_nx_.size());
  const int F = static_cast<int>(e.fg_pixel_.size());
  const int A = static_cast<int>(e.aerial_.size());
  t.view_i.assign(KL_VI_COUNT, 0);
  t.view_i[KL_VI_W] = view.width, t.view_i[KL_VI_H] = view.height;
  t.view_i[KL_VI_BINS] = bins, t.view_i[KL_VI_FOREGROUND] = F, t.view_i[KL_VI_AERIAL] = A;
  t.view_i[KL_VI_TANGENT_PLANE] = o.local.tangent_plane, t.view_i[KL_VI_GATE] = o.local.gate_attached_shadow;
  t.view_i[KL_VI_FISHER_GUARD] = o.fisher_guard;
  t.view_i[KL_VI_SHADOW_AMOUNT] = o.shadow_amount == ShadowAmount::None        ? 0
                                  : o.shadow_amount == ShadowAmount::PairCount ? 1
                                                                               : 2;
  t.view_i[KL_VI_AERIAL_CLAMP] = o.aerial_clamp, t.view_i[KL_VI_AERIAL_FISHER] = o.aerial_fisher_guard;

  t.bin_n.reserve(3 * static_cast<std::size_t>(bins));
  for (const auto* v : {&e.bin_nx_, &e.bin_ny_, &e.bin_nz_}) t.bin_n.insert(t.bin_n.end(), v->begin(), v->end());
  for (int k = 0; k < K; ++k) t.bin_sum.insert(t.bin_sum.end(), e.bin_sum_[k].begin(), e.bin_sum_[k].end());

  t.fg_pixel = e.fg_pixel_;
  for (int k = 0; k < K; ++k) {
    t.fg_grad_x.insert(t.fg_grad_x.end(), e.fg_grad_x_[k].begin(), e.fg_grad_x_[k].end());
    t.fg_grad_y.insert(t.fg_grad_y.end(), e.fg_grad_y_[k].begin(), e.fg_grad_y_[k].end());
    t.fg_lum.insert(t.fg_lum.end(), e.fg_luminance_[k].begin(), e.fg_luminance_[k].end());
  }
  t.fg_step.assign(e.fg_step_.begin(), e.fg_step_.begin() + F);
  t.fg_eye.resize(3 * static_cast<std::size_t>(F));
  t.fg_world.resize(3 * static_cast<std::size_t>(F));
  for (int i = 0; i < F; ++i) {
    const int p = e.fg_pixel_[i];
    t.fg_t.push_back(view.surface_transmittance[p]);
    t.fg_depth.push_back(e.depth_buffer_[p]);
    for (int a = 0; a < 3; ++a) t.fg_eye[a * F + i] = e.fg_eye_[a][i], t.fg_world[a * F + i] = e.fg_world_[a][i];
  }
  t.depth_buffer = e.depth_buffer_;
  t.wedge_maps = e.wedge_min_depth_;

  t.aerial_d.resize(3 * static_cast<std::size_t>(A));
  t.aerial_n.resize(3 * static_cast<std::size_t>(A));
  t.aerial_veil.resize(static_cast<std::size_t>(K) * A);
  t.aerial_ill.resize(static_cast<std::size_t>(K) * A);
  for (int a = 0; a < A; ++a) {
    const auto& px = e.aerial_[a];
    t.aerial_d[a] = px.dep, t.aerial_d[A + a] = px.weight, t.aerial_d[2 * A + a] = px.transmittance;
    for (int c = 0; c < 3; ++c) t.aerial_n[c * A + a] = px.surface_normal[c];
    for (int k = 0; k < K; ++k) t.aerial_veil[k * A + a] = px.veil[k], t.aerial_ill[k * A + a] = px.surface_ill[k];
  }
  return t;
}

SliceDirections SliceDirections::of(const SimplifiedEvaluator& e, std::span<const LonLat> directions) {
  const std::size_t n = directions.size();
  SliceDirections d;
  d.dir_d.assign(n * KL_DD_COUNT, 0.0);
  d.beta.assign(n * KL_MAX_BASES, 0.0f);
  d.used.assign(n * KL_MAX_BASES, 0);
  d.n_used.assign(n, 0);
  static_assert(KL_MAX_BASES == kMaxBasisCount);
  for (std::size_t i = 0; i < n; ++i) {
    const SimplifiedEvaluator::DirectionInputs in = e.directionInputs(directions[i]);
    for (int a = 0; a < 3; ++a) {
      d.dir_d[i * KL_DD_COUNT + KL_DD_TO_LIGHT + a] = in.to_light[a];
      d.dir_d[i * KL_DD_COUNT + KL_DD_L_EYE + a] = in.l_eye[a];
      d.dir_d[i * KL_DD_COUNT + KL_DD_LE + a] = in.le[a];
    }
    d.n_used[i] = in.n_used;
    for (int j = 0; j < in.n_used; ++j) {
      d.used[i * KL_MAX_BASES + j] = in.used[j];
      d.beta[i * KL_MAX_BASES + j] = in.beta.w[in.used[j]];
    }
  }
  return d;
}

}  // namespace keylight
