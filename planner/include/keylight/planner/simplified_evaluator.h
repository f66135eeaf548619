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
//   so the caster is the visible surface at its projection (docs/objectives.md, reading 4
//   (perceived shadow pairs) and reading 6 (caster on the depth buffer):
//   CasterSearch::DepthBuffer; the accurate evaluator applies the same rule with it).
//   Eq. 9 is then shadowTermOfPairs(): the guarded |corr| times the shadow-amount factor.
// - C_aerial (Eq. 10): per pixel with a translucent layer, dep and w_aerial are fixed; the
//   veil and the surface's Ill are interpolated from the basis.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace keylight {

// The per-pixel math of the shadow term (Eq. 8's march on the depth buffer, which the
// accurate evaluator's CasterSearch::DepthBuffer shares) is internal to the planner:
// planner/src/kernels/shadow_march.h.

struct SimplifiedSettings {
  int normal_table_size = 64;  // bins per axis
};

class SimplifiedEvaluator {
 public:
  SimplifiedEvaluator(const ViewContext& view, const LightingModel& model, const KeyObjectiveOptions& options,
                      const SimplifiedSettings& settings = {});
  // Reuses an existing basis (13 light volumes) of the same view and model; its layout
  // is the evaluator's.
  SimplifiedEvaluator(const ViewContext& view, const BasisIlluminance& basis, const KeyObjectiveOptions& options,
                      const SimplifiedSettings& settings = {});

  KeyLightTerms evaluate(LonLat direction) const;

  // What evaluate() derives from a direction before it reads the tables: the basis
  // weights with the bases they use (nonzero weight, in basis order), the light in world
  // coordinates, in the eye coordinates of the shadow march, and the node's eye vector
  // (the normal table's light).
  struct DirectionInputs {
    BasisWeights beta;
    std::array<int, kMaxBasisCount> used{};
    int n_used = 0;
    glm::dvec3 to_light{0.0}, l_eye{0.0}, le{0.0};
  };
  DirectionInputs directionInputs(LonLat direction) const;

  // Whether evaluate() sets up and marches the contour rays in vector lanes (the default;
  // else pixel by pixel and ray by ray; the same outcome bit for bit). Settable for tests
  // and benchmarks.
  bool vectorMarch() const { return vector_march_; }
  void setVectorMarch(bool on);

 private:
  // The straightforward evaluation of the same terms from the same tables, which tests
  // and `keylight_bench_plan_speed --check` compare evaluate() against bit for bit, lives
  // with the tests (tests/support/reference_planner.h) and reads the tables directly.
  friend class SimplifiedEvaluatorReference;
  // The slice engine's backends read the tables as flat arrays (src/slice_engine/).
  friend struct SliceTables;

  struct BasisRatios;  // the diffuse ratio each basis stands for (simplified_evaluator.cpp)
  void prepare(const BasisIlluminance& basis, const SimplifiedSettings& settings);
  void preparePixels(const BasisIlluminance& basis, const BasisRatios& ratio, int table_size,
                     std::vector<std::array<double, kMaxBasisCount>>* table, std::vector<glm::dvec3>* table_normal);
  void prepareAerial(const BasisIlluminance& basis, const BasisRatios& ratio);
  void prepareGradients();
  void prepareShadow();
  double localTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& le) const;
  double shadowTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& l, int* pairs) const;
  double aerialTerm(const BasisWeights& beta, const int* used, int n_used, const glm::dvec3& l, int* pixels) const;

  const ViewContext* view_;
  KeyObjectiveOptions options_;
  BasisLayout layout_ = BasisLayout::PaperMean;
  int basis_count_ = 8;
  int pixels_ = 0;
  // Per pixel and basis: visibility-weighted Ill, and Eq. 1 luminance under that basis.
  std::array<std::vector<float>, kMaxBasisCount> pixel_ill_;
  std::array<std::vector<float>, kMaxBasisCount> pixel_luminance_;
  // Per pixel and basis: the image gradient of pixel_ill_ (foreground-aware).
  std::array<std::vector<float>, kMaxBasisCount> grad_x_, grad_y_;
  // Normal table: occupied bins, structure of arrays for the vectorised loop: the bin's
  // mean normal in the eye frame, and per basis the sums of vis Ill_k / dL_k.
  std::vector<float> bin_nx_, bin_ny_, bin_nz_;
  std::array<std::vector<float>, kMaxBasisCount> bin_sum_;
  // Aerial pixels: fixed dep, weight, transmittance, surface normal; per basis the veil
  // and the surface's Ill.
  struct AerialPixel {
    double dep, weight, transmittance;
    glm::vec3 surface_normal;
    std::array<float, kMaxBasisCount> veil, surface_ill;
  };
  std::vector<AerialPixel> aerial_;
  // Per pixel: the surface sample in eye coordinates (right, up, depth), and the depth
  // buffer (+inf where the ray meets nothing, so the march never stops there).
  std::vector<glm::vec3> surface_eye_, surface_world_;
  std::vector<float> depth_buffer_;

  // The fast shadow path (evaluate()): the foreground pixels in scan order, with what
  // the march needs per pixel gathered contiguously (structure of arrays).
  std::vector<int> fg_pixel_;
  std::array<std::vector<float>, kMaxBasisCount> fg_grad_x_, fg_grad_y_, fg_luminance_;
  // The surface in eye coordinates (right, up, depth) and in world coordinates, one
  // array per axis, and the march step (world units); padded for vector loads (kernels::
  // ForegroundPixels).
  std::array<std::vector<double>, 3> fg_eye_, fg_world_;
  std::vector<double> fg_step_;
  // Early stop of the march (exact): per octant of the march's image-space direction, the
  // least depth over the 45-degree wedge of pixels ahead of each pixel, of the depth
  // buffer dilated by one pixel (see kernels::shadowMarch). Once the ray, whose depth only falls,
  // is in front of that by the tolerance, no later step can meet a caster.
  bool vector_march_ = true;
  std::vector<float> wedge_min_depth_;  // the 8 octants' maps one after the other
};

}  // namespace keylight
