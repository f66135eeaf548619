#include "internal.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstdio>
#include <stdexcept>
#include <string>

namespace keylight::dp_detail {

std::string degrees(double rad) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f deg", rad * 180.0 / kPi);
  return buf;
}

void requireAllowedNodes(const std::vector<Frame>& frames) {
  for (std::size_t t = 0; t < frames.size(); ++t)
    if (frames[t].allowed.empty())
      throw std::runtime_error("path problem frame " + std::to_string(t) +
                               ": no allowed node (every value is NaN), so no path exists");
}

// Bottleneck: the least, over paths, of the largest step. b[t][j] is that least largest
// step over paths ending at node j of frame t. Only steps up to a trial radius are
// scanned (the cell index needs a radius); the radius doubles until a path exists. A
// result at radius r is exact: a path whose largest step beats it would use only steps
// below r, and those were all scanned.

namespace {

double bottleneckWithin(const std::vector<Frame>& frames, double radius) {
  const AngleBound within(radius);
  constexpr double kMargin = 1e-9, kDot = 1e-13;  // as AngleBound, for per-node bounds
  std::vector<double> b_prev(frames[0].direction.size(), kInf), b_cur;
  for (int n : frames[0].allowed) b_prev[n] = 0.0;
  std::vector<int> reach = frames[0].allowed;
  DirectionIndex index;
  std::vector<double> slot_accept;
  for (std::size_t t = 0; t + 1 < frames.size(); ++t) {
    const Frame& next = frames[t + 1];
    index.build(frames[t].direction, reach, within.chord(), DirectionIndex::kListCells);
    index.setValues([&](int n) { return b_prev[n]; });
    const auto& slots = index.slots();
    slot_accept.resize(slots.size());
    for (std::size_t s = 0; s < slots.size(); ++s) {
      const double b = slots[s].value;
      // A dot above this proves the step is no larger than b: max(b, step) = b.
      slot_accept[s] = b > kMargin ? std::cos(b - kMargin) + kDot : 2.0;
    }
    b_cur.assign(next.direction.size(), kInf);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, next.allowed.size(), kGrain), [&](const auto& r) {
      for (std::size_t k = r.begin(); k < r.end(); ++k) {
        const int j = next.allowed[k];
        const glm::dvec3 q = next.direction[j];
        double best = kInf, reject = -2.0;  // reject: a dot below it proves step > best
        index.forEachRun(q, [&](int s0, int s1) {
          for (int s = s0; s < s1; ++s) {
            const double bi = slots[s].value;
            if (bi >= best) continue;
            const glm::dvec3& d = slots[s].d;
            const double dot = glm::dot(d, q);
            double cand;
            if (dot >= slot_accept[s]) {
              cand = bi;
            } else {
              if (dot < reject) continue;
              const double step = stepAngle(d, q);
              if (step > radius) continue;
              cand = std::max(bi, step);
            }
            if (cand < best) {
              best = cand;
              reject = best + kMargin < kPi ? std::cos(best + kMargin) - kDot : -2.0;
            }
          }
        });
        b_cur[j] = best;
      }
    });
    reach.clear();
    for (int j : next.allowed)
      if (b_cur[j] < kInf) reach.push_back(j);
    if (reach.empty()) return kInf;
    b_prev.swap(b_cur);
  }
  double best = kInf;
  for (int j : reach) best = std::min(best, b_prev[j]);
  return best;
}

}  // namespace

double bottleneck(const std::vector<Frame>& frames) {
  if (frames.size() < 2) return 0.0;
  for (const Frame& f : frames)
    if (f.allowed.empty()) return kInf;
  // Start near the node spacing of the densest frame, where most problems are feasible.
  std::size_t most = 1;
  for (const Frame& f : frames) most = std::max(most, f.allowed.size());
  double radius = std::min(kPi, std::sqrt(4.0 * kPi / static_cast<double>(most)));
  for (;;) {
    const double b = bottleneckWithin(frames, radius);
    if (b < kInf || radius >= kPi) return b;  // every step is <= pi: feasible by then
    radius = std::min(kPi, 2.0 * radius);
  }
}

[[noreturn]] void throwInfeasible(const std::vector<Frame>& frames, const PathBounds& bounds) {
  const double slowest = bottleneck(frames);
  if (slowest > bounds.max_step_rad || !bounds.max_turn_rad)
    throw std::runtime_error("no path keeps every step within " + degrees(bounds.max_step_rad) +
                             ": the slowest feasible step is " + degrees(slowest) +
                             " (max_step_rad >= " + std::to_string(slowest) + ")");
  throw std::runtime_error("no path keeps every step within " + degrees(bounds.max_step_rad) +
                           " and every turn within " + degrees(*bounds.max_turn_rad) +
                           ": steps alone are feasible from " + degrees(slowest) +
                           " (the slowest feasible step), so the turn bound rules every path out; "
                           "raise max_turn_rad or max_step_rad");
}

}  // namespace keylight::dp_detail
