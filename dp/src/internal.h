#pragma once
// Shared internals of the path solver: checked input, the conservative angle tests and
// the cell index over unit vectors. Not installed; see docs/dp.md for the reasoning.

#include <keylight/dp/path_problem.h>
#include <keylight/dp/path_solver.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <vector>

namespace keylight::dp_detail {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kGrain = 64;  // nodes per parallel task: enough work to amortise a task

using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The solver's order on candidates: value descending, then node ascending (its tie rule).
inline bool better(double v, int n, double bv, int bn) { return v > bv || (v == bv && n < bn); }

// One frame after checking: unit directions and the allowed nodes. The directions are the
// caller's when they are unit to 2e-15 (what sin/cos and rotations give), else
// normalised copies: the angle tests below trust |d| = 1 to that level.
struct Frame {
  const std::vector<float>* value = nullptr;
  std::span<const glm::dvec3> direction;
  std::vector<int> allowed;            // nodes whose value is not NaN, ascending
  std::vector<glm::dvec3> normalised;  // storage behind `direction` when copied

  Frame() = default;
  Frame(Frame&&) = default;  // moving a vector keeps its buffer, so `direction` stays valid
  Frame& operator=(Frame&&) = default;
};

// Checks a slice (std::invalid_argument naming `frame` on a problem).
Frame checkedFrame(const PathSlice& slice, int frame);
std::vector<Frame> checkedFrames(const PathProblem& problem);  // all frames, in parallel
// Drops allowed nodes whose direction equals another allowed node's (bitwise, -0 = +0),
// keeping the highest value and on ties the lowest index. Every bound depends only on
// directions, so a dropped twin could always be swapped for its kept twin in a path
// without losing value or feasibility, and with the solver's tie rule (lowest index)
// the solver returns the same path with or without this step. Regular lon/lat grids
// repeat the pole direction once per longitude (129 times in the key-light grid), and
// the pole's neighbourhoods are the densest: on the benchmark this removes 22% of the
// C2 states and nearly half of the C2 time.
void keepOnePerDirection(Frame& frame);
void checkBound(double bound, const char* name);

// "angle <= bound" for an angle computed from unit vectors (stepAngle, turnAngle),
// decided from a dot product the caller already has, falling back to the exact angle
// only in a thin band around the bound. The band (1e-9 rad, and 1e-13 in the dot) is far
// wider than the rounding of the dot product (with |d| = 1 to 2e-15) or of the atan2
// angle, so the fast answers always agree with the exact one: the solver, the neighbour
// lists and slowestFeasibleStep all apply the same predicate, bit for bit, whichever
// path through the test they take.
class AngleBound {
 public:
  explicit AngleBound(double bound) : bound_(bound) {
    constexpr double kMargin = 1e-9, kDot = 1e-13;
    accept_ = bound > kMargin ? std::cos(bound - kMargin) + kDot : 2.0;
    reject_ = bound + kMargin < kPi ? std::cos(bound + kMargin) - kDot : -2.0;
    // 3D distance enclosing every direction that can pass, padded against rounding.
    chord_ = 2.0 * std::sin(std::min(bound + kMargin, kPi) / 2.0) + 1e-12;
  }
  double bound() const { return bound_; }
  // A dot product at or above accept() passes; below reject() fails; between, exact.
  double accept() const { return accept_; }
  double reject() const { return reject_; }
  double chord() const { return chord_; }
  bool unbounded() const { return bound_ >= kPi; }

  // exact() returns the angle; only called when the dot product cannot decide.
  template <class Exact>
  bool holds(double dot, Exact&& exact) const {
    if (dot >= accept_) return true;
    if (dot < reject_) return false;
    return exact() <= bound_;
  }

 private:
  double bound_, accept_, reject_, chord_;
};

// floor() as an int for values well inside the int range. std::floor is a library call
// on baseline x86-64 (no SSE4.1 round instruction), and the queries call it per row.
inline int floorToInt(double x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<double>(i));
}

// Orthonormal tangent basis at unit d (which of the infinitely many does not matter).
inline void tangentBasis(const glm::dvec3& d, glm::dvec3& e1, glm::dvec3& e2) {
  const glm::dvec3 a = std::abs(d.x) < 0.6   ? glm::dvec3(1, 0, 0)
                       : std::abs(d.y) < 0.6 ? glm::dvec3(0, 1, 0)
                                             : glm::dvec3(0, 0, 1);
  e1 = glm::normalize(glm::cross(d, a));
  e2 = glm::cross(d, e1);
}

// The nodes of one frame binned into cubic cells of a box around them. A query returns
// every node within a 3D distance `radius` of a point (and some farther ones: callers
// apply the exact test). Cells are stored x-fastest, so the cells of one (y, z) row of
// the query box are one contiguous run of slots: a query is at most a few runs.
class DirectionIndex {
 public:
  struct Slot {
    glm::dvec3 d;
    double value;  // the caller's, per node (the solver's best value so far)
    int node;
  };

  // nodes: which entries of `direction` to index (ascending; the slot order within a
  // cell keeps that order, which makes every scan deterministic). Cells have a side of
  // cell_fraction * radius. Smaller cells test fewer nodes outside the ball but cost
  // more rows and cells per query; measured on the key-light grid (3 degree bound):
  // a query for every node in the ball (kListCells) takes 320 ns at 1 radius, 410 ns at
  // 0.5; one for the best node of value-sorted cells (kBestCells) 150 ns at 2 radii,
  // 280 ns at 1, 480 ns at 0.5.
  static constexpr double kListCells = 1.0, kBestCells = 2.0;
  // by_field: also fill x(), y(), z(), node() (appendWithin needs them).
  void build(std::span<const glm::dvec3> direction, const std::vector<int>& nodes, double radius, double cell_fraction,
             bool by_field = false);

  const std::vector<Slot>& slots() const { return slots_; }
  // The slots' directions and nodes by field, in build order, with four entries of
  // padding (for the vector scan of appendWithin; only after a build by_field; not
  // reordered by sortCellsByValue).
  const double* x() const { return x_.data(); }
  const double* y() const { return y_.data(); }
  const double* z() const { return z_.data(); }
  const int* node() const { return node_.data(); }
  template <class F>
  void setValues(F&& value_of_node) {
    for (Slot& s : slots_) s.value = value_of_node(s.node);
  }

  // Orders each cell's slots by value, highest first (node ascending on ties), for
  // queries that want the best slot of a cell and can stop at the first feasible one.
  void sortCellsByValue();

  // f(begin, end) for runs of slots covering every node within `radius` of q. With
  // per_cell, each run is one cell (for cells sorted by value); else a run is all the
  // cells of one row of the query box that the ball's cross-section reaches.
  template <bool per_cell = false, class F>
  void forEachRun(const glm::dvec3& q, F&& f) const {
    if (slots_.empty()) return;
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      const double l = (q[a] - radius_ - min_[a]) * inv_side_, h = (q[a] + radius_ - min_[a]) * inv_side_;
      if (h < 0.0 || l >= dims_[a]) return;
      lo[a] = std::max(0, floorToInt(std::max(l, -1.0)));
      hi[a] = std::min(dims_[a] - 1, floorToInt(std::min(h, static_cast<double>(dims_[a]))));
    }
    const double r2 = radius_ * radius_;
    for (int z = lo[2]; z <= hi[2]; ++z) {
      const double dz = axisGap(q.z, 2, z);
      for (int y = lo[1]; y <= hi[1]; ++y) {
        const double dy = axisGap(q.y, 1, y);
        const double rest = r2 - dz * dz - dy * dy;
        if (rest < 0.0) continue;  // the whole row misses the ball
        // Only the cells of the row that the ball's cross-section reaches.
        const double w = std::sqrt(rest);
        const int x0 = std::max(lo[0], floorToInt(std::max((q.x - w - min_.x) * inv_side_, -1.0)));
        const int x1 =
            std::min(hi[0], floorToInt(std::min((q.x + w - min_.x) * inv_side_, static_cast<double>(dims_[0]))));
        if (x0 > x1) continue;
        const int row = (z * dims_[1] + y) * dims_[0];
        if constexpr (per_cell) {
          for (int c = row + x0; c <= row + x1; ++c)
            if (cell_start_[c] < cell_start_[c + 1]) f(cell_start_[c], cell_start_[c + 1]);
        } else {
          const int b = cell_start_[row + x0], e = cell_start_[row + x1 + 1];
          if (b < e) f(b, e);
        }
      }
    }
  }

 private:
  double axisGap(double v, int a, int cell) const {
    const double c0 = min_[a] + cell * side_;
    return v < c0 ? c0 - v : std::max(0.0, v - (c0 + side_));
  }

  std::vector<Slot> slots_;
  std::vector<double> x_, y_, z_;
  std::vector<int> node_;
  std::vector<int> cell_start_;
  glm::dvec3 min_{0.0};
  int dims_[3] = {1, 1, 1};
  double side_ = 1.0, inv_side_ = 1.0, radius_ = 0.0;
};

// Appends to `out` the indexed nodes that pass `bound` against q (stepAngle <= bound),
// in slot order. The loop writes every candidate and advances by the test's outcome,
// without a branch: about half the candidates pass, unpredictably, and mispredicted
// branches were most of the time of a branchy loop. It runs four candidates at a time
// with AVX2 when `avx2` (from useAvx2()); a run with a candidate in the band that needs
// the exact angle is redone the slow way. Both paths give the same lists.
void appendWithin(const DirectionIndex& index, const AngleBound& bound, const glm::dvec3& q, bool avx2,
                  std::vector<int>& out);

// Whether the vector paths may run: the processor has AVX2 and KEYLIGHT_DP_NO_AVX2 is
// unset (set, it forces the scalar paths: for tests, which check that both give the
// same results, and for timing them). Reads the environment: call once per solve.
bool useAvx2();

// The solvers (solve_c1.cpp, solve_c2.cpp): the chosen node per frame, on checked and
// deduplicated frames that all have an allowed node. They throw through throwInfeasible.
std::vector<int> solveC1(const std::vector<Frame>& frames, const PathBounds& bounds, PathSolveStats& stats);
std::vector<int> solveC2(const std::vector<Frame>& frames, const PathBounds& bounds, PathSolveStats& stats);

// Feasibility (feasibility.cpp). bottleneck: slowestFeasibleStep on checked frames.
// throwInfeasible: the std::runtime_error for bounds no path meets, naming that step.
std::string degrees(double rad);  // "12.345678 deg"
void requireAllowedNodes(const std::vector<Frame>& frames);
double bottleneck(const std::vector<Frame>& frames);
[[noreturn]] void throwInfeasible(const std::vector<Frame>& frames, const PathBounds& bounds);

}  // namespace keylight::dp_detail
