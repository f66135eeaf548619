#pragma once
// The key light's objective, Eq. 3 with the weight of section 5.3:
// C_key = C_local * (alpha C_shadow + (1 - alpha) C_aerial), and its terms.

#include <keylight/planner/objectives.h>
#include <keylight/planner/view_context.h>

#include <span>

namespace keylight {

// How the shadow term finds the occluder i that casts the shadow at a contour point p
// (Eq. 8). The simplified planner has only the depth buffer (section 5), so it always
// uses DepthBuffer; the accurate evaluator can use either. With DepthBuffer both
// evaluators apply the same rule with the same thresholds and differ only in Ill
// (interpolated from the basis, or exact), which is what section 5 approximates.
enum class CasterSearch {
  // March through the classified volume toward the light until the optical depth from
  // p reaches 1 (what casts the shadow physically), then check with the depth buffer
  // whether it is the visible surface at its own projection (require_visible_caster).
  VolumeMarch,
  // March toward the light against the view's depth buffer: the first step at or just
  // behind the visible surface (within [seen - caster_depth_tolerance_voxels, seen +
  // caster_thickness_voxels]) is the caster. A caster hidden from the viewer cannot be
  // perceived (docs/objectives.md, reading 4 (perceived shadow pairs)), so this is the
  // perceived reading by construction (reading 6 (caster on the depth buffer)).
  DepthBuffer,
};

// How much perceivable shadow there is, the factor F of C_shadow = guarded |corr| x F
// (docs/objectives.md, reading 7 (amount of perceivable shadow)). Without it (None)
// C_shadow is a gate: ~0.95-1 as soon as ~5 near-collinear pairs exist, 0 below. With it,
// F = 1 - exp(-n / n0) grows smoothly from 0 (no pairs) to 1 (plenty of shadow contour),
// n0 = shadow_amount_n0_per_sqrt_px * sqrt(foreground pixels): the number of contour
// pixels scales with the length of the shadow edges, i.e. with the image's linear size,
// so the factor does not depend on the planner's resolution.
enum class ShadowAmount {
  None,                // F = 1 (the gate; the paper's Eq. 9 alone)
  PairCount,           // n = the number of pairs that entered Eq. 9
  EffectivePairCount,  // n = Kish's (sum w)^2 / sum w^2 of the Eq. 8 weights
};

// Every reading of the key objective as a named option (docs/objectives.md, "Readings of
// the paper", readings 1-7). literal() is the paper read word for word; defaults() are
// the readings chosen by measurement.
struct KeyObjectiveOptions {
  double alpha = 0.5;                     // section 5.3 weight of C_shadow against C_aerial
  JndReading jnd = JndReading::PerPixel;  // reading 1
  LocalShapeReading local;                // readings 2, 3
  // Shadow (Eqs. 8, 9), reading 4.
  double contour_min_contrast = 0.02;  // |grad Ill| per pixel below which a pixel is no contour
  double min_shadow_length_px = 2.0;   // shorter shadows are slivers, not perceived
  bool require_visible_caster = true;  // VolumeMarch: the caster is the visible surface at its projection
  double caster_depth_tolerance_voxels = 2.0;
  // CasterSearch::DepthBuffer: how far behind the depth buffer's surface a light ray
  // still counts as inside the caster (the depth buffer has no back faces).
  double caster_thickness_voxels = 6.0;
  // Accurate evaluator only (the simplified one always searches the depth buffer). The
  // default gives both evaluators one rule; with VolumeMarch they count 2-16x different
  // numbers of pairs at the same direction (docs/objectives.md, reading 6 (caster on the
  // depth buffer)).
  CasterSearch caster_search = CasterSearch::DepthBuffer;
  bool fisher_guard = true;  // lower confidence bound of |corr| (small samples)
  // The amount factor F and its scale: PairCount with 0.25 meets the agreement targets on
  // the four trial volumes where the gate (None) and the other readings tried do not
  // (docs/objectives.md, reading 7 (amount of perceivable shadow)).
  ShadowAmount shadow_amount = ShadowAmount::PairCount;
  double shadow_amount_n0_per_sqrt_px = 0.25;  // n0 / sqrt(foreground pixels)
  // Aerial (Eq. 10), reading 5.
  bool aerial_clamp = true;             // C_aerial >= 0
  bool aerial_translucent_only = true;  // only behind translucent layers (else every sample in front)
  // Reading 4's small-sample guard applied to Eq. 10 as well: C_aerial = the Fisher lower
  // bound of the correlation for Kish's effective number of pixels (w_aerial is 1 / a
  // variance, so a few nearly uniform layers can carry almost all the weight). Meant to
  // keep a correlation over a handful of pixels from moving the key light when only the
  // view buffer's size changes; measured, it steadies one volume and unsteadies others,
  // so it is off (docs/stability.md, section 4).
  bool aerial_fisher_guard = false;

  static KeyObjectiveOptions defaults() { return {}; }
  static KeyObjectiveOptions literal();
};

// The revision of what the default and literal readings compute. Anything that caches
// objective values across runs (the animation's slice cache) keys on it, so it must be
// raised whenever a change alters a value of defaults() or literal().
// Revision 2: defaults() include the depth-buffer caster rule and the graded shadow
// amount (docs/objectives.md, readings 6 and 7).
inline constexpr int kKeyObjectiveRevision = 2;

struct KeyLightTerms {
  double local = 0.0;     // C_local, Eq. 7
  double shadow = 0.0;    // C_shadow, Eq. 9
  double aerial = 0.0;    // C_aerial, Eq. 10
  double key = 0.0;       // C_key, Eq. 3
  int shadow_pairs = 0;   // contour points that entered Eq. 9
  int aerial_pixels = 0;  // pixels that entered Eq. 10
};

// Per-pixel quantities of one candidate light, shared by the terms.
struct CandidateImage {
  std::vector<float> luminance;    // Eq. 1 composite per pixel
  std::vector<float> illuminance;  // visibility-weighted Ill per pixel
};
CandidateImage candidateImage(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light);

// Eqs. 8-9: C_shadow = |corr(d_s, d_v; w_shadow)| over shadow contour points p: the
// image-space gradient of Ill at p is the contrast; marching from p's surface toward the
// light finds the occluder i; d_s is the image distance from p to i's projection (pixels,
// perspective), d_v the depth difference read from the depth buffer at the two positions.
double shadowPerception(const ViewContext& view, const CandidateImage& image, const glm::dvec3& to_light,
                        const KeyObjectiveOptions& options, int* pairs = nullptr);

// Eq. 10: C_aerial = corr(dep, logc; w_aerial) over pixels with a translucent layer in
// front of their surface: dep = path length through the layer, logc = the decrease of log
// luminance contrast of the surface seen through the layer, log(1 + L_veil / (L_s T)),
// w_aerial = 1 / (visibility-weighted variance of normalised (a*, b*, opacity) along the
// layer and surface).
double aerialPerception(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light,
                        const KeyObjectiveOptions& options, int* pixels = nullptr);

// F of ShadowAmount: 1 - exp(-n / n0), n0 = shadow_amount_n0_per_sqrt_px *
// sqrt(foreground_pixels); 1 for ShadowAmount::None, 0 for n <= 0.
double shadowAmountFactor(double n, int foreground_pixels, const KeyObjectiveOptions& options);

// Eq. 9 with the options' guard and amount factor, from the pairs of Eq. 8 (d_s, d_v,
// w_shadow); the one formula both evaluators use.
double shadowTermOfPairs(std::span<const double> ds, std::span<const double> dv, std::span<const double> w,
                         int foreground_pixels, const KeyObjectiveOptions& options);

// Eq. 10 with the options' clamp and guard, from its pixels (dep, logc, w_aerial); the one
// formula both evaluators use.
double aerialTermOfPixels(std::span<const double> dep, std::span<const double> logc, std::span<const double> w,
                          const KeyObjectiveOptions& options);

KeyLightTerms evaluateKeyLight(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light,
                               const KeyObjectiveOptions& options);

// The objective of a set of views (the sub-pixel phases of one camera, view_phases.h):
// the mean of each term and of C_key over the views (the mean of the products, not the
// product of the means), the counts rounded down. One set of terms is returned as it is.
KeyLightTerms meanKeyLightTerms(std::span<const KeyLightTerms> terms);

}  // namespace keylight
