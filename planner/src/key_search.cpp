#include <keylight/planner/key_search.h>

#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>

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
  std::atomic<int> done{0};
  // Every candidate is independent and writes its own slot: the slice is the same for
  // any thread count.
  tbb::parallel_for(0, grid.size(), [&](int i) {
    const LonLat direction = grid.node(i);
    const glm::dvec3 to_light = grid.worldVector(i, view.frame);
    const std::vector<float> ill = mode == SearchMode::Accurate ? accurateIlluminance(view, model, to_light)
                                                                : interpolatedIlluminance(basis, direction);
    slice.terms[i] = evaluateKeyLight(view, ill, to_light, options);
    slice.value[i] = static_cast<float>(slice.terms[i].key);
    const int n = ++done;
    if (progress) progress(n, grid.size());
  });
  slice.best = argmax(slice.value).index;
  slice.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return slice;
}

}  // namespace keylight
