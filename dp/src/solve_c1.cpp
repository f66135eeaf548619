#include "internal.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace keylight::dp_detail {

// C1: best[t][j] = value[t][j] + max over feasible predecessors i of best[t-1][i].

std::vector<int> solveC1(const std::vector<Frame>& frames, const PathBounds& bounds, PathSolveStats& stats) {
  const int T = static_cast<int>(frames.size());
  const AngleBound step(bounds.max_step_rad);
  std::vector<std::vector<int>> back(T);
  std::vector<double> best_prev(frames[0].direction.size()), best_cur;
  for (int n : frames[0].allowed) best_prev[n] = (*frames[0].value)[n];
  std::vector<int> reach = frames[0].allowed;  // nodes of the current frame some path reaches
  std::vector<char> reached(frames[0].direction.size(), 1);
  // Cell indices over each frame's allowed nodes, built in parallel a batch of frames
  // ahead (the binning does not depend on the recurrence; values are set per step, and
  // nodes no path reaches get -inf, which the scan never takes).
  // A ring of kBatch indices whose buffers are reused: fresh ones would fault in their
  // pages every batch.
  constexpr int kBatch = 16;
  std::vector<DirectionIndex> index(kBatch);
  for (int t = 0; t + 1 < T; ++t) {
    if (!step.unbounded() && t % kBatch == 0) {
      auto t0 = Clock::now();
      tbb::parallel_for(t, std::min(T - 1, t + kBatch), [&](int f) {
        index[f % kBatch].build(frames[f].direction, frames[f].allowed, step.chord(), DirectionIndex::kBestCells);
      });
      stats.neighbour_seconds += since(t0);
    }
    const Frame& next = frames[t + 1];
    const std::vector<float>& value = *next.value;
    back[t + 1].assign(next.direction.size(), -1);
    best_cur.assign(next.direction.size(), 0.0);
    auto& bk = back[t + 1];
    if (step.unbounded()) {
      // Every pair is a feasible step: every node follows the best node so far.
      auto t0 = Clock::now();
      int arg = reach[0];
      for (int n : reach)
        if (better(best_prev[n], n, best_prev[arg], arg)) arg = n;
      for (int j : next.allowed) {
        bk[j] = arg;
        best_cur[j] = best_prev[arg] + value[j];
      }
      stats.dp_seconds += since(t0);
    } else {
      auto t0 = Clock::now();
      DirectionIndex& cells = index[t % kBatch];
      cells.setValues([&](int n) { return reached[n] ? best_prev[n] : -kInf; });
      cells.sortCellsByValue();
      const auto& slots = cells.slots();
      stats.neighbour_seconds += since(t0);
      t0 = Clock::now();
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, next.allowed.size(), kGrain), [&](const auto& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) {
          const int j = next.allowed[k];
          const glm::dvec3 q = next.direction[j];
          // Values are finite, so the first feasible reached candidate beats -inf.
          double bv = -kInf;
          int bn = INT32_MAX;
          cells.forEachRun<true>(q, [&](int s0, int s1) {
            // A cell's slots come best first: stop at the first that cannot win or that
            // is feasible (nothing after it in the cell is better), or is not reached.
            for (int s = s0; s < s1; ++s) {
              const auto& sl = slots[s];
              if (sl.value < bv || (sl.value == bv && sl.node > bn) || sl.value == -kInf) break;
              if (!step.holds(glm::dot(sl.d, q), [&] { return stepAngle(sl.d, q); })) continue;
              bv = sl.value;
              bn = sl.node;
              break;
            }
          });
          if (bn != INT32_MAX) {
            bk[j] = bn;
            best_cur[j] = bv + value[j];
          }
        }
      });
      stats.dp_seconds += since(t0);
    }
    stats.states += static_cast<std::int64_t>(next.allowed.size());
    reach.clear();
    reached.assign(next.direction.size(), 0);
    for (int j : next.allowed)
      if (bk[j] >= 0) {
        reach.push_back(j);
        reached[j] = 1;
      }
    if (reach.empty()) throwInfeasible(frames, bounds);
    best_prev.swap(best_cur);
  }
  auto t0 = Clock::now();
  std::vector<int> path(T);
  int arg = reach[0];
  for (int n : reach)
    if (better(best_prev[n], n, best_prev[arg], arg)) arg = n;
  path[T - 1] = arg;
  for (int t = T - 1; t > 0; --t) path[t - 1] = back[t][path[t]];
  stats.backtrack_seconds += since(t0);
  return path;
}

}  // namespace keylight::dp_detail
