#include <keylight/dp/path_solver.h>

#include "internal.h"

#include <tbb/parallel_for.h>

namespace keylight {

using namespace dp_detail;

PathSolution solvePath(const PathProblem& problem, const PathBounds& bounds, PathSolveStats* stats_out) {
  checkBound(bounds.max_step_rad, "max_step_rad");
  if (bounds.max_turn_rad) checkBound(*bounds.max_turn_rad, "max_turn_rad");
  PathSolveStats stats;
  PathSolution solution;
  if (problem.slices.empty()) {
    if (stats_out) *stats_out = stats;
    return solution;
  }
  auto t0 = Clock::now();
  std::vector<Frame> frames = checkedFrames(problem);
  tbb::parallel_for(std::size_t{0}, frames.size(), [&](std::size_t t) { keepOnePerDirection(frames[t]); });
  stats.neighbour_seconds += since(t0);
  requireAllowedNodes(frames);
  const int T = static_cast<int>(frames.size());
  const bool c2 = bounds.max_turn_rad && *bounds.max_turn_rad < kPi && T >= 3;
  solution.node = c2 ? solveC2(frames, bounds, stats) : solveC1(frames, bounds, stats);
  for (int t = 0; t < T; ++t) solution.total_value += static_cast<double>((*frames[t].value)[solution.node[t]]);
  for (int t = 0; t + 1 < T; ++t)
    solution.step_rad.push_back(
        stepAngle(frames[t].direction[solution.node[t]], frames[t + 1].direction[solution.node[t + 1]]));
  for (int t = 1; t + 1 < T; ++t)
    solution.turn_rad.push_back(turnAngle(frames[t - 1].direction[solution.node[t - 1]],
                                          frames[t].direction[solution.node[t]],
                                          frames[t + 1].direction[solution.node[t + 1]]));
  if (stats_out) *stats_out = stats;
  return solution;
}

double slowestFeasibleStep(const PathProblem& problem) {
  std::vector<Frame> frames = checkedFrames(problem);
  tbb::parallel_for(std::size_t{0}, frames.size(), [&](std::size_t t) { keepOnePerDirection(frames[t]); });
  return bottleneck(frames);
}

}  // namespace keylight
