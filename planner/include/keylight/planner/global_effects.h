#pragma once
// Global effects (Ill) of candidate light directions at a view's samples: the accurate
// way renders a light volume per direction; the simplified way (section 5) renders 13
// light volumes once per view and interpolates the 8 basis directions they give.

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/view_context.h>
#include <keylight/render/light_volume.h>

#include <array>
#include <span>
#include <string>
#include <vector>

namespace keylight {

class SliceEngine;

// The cone aperture of the simplified planner's 13 basis light volumes: 90 deg, wider
// than the renderer's 60 (docs/speed-accuracy.md, "Basis cone aperture"): without the
// accurate check it ranks near-tied peaks better than the render cone (lower median
// regret, the other errors tied, within the timing noise); with the check every cone
// from 45 to 120 deg is on the speed-accuracy front and none is better on more views.
// It is not a closer Ill: the interpolated Ill is slightly further from the rendered one
// at 90 deg (same section). The bases lie 30 deg apart and their shadows are
// blended bilinearly (section 5), so a hard shadow edge appears as shifted copies; a
// softer basis shadow blurs them, which plausibly is what changes how the shadow term
// ranks near-tied peaks. That explanation is not measured.
inline constexpr double kDefaultBasisAperture = 1.5707963267948966;  // pi / 2

// How light volumes are built for the planner. `cone_aperture` and `lookup_offset_cells`
// are the renderer's settings (LightingSettings), so that the accurate planner scores what is
// rendered; `basis_aperture` is the simplified planner's own (above) and only its 13 basis light volumes read it.
struct LightingModel {
  const ExtinctionGrid* extinction = nullptr;
  double cone_aperture = kDefaultConeAperture;             // full cone angle, radians
  double lookup_offset_cells = kDefaultLookupOffsetCells;  // light-grid cells toward the light
  double basis_aperture = kDefaultBasisAperture;
  // The backend that sweeps the light volumes (SliceEngine::shadingIlluminance, the same
  // values on every backend); null: the CPU.
  const SliceEngine* engine = nullptr;
};

// Accurate: Ill of one world direction at every sample (one light volume).
std::vector<float> accurateIlluminance(const ViewContext& view, const LightingModel& model, const glm::dvec3& to_light);

// The samples of several views end to end, so that one light volume serves them all (the
// sub-pixel phases of one camera, view_phases.h): view v's samples are [first[v],
// first[v + 1]) of the stacked arrays. Each sample's Ill depends only on its position, so
// a stacked lookup gives every view what its own lookup gives, bit for bit.
struct StackedSamples {
  std::vector<ViewSample> samples;
  std::vector<std::size_t> first;  // views + 1 offsets
  std::size_t viewCount() const { return first.empty() ? 0 : first.size() - 1; }
  // View v's part of a per-sample array over the stacked samples.
  std::span<const float> part(std::span<const float> stacked, std::size_t v) const {
    return stacked.subspan(first[v], first[v + 1] - first[v]);
  }
};
StackedSamples stackSamples(std::span<const ViewContext> views);
std::vector<float> accurateIlluminance(const StackedSamples& samples, const LightingModel& model,
                                       const glm::dvec3& to_light);

// Section 5: global effects of any direction interpolated from a few fixed ones. 13 light
// volumes are rendered once per view: the pole (latitude 0), six at latitude pi/6 and six
// at latitude pi/3 (longitudes k pi/3). Two ways to use them:
//
// - BasisLayout::PaperMean, the paper's 8 basis directions: the pole, the pi/6 ring, and
//   a "mean" standing for latitude pi/3 and beyond, the mean of the six pi/3 volumes
//   (section 5: "the shadows stay consistent when the latitude is between pi/3 and pi/2",
//   Fig. 13).
// - BasisLayout::TwoRings, 13 basis directions: the six pi/3 volumes kept apart, so that
//   above pi/6 the interpolation still follows the longitude. It renders no more light
//   volumes than the paper's layout; it keeps what the mean throws away, at the price of
//   one more basis in each blend (4 instead of 3) and 13 tables instead of 8.
//
// docs/accuracy.md "Basis layout" measures the two against the accurate planner.
enum class BasisLayout { PaperMean, TwoRings };
inline constexpr BasisLayout kDefaultBasisLayout = BasisLayout::TwoRings;
inline constexpr int kMaxBasisCount = 13;
int basisCount(BasisLayout layout);                        // 8 or 13
const char* basisLayoutName(BasisLayout layout);           // "paper-mean", "two-rings"
BasisLayout basisLayoutFromName(const std::string& name);  // throws std::invalid_argument

// The eye-frame directions each basis stands for (one, or the six of the mean), in the
// order of BasisIlluminance::ill.
std::vector<std::vector<LonLat>> basisDirections(BasisLayout layout);

struct BasisIlluminance {
  BasisLayout layout = BasisLayout::PaperMean;
  int count() const { return basisCount(layout); }  // entries past it are empty
  // PaperMean: [0] pole, [1..6] the pi/6 ring (longitude (k - 1) pi/3), [7] mean of the
  // pi/3 ring. TwoRings: [0..6] as PaperMean, [7..12] the pi/3 ring (longitude (k - 7) pi/3).
  std::array<std::vector<float>, kMaxBasisCount> ill;
};
BasisIlluminance basisIlluminance(const ViewContext& view, const LightingModel& model,
                                  BasisLayout layout = kDefaultBasisLayout);
// The basis of every view of a set (one per view, in order) from one sweep per basis
// direction over the stacked samples; views that share an eye frame (view_phases.h) share
// the 13 light volumes. Throws std::invalid_argument when the eye frames differ.
std::vector<BasisIlluminance> basisIlluminance(std::span<const ViewContext> views, const LightingModel& model,
                                               BasisLayout layout = kDefaultBasisLayout);

// Bilinear interpolation in (latitude, longitude) between the basis directions: between
// the pole and the pi/6 ring for latitude below pi/6 (linear in longitude between the two
// ring neighbours), then up to pi/3 between the pi/6 ring and the mean (PaperMean) or the
// pi/3 ring's two neighbours (TwoRings); beyond pi/3 the mean, or the pi/3 ring. The
// weights are non-negative and sum to 1; at most 3 (PaperMean) or 4 (TwoRings) are non-zero.
struct BasisWeights {
  std::array<float, kMaxBasisCount> w{};
};
BasisWeights basisWeights(LonLat direction, BasisLayout layout);
std::vector<float> interpolatedIlluminance(const BasisIlluminance& basis, LonLat direction);

}  // namespace keylight
