#include <keylight/dp/neighbours.h>

#include "internal.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace keylight {

using namespace dp_detail;

NeighbourLists buildNeighbourLists(const PathSlice& from, const PathSlice& to, double max_step_rad) {
  checkBound(max_step_rad, "max_step_rad");
  const Frame a = checkedFrame(from, 0), b = checkedFrame(to, 1);
  const AngleBound step(max_step_rad);
  DirectionIndex index;
  index.build(a.direction, a.allowed, step.chord(), DirectionIndex::kListCells, true);

  // Lists go to per-node vectors first (the count is only known after the scan), in
  // parallel, then into the compressed rows in node order.
  const int n = static_cast<int>(b.direction.size());
  const bool avx2 = useAvx2();
  std::vector<std::vector<int>> rows(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, b.allowed.size(), 64), [&](const auto& r) {
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      const int j = b.allowed[k];
      auto& row = rows[j];
      appendWithin(index, step, b.direction[j], avx2, row);
      std::sort(row.begin(), row.end());
    }
  });
  NeighbourLists lists;
  lists.offset.assign(static_cast<std::size_t>(n) + 1, 0);
  for (int j = 0; j < n; ++j) lists.offset[j + 1] = lists.offset[j] + static_cast<int>(rows[j].size());
  lists.node.reserve(lists.offset[n]);
  for (const auto& row : rows) lists.node.insert(lists.node.end(), row.begin(), row.end());
  return lists;
}

}  // namespace keylight
