#include <keylight/planner/key_search.h>
#include <keylight/planner/simplified_evaluator.h>

#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <optional>

namespace keylight {

KeySlice searchKeyLight(const ViewContext& view, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const ProgressCallback& progress,
                        const BasisIlluminance* prebuilt_basis) {
  const auto start = std::chrono::steady_clock::now();
  KeySlice slice;
  slice.grid = grid;
  slice.value.assign(grid.size(), 0.0f);
  slice.terms.assign(grid.size(), KeyLightTerms{});
  BasisIlluminance own_basis;
  if (mode == SearchMode::Simplified && !prebuilt_basis) own_basis = basisIlluminance(view, model);
  const BasisIlluminance& basis = prebuilt_basis ? *prebuilt_basis : own_basis;
  std::optional<SimplifiedEvaluator> simplified;
  if (mode == SearchMode::Simplified) simplified.emplace(view, basis, options);
  std::atomic<int> done{0};
  // Every candidate is independent and writes its own slot: the slice is the same for
  // any thread count.
  tbb::parallel_for(0, grid.size(), [&](int i) {
    const LonLat direction = grid.node(i);
    const glm::dvec3 to_light = grid.worldVector(i, view.frame);
    if (simplified) {
      slice.terms[i] = simplified->evaluate(direction);
    } else {
      slice.terms[i] = evaluateKeyLight(view, accurateIlluminance(view, model, to_light), to_light, options);
    }
    slice.value[i] = static_cast<float>(slice.terms[i].key);
    const int n = ++done;
    if (progress) progress(n, grid.size());
  });
  slice.best = argmax(slice.value).index;
  slice.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return slice;
}

}  // namespace keylight
