#include <keylight/planner/key_search.h>
#include <keylight/planner/simplified_evaluator.h>

#include <tbb/parallel_for.h>

#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>

namespace keylight {
namespace {

// What an evaluation reads of its node, bit for bit: the eye vector, and for the
// simplified mode the basis weights (the only ways evaluate() sees the direction).
// Nodes with equal keys get equal terms, so one evaluation serves them all: the key
// grid's pole row is lon_count copies of the headlight (spherical_grid.h).
using NodeKey = std::array<std::uint64_t, 7>;

NodeKey nodeKey(const SphericalGrid& grid, int i, SearchMode mode) {
  NodeKey key{};
  const glm::dvec3 e = grid.eyeVector(i);
  key[0] = std::bit_cast<std::uint64_t>(e.x);
  key[1] = std::bit_cast<std::uint64_t>(e.y);
  key[2] = std::bit_cast<std::uint64_t>(e.z);
  if (mode == SearchMode::Simplified) {
    const BasisWeights beta = basisWeights(grid.node(i));
    for (int k = 0; k < 8; k += 2)
      key[3 + k / 2] = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(beta.w[k])) << 32) |
                       std::bit_cast<std::uint32_t>(beta.w[k + 1]);
  }
  return key;
}

}  // namespace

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

  // One evaluation per distinct node (in grid order of first appearance); copies after.
  std::vector<int> unique, copy_of(grid.size(), -1), group_size(grid.size(), 1);
  {
    std::map<NodeKey, int> first;
    for (int i = 0; i < grid.size(); ++i) {
      const auto [it, inserted] = first.emplace(nodeKey(grid, i, mode), i);
      if (inserted) {
        unique.push_back(i);
      } else {
        copy_of[i] = it->second;
        ++group_size[it->second];
      }
    }
  }
  std::atomic<int> done{0};
  // Every candidate is independent and writes its own slot: the slice is the same for
  // any thread count.
  tbb::parallel_for(0, static_cast<int>(unique.size()), [&](int u) {
    const int i = unique[u];
    const LonLat direction = grid.node(i);
    const glm::dvec3 to_light = grid.worldVector(i, view.frame);
    if (simplified) {
      slice.terms[i] = simplified->evaluate(direction);
    } else {
      slice.terms[i] = evaluateKeyLight(view, accurateIlluminance(view, model, to_light), to_light, options);
    }
    slice.value[i] = static_cast<float>(slice.terms[i].key);
    const int n = done += group_size[i];
    if (progress) progress(n, grid.size());
  });
  for (int i = 0; i < grid.size(); ++i)
    if (copy_of[i] >= 0) {
      slice.terms[i] = slice.terms[copy_of[i]];
      slice.value[i] = slice.value[copy_of[i]];
    }
  slice.best = argmax(slice.value).index;
  slice.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return slice;
}

}  // namespace keylight
