#pragma once
// Exact dynamic programming for the key-light path of an animation (paper section 4.4,
// docs/dp.md): maximise the summed objective over frames subject to a step bound (C1)
// and optionally a turn bound (C2).

#include <keylight/dp/path_problem.h>

#include <cstdint>

namespace keylight {

// Where the time of one solvePath call went (wall seconds), for benchmarks.
struct PathSolveStats {
  double neighbour_seconds = 0.0;  // input checks, spatial indices, for C2 the neighbour lists
  double dp_seconds = 0.0;         // the recurrences (for C1 including its fused neighbour scan)
  double backtrack_seconds = 0.0;
  std::int64_t states = 0;  // DP states evaluated: nodes (C1) or steps between nodes (C2)
};

// The path maximising the summed value subject to the bounds; exact.
//
// Ties: among optimal paths the solver takes the lowest node index at the last frame,
// then, going backwards, the lowest index at each earlier frame (for C2, the last two
// frames' pair is chosen lowest last node first, then lowest second-to-last node).
// Results do not depend on the number of threads or on the instruction set (AVX2 scans
// are chosen at run time; KEYLIGHT_DP_NO_AVX2 in the environment forces the scalar ones).
//
// Throws std::invalid_argument for malformed input: value and direction sizes that
// differ, a direction not within 1e-6 of unit length (directions are normalised), an
// infinite value, a negative or NaN bound. Throws std::runtime_error when no path satisfies the
// bounds: the message names slowestFeasibleStep(problem) in degrees, the smallest step
// bound for which a C1 path exists (with C2 the turn bound may still rule paths out;
// the message then says so), or the frame that has no allowed node at all.
// An empty problem gives an empty path of value 0.
PathSolution solvePath(const PathProblem& problem, const PathBounds& bounds, PathSolveStats* stats = nullptr);

// The smallest max_step_rad for which a C1 path exists: the minimum over paths of the
// largest stepAngle along the path (a bottleneck, or minimax, path), exactly one of the
// stepAngle values of the problem (0 with fewer than two frames). solvePath succeeds at
// this bound and fails below it. +infinity when some frame has no allowed node.
double slowestFeasibleStep(const PathProblem& problem);

}  // namespace keylight
