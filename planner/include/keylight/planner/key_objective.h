#pragma once
// The key light's objective, Eq. 3 with the weight of section 5.3:
// C_key = C_local * (alpha C_shadow + (1 - alpha) C_aerial), and its terms.

#include <keylight/planner/objectives.h>
#include <keylight/planner/view_context.h>

#include <span>

namespace keylight {

// Every reading of NOTES.md "Measured" as a named option. literal() is the paper read
// word for word; defaults() are the readings chosen by measurement (docs/objectives.md).
struct KeyObjectiveOptions {
  double alpha = 0.5;                       // section 5.3 weight of C_shadow against C_aerial
  JndReading jnd = JndReading::PerPixel;    // reading 1
  LocalShapeReading local;                  // readings 2, 3
  // Shadow (Eqs. 8, 9), reading 4.
  double contour_min_contrast = 0.02;       // |grad Ill| per pixel below which a pixel is no contour
  double min_shadow_length_px = 2.0;        // shorter shadows are slivers, not perceived
  bool require_visible_caster = true;       // the caster is the visible surface at its projection
  double caster_depth_tolerance_voxels = 2.0;
  // Simplified planner only: how far behind the depth buffer's surface a light ray still
  // counts as inside the caster (the depth buffer has no back faces).
  double caster_thickness_voxels = 6.0;
  bool fisher_guard = true;                 // lower confidence bound of |corr| (small samples)
  // Aerial (Eq. 10), reading 5.
  bool aerial_clamp = true;                 // C_aerial >= 0
  bool aerial_translucent_only = true;      // only behind translucent layers (else every sample in front)

  static KeyObjectiveOptions defaults() { return {}; }
  static KeyObjectiveOptions literal();
};

struct KeyLightTerms {
  double local = 0.0;   // C_local, Eq. 7
  double shadow = 0.0;  // C_shadow, Eq. 9
  double aerial = 0.0;  // C_aerial, Eq. 10
  double key = 0.0;     // C_key, Eq. 3
  int shadow_pairs = 0;    // contour points that entered Eq. 9
  int aerial_pixels = 0;   // pixels that entered Eq. 10
};

// Per-pixel quantities of one candidate light, shared by the terms.
struct CandidateImage {
  std::vector<float> luminance;     // Eq. 1 composite per pixel
  std::vector<float> illuminance;   // visibility-weighted Ill per pixel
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

KeyLightTerms evaluateKeyLight(const ViewContext& view, std::span<const float> ill, const glm::dvec3& to_light,
                               const KeyObjectiveOptions& options);

}  // namespace keylight
