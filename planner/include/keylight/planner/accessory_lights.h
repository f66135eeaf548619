#pragma once
// Accessory lights (sections 4.2, 4.3): fill lights change only the global effects (Ill),
// detail lights only the local ones (ratio). Each is added one at a time, searched over
// direction x intensity, until the gain is small or the global impression weakens.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/render/lights.h>

#include <functional>
#include <string>
#include <vector>

namespace keylight {

// Which samples Eq. 13's perceptibility P_fill averages over. The paper's sum runs over
// every visible sample (View). Since the renderer normalises by the total intensity, a
// fill lifts the shadowed samples and lowers the lit ones where its Ill is below the
// key's, and over the whole view the two nearly cancel, so the literal reading seldom
// adds a fill (docs/accuracy.md, "The fill stage"). Shadowed averages over Eq. 12's scope
// (Ill_key below shadow_threshold): the samples whose perceptibility a fill is there to
// restore (section 4.2: "the fill light softens and fills the shadows").
enum class FillPerceptibilityScope { View, Shadowed };
const char* fillPerceptibilityScopeName(FillPerceptibilityScope scope);            // "view", "shadowed"
FillPerceptibilityScope fillPerceptibilityScopeFromName(const std::string& name);  // throws std::invalid_argument

struct AccessoryOptions {
  // Intensities tried for each accessory light, relative to the key light (intensity 1).
  // A fill or detail light is weaker than the key by definition (photographic key:fill
  // ratios run from 2:1 to 8:1), and both objectives grow with intensity, so the set is
  // what bounds it.
  std::vector<double> fill_intensities{0.125, 0.25, 0.375, 0.5};
  std::vector<double> detail_intensities{0.125, 0.25, 0.375, 0.5};
  double min_gain = 0.001;    // stop when C improves by less than this (relative)
  double min_strength = 0.4;  // stop when S_fill / S_detail falls below this
  int max_fill_lights = 3;
  int max_detail_lights = 3;
  double shadow_threshold = 0.2;  // S_fill over samples with Ill_key below this (Eq. 12)
  double ratio_threshold = 0.2;   // S_detail over samples with ratio_key below this (Eq. 15)
  FillPerceptibilityScope fill_perceptibility_scope = FillPerceptibilityScope::View;  // Eq. 13's sum
  LocalShapeReading local;  // readings for w_detail (as Eq. 6)
  // The straightforward search of each stage, which the tests hold these searches to (same
  // lights, same terms bit for bit), is a test oracle, not an option:
  // tests/support/reference_planner.h.
};

struct AccessoryTerms {
  double strength = 1.0;        // S_fill (Eq. 12) or S_detail (Eq. 15)
  double perceptibility = 0.0;  // P_fill (Eq. 13) or P_detail (Eq. 16)
  double value = 0.0;           // C = S * P (Eq. 11 or 14)
};

struct AccessoryStep {
  Light light;
  AccessoryTerms terms;
};

// Which rule ended an accessory stage: it placed its maximum number of lights, or its
// best remaining candidate had S below min_strength, or gained less than min_gain.
enum class AccessoryStop { MaxLights, Strength, Gain };
const char* accessoryStopName(AccessoryStop stop);  // "max_lights", "strength", "gain"

struct AccessoryResult {
  std::vector<AccessoryStep> fills;  // in the order they were added
  std::vector<AccessoryStep> details;
  AccessoryTerms fill_without;    // C_fill with the key light alone
  AccessoryTerms detail_without;  // C_detail with no detail light
  // Why the fill stage stopped, and the candidate it turned down then (the best of the
  // last round; none when it stopped at max_fill_lights): what says why a rig has no fill.
  AccessoryStop fill_stop = AccessoryStop::MaxLights;
  AccessoryStep fill_rejected{{}, {0.0, 0.0, -1.0}};
  double fill_seconds = 0.0, detail_seconds = 0.0;
};

// Ill of a candidate accessory direction at the view's samples (accurate: a light volume;
// simplified: interpolated from the basis).
using IlluminanceSource = std::function<std::vector<float>(LonLat direction)>;

// Fills first, then details given the key and fills (section 4.3: "The detail light is
// finally configured based on both the key light and fill light"). The accurate way:
// every sum runs over the view's samples, and a candidate's Ill comes from `illuminance`
// (a light volume per direction).
AccessoryResult planAccessoryLights(const ViewContext& view, const Light& key, std::span<const float> key_ill,
                                    const IlluminanceSource& illuminance, const SphericalGrid& grid,
                                    const AccessoryOptions& options);

// The simplified way (section 5): the fill terms run over pixels (visibility-weighted Ill
// of each pixel, interpolated from the 8 basis directions), the detail terms over the
// bins of the normal table (normal_table_size^2), with dL fixed at the key and fill
// lighting.
AccessoryResult planAccessoryLightsSimplified(const ViewContext& view, const BasisIlluminance& basis, const Light& key,
                                              const SphericalGrid& grid, const AccessoryOptions& options,
                                              int normal_table_size = 64);

}  // namespace keylight
