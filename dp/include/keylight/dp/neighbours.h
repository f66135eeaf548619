#pragma once
// Which nodes of one frame lie within a step bound of each node of the next frame, found
// through a spatial binning of the unit vectors rather than by testing all pairs
// (docs/dp.md "Neighbourhoods").

#include <keylight/dp/path_problem.h>

#include <vector>

namespace keylight {

// Compressed rows: the neighbours of node j of the `to` frame are
// node[offset[j]] .. node[offset[j + 1] - 1], nodes of the `from` frame, ascending.
struct NeighbourLists {
  std::vector<int> offset;  // to-frame node count + 1 entries
  std::vector<int> node;

  int count(int j) const { return offset[j + 1] - offset[j]; }
};

// For every node j of `to`, the nodes i of `from` with stepAngle(from.direction[i],
// to.direction[j]) <= max_step_rad. Forbidden (NaN-valued) nodes of either frame have no
// neighbours and are nobody's neighbour. The test is exactly the solver's C1 test, so the
// lists are the solver's feasible predecessors (before it merges nodes of equal
// direction). Throws std::invalid_argument for a slice
// whose value and direction sizes differ, a non-unit or non-finite direction, an infinite
// value, or a negative or NaN bound.
NeighbourLists buildNeighbourLists(const PathSlice& from, const PathSlice& to, double max_step_rad);

}  // namespace keylight
