#pragma once
// The simplified key-light evaluation of section 5: everything that does not depend on
// the candidate direction is gathered once per view, so that scoring a direction costs a
// pass over small tables instead of a rendering.
//
// - Global effects: the 13 light volumes of the 8 basis directions (global_effects.h),
//   reduced per pixel (visibility-weighted Ill of the pixel, Ill at its surface, the veil
//   of its translucent layer) and interpolated bilinearly for any direction.
// - C_local (Eq. 7): a 2D normal table (default 64 x 64 bins of the eye-frame normal in
//   spherical coordinates); bin b holds, per basis k, sum vis Ill_k / dL_k of its samples,
//   so C_local(l) = sum_b w_l(n_b, l, v) sum_k beta_k(l) T_k(b), with the eye ray taken as
//   the view axis (the table is built in one pass, regardless of the light direction).
// - C_shadow (Eqs. 8-9): on the depth buffer (the planner's image, default 128^2): contour
//   pixels from the interpolated Ill image; the occluder is found by marching toward the
//   light against the depth buffer (the first point at or behind the visible surface),
//   which is NOTES.md reading 4's "the caster is the visible surface at its projection".
// - C_aerial (Eq. 10): per pixel with a translucent layer, dep and w_aerial are fixed; the
//   veil and the surface's Ill are interpolated from the basis.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>

#include <array>
#include <vector>

namespace keylight {

struct SimplifiedSettings {
  int normal_table_size = 64;  // bins per axis
};

class SimplifiedEvaluator {
 public:
  SimplifiedEvaluator(const ViewContext& view, const LightingModel& model, const KeyObjectiveOptions& options,
                      const SimplifiedSettings& settings = {});
  // Reuses an existing basis (13 light volumes) of the same view and model.
  SimplifiedEvaluator(const ViewContext& view, const BasisIlluminance& basis, const KeyObjectiveOptions& options,
                      const SimplifiedSettings& settings = {});

  KeyLightTerms evaluate(LonLat direction) const;

 private:
  void prepare(const BasisIlluminance& basis, const SimplifiedSettings& settings);

  const ViewContext* view_;
  KeyObjectiveOptions options_;
  int pixels_ = 0;
  // Per pixel and basis: visibility-weighted Ill, and Eq. 1 luminance under that basis.
  std::array<std::vector<float>, 8> pixel_ill_;
  std::array<std::vector<float>, 8> pixel_luminance_;
  // Per pixel and basis: the image gradient of pixel_ill_ (foreground-aware).
  std::array<std::vector<float>, 8> grad_x_, grad_y_;
  // Normal table: occupied bins, structure of arrays for the vectorised loop: the bin's
  // mean normal in the eye frame, and per basis the sums of vis Ill_k / dL_k.
  std::vector<float> bin_nx_, bin_ny_, bin_nz_;
  std::array<std::vector<float>, 8> bin_sum_;
  // Aerial pixels: fixed dep, weight, transmittance, surface normal; per basis the veil
  // and the surface's Ill.
  struct AerialPixel {
    double dep, weight, transmittance;
    glm::vec3 surface_normal;
    std::array<float, 8> veil, surface_ill;
  };
  std::vector<AerialPixel> aerial_;
  // Per pixel: the surface sample in eye coordinates (right, up, depth), and the depth
  // buffer (+inf where the ray meets nothing, so the march never stops there).
  std::vector<glm::vec3> surface_eye_, surface_world_;
  std::vector<float> depth_buffer_;
};

}  // namespace keylight
