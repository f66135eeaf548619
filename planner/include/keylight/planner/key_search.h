#pragma once
// Exhaustive key-light search over the eye-frame grid (section 4.1; NOTES.md
// "Coordinates": longitude [0, pi], latitude [0, pi/3], step pi / 2^n): the objective
// slice C_key(lon, lat) and its maximum, accurate or simplified.

#include <keylight/planner/global_effects.h>
#include <keylight/planner/key_objective.h>
#include <keylight/planner/spherical_grid.h>

#include <functional>
#include <vector>

namespace keylight {

enum class SearchMode { Accurate, Simplified };

// Called with (candidates done, total) from the calling thread's point of view; may be
// called from worker threads, so it must be thread-safe.
using ProgressCallback = std::function<void(int, int)>;

struct KeySlice {
  SphericalGrid grid;
  std::vector<float> value;          // C_key per node (index = lat_index * lon_count + lon_index)
  std::vector<KeyLightTerms> terms;  // every term per node
  int best = -1;                     // argmax of value
  double seconds = 0.0;
};

// basis: the view's 13-volume basis for the simplified mode (built here when null).
KeySlice searchKeyLight(const ViewContext& view, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode,
                        const ProgressCallback& progress = {}, const BasisIlluminance* basis = nullptr);

}  // namespace keylight
