#include <keylight/planner/key_search.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/planner/view_phases.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <utility>

namespace keylight {
namespace {

// What an evaluation reads of its node, bit for bit: the eye vector, and for the
// simplified mode the basis weights (the only ways evaluate() sees the direction).
// Nodes with equal keys get equal terms, so one evaluation serves them all: the key
// grid's pole row is lon_count copies of the headlight (spherical_grid.h).
using NodeKey = std::array<std::uint64_t, 3 + (kMaxBasisCount + 1) / 2>;

NodeKey nodeKey(const SphericalGrid& grid, int i, SearchMode mode, BasisLayout layout) {
  NodeKey key{};
  const glm::dvec3 e = grid.eyeVector(i);
  key[0] = std::bit_cast<std::uint64_t>(e.x);
  key[1] = std::bit_cast<std::uint64_t>(e.y);
  key[2] = std::bit_cast<std::uint64_t>(e.z);
  if (mode == SearchMode::Simplified) {
    const BasisWeights beta = basisWeights(grid.node(i), layout);
    for (int k = 0; k < kMaxBasisCount; k += 2) {
      const std::uint32_t hi = std::bit_cast<std::uint32_t>(beta.w[k]);
      const std::uint32_t lo = k + 1 < kMaxBasisCount ? std::bit_cast<std::uint32_t>(beta.w[k + 1]) : 0u;
      key[3 + k / 2] = (static_cast<std::uint64_t>(hi) << 32) | lo;
    }
  }
  return key;
}

// The accurate objective of the search's views (evaluateAccurateKeyLight), their samples
// stacked once per search.
struct AccurateOverViews {
  std::span<const ViewContext> views;
  const StackedSamples* stacked = nullptr;  // the views' samples, when there are several

  KeyLightTerms operator()(const LightingModel& model, const glm::dvec3& to_light,
                           const KeyObjectiveOptions& options) const {
    return evaluateAccurateKeyLight(views, model, to_light, options, stacked);
  }
};

// Evaluates the objective at fine-grid nodes on request, each distinct direction once
// (nodeKey), writing the slice's own slots: what is evaluated depends only on the
// requests, and every evaluation is independent, so the slice is the same for any
// thread count.
class NodeEvaluator {
 public:
  NodeEvaluator(const AccurateOverViews& accurate, const LightingModel& model, const SphericalGrid& grid,
                const KeyObjectiveOptions& options, SearchMode mode, const KeySearchSettings& settings,
                std::span<const BasisIlluminance> prebuilt_bases, const ProgressCallback& progress, KeySlice& slice)
      : accurate_(accurate),
        frame_(accurate.views[0].frame),
        model_(model),
        grid_(grid),
        options_(options),
        mode_(mode),
        progress_(progress),
        slice_(slice) {
    if (mode == SearchMode::Simplified) {
      const std::span<const ViewContext> views = accurate.views;
      if (prebuilt_bases.empty())
        own_bases_ = basisIlluminance(views, model);
      else if (prebuilt_bases.size() != views.size())
        throw std::invalid_argument("searchKeyLight: one basis per view");
      const std::span<const BasisIlluminance> bases =
          prebuilt_bases.empty() ? std::span<const BasisIlluminance>(own_bases_) : prebuilt_bases;
      layout_ = bases[0].layout;
      simplified_.reserve(views.size());
      for (std::size_t v = 0; v < views.size(); ++v)
        simplified_.emplace_back(views[v], bases[v], options, settings.simplified);
      const SliceEngine& engine = settings.slice_engine ? *settings.slice_engine : cpuSliceEngine();
      for (const SimplifiedEvaluator& e : simplified_) prepared_.push_back(engine.prepare(e));
    }
  }

  bool done(int i) const { return slice_.evaluated[i] != 0; }

  // Evaluates every node of `nodes` not evaluated yet (in the order given).
  void evaluate(const std::vector<int>& nodes) {
    std::vector<int> unique;
    std::vector<std::pair<int, int>> copies;  // (node, node it copies)
    for (const int i : nodes) {
      if (done(i) || queued_.count(i)) continue;
      const auto [it, inserted] = first_.emplace(nodeKey(grid_, i, mode_, layout_), i);
      if (inserted)
        unique.push_back(i);
      else
        copies.emplace_back(i, it->second);
      queued_.insert(i);
    }
    const int planned = done_count_ + static_cast<int>(unique.size() + copies.size());
    if (simplified_.empty()) {
      tbb::parallel_for(0, static_cast<int>(unique.size()), [&](int u) {
        const int i = unique[u];
        slice_.terms[i] = accurate_(model_, grid_.worldVector(i, frame_), options_);
        const int n = progress_done_ += 1;
        if (progress_) progress_(done_count_ + n, planned);
      });
      progress_done_ = 0;
    } else {
      evaluateSimplified(unique, planned);
    }
    for (const int i : unique) slice_.value[i] = static_cast<float>(slice_.terms[i].key);
    for (const int i : unique) slice_.evaluated[i] = 1;
    for (const auto& [i, from] : copies) {
      slice_.terms[i] = slice_.terms[from];
      slice_.value[i] = slice_.value[from];
      slice_.evaluated[i] = 1;
    }
    for (const int i : nodes) queued_.erase(i);
    slice_.evaluations += static_cast<int>(unique.size());
    done_count_ = planned;
  }

 private:
  // Section 5's objective at the nodes on the slice engine: the view's, or the mean of the
  // views' (in view order).
  void evaluateSimplified(const std::vector<int>& unique, int planned) {
    const std::size_t n = unique.size(), views = prepared_.size();
    std::vector<LonLat> directions(n);
    for (std::size_t u = 0; u < n; ++u) directions[u] = grid_.node(unique[u]);
    std::vector<std::vector<KeyLightTerms>> per_view(views, std::vector<KeyLightTerms>(n));
    for (std::size_t v = 0; v < views; ++v) {
      const SliceProgress progress = [&, v](int done) {
        if (progress_) progress_(done_count_ + static_cast<int>((v * n + done) / views), planned);
      };
      prepared_[v]->evaluate(directions, per_view[v], progress);
    }
    std::vector<KeyLightTerms> terms(views);
    for (std::size_t u = 0; u < n; ++u) {
      if (views == 1) {
        slice_.terms[unique[u]] = per_view[0][u];
        continue;
      }
      for (std::size_t v = 0; v < views; ++v) terms[v] = per_view[v][u];
      slice_.terms[unique[u]] = meanKeyLightTerms(terms);
    }
  }

  const AccurateOverViews& accurate_;
  EyeFrame frame_;
  const LightingModel& model_;
  const SphericalGrid& grid_;
  const KeyObjectiveOptions& options_;
  SearchMode mode_;
  const ProgressCallback& progress_;
  KeySlice& slice_;
  std::vector<BasisIlluminance> own_bases_;
  BasisLayout layout_ = BasisLayout::PaperMean;
  std::vector<SimplifiedEvaluator> simplified_;           // one per view (simplified mode)
  std::vector<std::unique_ptr<PreparedSlice>> prepared_;  // each on the slice engine
  std::map<NodeKey, int> first_;                          // direction -> the node that holds its evaluation
  std::set<int> queued_;
  int done_count_ = 0;
  std::atomic<int> progress_done_{0};
};

// n of a grid step pi / 2^n.
int gridLevel(const SphericalGrid& grid) {
  const int n = static_cast<int>(std::lround(std::log2(std::numbers::pi / grid.step)));
  if (n < 0 || std::abs(std::ldexp(std::numbers::pi, -n) - grid.step) > 1e-12 * grid.step)
    throw std::invalid_argument("searchKeyLight: coarse-to-fine needs a grid step of pi / 2^n");
  return n;
}

// The fixed order of nodes (stability_common.h's): higher value first, the lower index on
// ties; NaN below everything.
bool above(const std::vector<float>& v, int a, int b) {
  if (std::isnan(v[b])) return !std::isnan(v[a]);
  if (std::isnan(v[a])) return false;
  return v[a] > v[b] || (v[a] == v[b] && a < b);
}

// The 8-neighbourhood of node (i, j) on its grid, longitude wrapping where the grid wraps
// (a neighbour may be the node itself on a grid one node wide).
std::vector<int> gridNeighbours(const SphericalGrid& g, int i, int j) {
  std::vector<int> out;
  for (int dj = -1; dj <= 1; ++dj)
    for (int di = -1; di <= 1; ++di) {
      if (!di && !dj) continue;
      int ni = i + di;
      const int nj = j + dj;
      if (nj < 0 || nj >= g.lat_count) continue;
      if (g.lon_wraps)
        ni = (ni + g.lon_count) % g.lon_count;
      else if (ni < 0 || ni >= g.lon_count)
        continue;
      out.push_back(g.index(ni, nj));
    }
  return out;
}

// Local maxima of a slice on its grid (8-neighbourhood), best first.
std::vector<int> localMaximaBestFirst(const SphericalGrid& g, const std::vector<float>& v) {
  std::vector<int> maxima;
  for (int j = 0; j < g.lat_count; ++j)
    for (int i = 0; i < g.lon_count; ++i) {
      const int c = g.index(i, j);
      if (std::isnan(v[c])) continue;
      bool is_max = true;
      for (const int nb : gridNeighbours(g, i, j))
        if (nb != c && above(v, nb, c)) is_max = false;
      if (is_max) maxima.push_back(c);
    }
  std::sort(maxima.begin(), maxima.end(), [&](int a, int b) { return above(v, a, b); });
  return maxima;
}

// A window of fine-grid indices; longitudes unwrapped (taken mod lon_count when the grid wraps).
struct Window {
  int lon_lo, lon_hi, lat_lo, lat_hi;
};

std::vector<int> windowNodes(const SphericalGrid& g, const Window& w) {
  std::vector<int> nodes;
  for (int j = w.lat_lo; j <= w.lat_hi; ++j)
    for (int u = w.lon_lo; u <= w.lon_hi; ++u)
      nodes.push_back(g.index(((u % g.lon_count) + g.lon_count) % g.lon_count, j));
  return nodes;
}

// Clamps a window to the grid (a wrapping grid's longitudes to one turn). The fine grid
// can reach past the coarse grid's last row (or column): the key grid's last latitude is
// 42 pi/128 at n = 7 but 5 pi/16 at n = 4, a band no coarse node samples. A window that
// reaches the coarse grid's last row takes that band in, since the optimum often lies on
// the grid's rim (lat_hi_coarse, lon_hi_coarse: the fine index of the coarse grid's last
// row and column).
Window clampWindow(const SphericalGrid& g, Window w, int lat_hi_coarse, int lon_hi_coarse) {
  if (w.lat_hi >= lat_hi_coarse) w.lat_hi = g.lat_count - 1;
  if (!g.lon_wraps && w.lon_hi >= lon_hi_coarse) w.lon_hi = g.lon_count - 1;
  w.lat_lo = std::max(w.lat_lo, 0), w.lat_hi = std::min(w.lat_hi, g.lat_count - 1);
  if (g.lon_wraps) {
    if (w.lon_hi - w.lon_lo + 1 > g.lon_count) w.lon_hi = w.lon_lo + g.lon_count - 1;
  } else {
    w.lon_lo = std::max(w.lon_lo, 0), w.lon_hi = std::min(w.lon_hi, g.lon_count - 1);
  }
  return w;
}

// Refines one coarse maximum (fine indices ci, cj): evaluates its window, and grows each
// side on which the window's best node lies while that side can grow.
void refineAround(NodeEvaluator& eval, const SphericalGrid& g, const SphericalGrid& coarse,
                  const std::vector<float>& value, int ci, int cj, int r, const KeySearchSettings& s) {
  const int R = s.refine_radius * r;
  const int lat_hi_coarse = (coarse.lat_count - 1) * r, lon_hi_coarse = (coarse.lon_count - 1) * r;
  Window w = clampWindow(g, {ci - R, ci + R, cj - R, cj + R}, lat_hi_coarse, lon_hi_coarse);
  for (int growth = 0;; ++growth) {
    eval.evaluate(windowNodes(g, w));
    if (growth >= s.max_window_growth) return;
    int best = -1, best_u = 0, best_j = 0;
    for (int j = w.lat_lo; j <= w.lat_hi; ++j)
      for (int u = w.lon_lo; u <= w.lon_hi; ++u) {
        const int i = g.index(((u % g.lon_count) + g.lon_count) % g.lon_count, j);
        if (best < 0 || above(value, i, best)) best = i, best_u = u, best_j = j;
      }
    const bool full_turn = g.lon_wraps && w.lon_hi - w.lon_lo + 1 >= g.lon_count;
    Window grown = w;
    if (best_u == w.lon_lo && !full_turn) grown.lon_lo -= r;
    if (best_u == w.lon_hi && !full_turn) grown.lon_hi += r;
    if (best_j == w.lat_lo) grown.lat_lo -= r;
    if (best_j == w.lat_hi) grown.lat_hi += r;
    grown = clampWindow(g, grown, lat_hi_coarse, lon_hi_coarse);
    if (grown.lon_lo == w.lon_lo && grown.lon_hi == w.lon_hi && grown.lat_lo == w.lat_lo && grown.lat_hi == w.lat_hi)
      return;
    w = grown;
  }
}

// Fills the nodes not evaluated with the bilinear interpolation (section 5.1's, in (lon,
// lat)) of the coarse slice, term by term.
void fillFromCoarse(KeySlice& slice, const SphericalGrid& coarse, const std::vector<int>& fine_of_coarse) {
  const SphericalGrid& g = slice.grid;
  std::array<std::vector<float>, 4> c;
  for (auto& v : c) v.resize(coarse.size());
  for (int k = 0; k < coarse.size(); ++k) {
    const KeyLightTerms& t = slice.terms[fine_of_coarse[k]];
    c[0][k] = static_cast<float>(t.local), c[1][k] = static_cast<float>(t.shadow);
    c[2][k] = static_cast<float>(t.aerial), c[3][k] = static_cast<float>(t.key);
  }
  for (int i = 0; i < g.size(); ++i) {
    if (slice.evaluated[i]) continue;
    const LonLat d = g.node(i);
    KeyLightTerms t;
    t.local = coarse.bilinear(c[0], d), t.shadow = coarse.bilinear(c[1], d);
    t.aerial = coarse.bilinear(c[2], d), t.key = coarse.bilinear(c[3], d);
    slice.terms[i] = t;
    slice.value[i] = static_cast<float>(t.key);
  }
}

void coarseToFine(NodeEvaluator& eval, KeySlice& slice, const KeySearchSettings& s) {
  const SphericalGrid& g = slice.grid;
  const int n = gridLevel(g);
  if (s.coarse_n >= n) throw std::invalid_argument("searchKeyLight: coarse_n must be below the grid's n");
  const int r = 1 << (n - s.coarse_n);
  const SphericalGrid coarse = makeGrid(g.lon_min, g.lon_max, g.lat_min, g.lat_max, s.coarse_n, g.lon_wraps);
  // Coarse node (i, j) is fine node (i r, j r) (same origin, step r times the fine one).
  std::vector<int> fine_of_coarse(coarse.size());
  for (int k = 0; k < coarse.size(); ++k) {
    const int fi = coarse.lonIndex(k) * r, fj = coarse.latIndex(k) * r;
    if (fi >= g.lon_count || fj >= g.lat_count) throw std::invalid_argument("searchKeyLight: coarse grid not nested");
    fine_of_coarse[k] = g.index(fi, fj);
  }
  eval.evaluate(fine_of_coarse);
  std::vector<float> coarse_value(coarse.size());
  for (int k = 0; k < coarse.size(); ++k) coarse_value[k] = slice.value[fine_of_coarse[k]];
  const std::vector<int> maxima = localMaximaBestFirst(coarse, coarse_value);
  // Every node of a window is evaluated before refineAround reads it: its best is exact.
  for (int m = 0; m < std::min<int>(s.refine_maxima, static_cast<int>(maxima.size())); ++m) {
    const int k = maxima[m];
    refineAround(eval, g, coarse, slice.value, coarse.lonIndex(k) * r, coarse.latIndex(k) * r, r, s);
  }
  fillFromCoarse(slice, coarse, fine_of_coarse);
}

}  // namespace

std::optional<std::array<double, 4>> fitCheckCorrection(const SphericalGrid& g, const std::vector<float>& simplified,
                                                        std::span<const std::pair<int, double>> accurate) {
  double ata[4][4] = {}, atb[4] = {};
  int count = 0;
  for (const auto& [node, value] : accurate) {
    if (node < 0 || node >= g.size() || static_cast<std::size_t>(node) >= simplified.size()) continue;
    const double s = simplified[node];
    if (std::isnan(s) || !(s > 0.0) || !(value > 0.0)) continue;
    const glm::dvec3 e = g.eyeVector(node);
    const double row[4] = {1.0, e.x, e.y, e.z};
    const double y = std::log(value / s);
    for (int a = 0; a < 4; ++a) {
      atb[a] += row[a] * y;
      for (int b = 0; b < 4; ++b) ata[a][b] += row[a] * row[b];
    }
    ++count;
  }
  if (count < 4) return std::nullopt;
  constexpr double kRidge = 1e-3;
  for (int a = 1; a < 4; ++a) ata[a][a] += kRidge;
  // Gaussian elimination with partial pivoting (the system is 4 x 4 and, with the
  // ridge, positive definite).
  for (int col = 0; col < 4; ++col) {
    int pivot = col;
    for (int r = col + 1; r < 4; ++r)
      if (std::abs(ata[r][col]) > std::abs(ata[pivot][col])) pivot = r;
    if (!(std::abs(ata[pivot][col]) > 1e-12)) return std::nullopt;
    std::swap(ata[col], ata[pivot]);
    std::swap(atb[col], atb[pivot]);
    for (int r = col + 1; r < 4; ++r) {
      const double f = ata[r][col] / ata[col][col];
      for (int c = col; c < 4; ++c) ata[r][c] -= f * ata[col][c];
      atb[r] -= f * atb[col];
    }
  }
  std::array<double, 4> x{};
  for (int r = 3; r >= 0; --r) {
    double v = atb[r];
    for (int c = r + 1; c < 4; ++c) v -= ata[r][c] * x[c];
    x[r] = v / ata[r][r];
  }
  for (const double v : x)
    if (!std::isfinite(v)) return std::nullopt;
  return x;
}

namespace {

// The accurate check of the simplified optimum (KeySearchSettings::accurate_check): the
// best simplified local maxima re-ranked by the accurate objective, then optionally an
// accurate steepest ascent, then the corrected rounds. Each accurate evaluation is
// independent and the order of the candidates is fixed (best first, index on ties), so
// the outcome does not depend on the thread count.
// `exact`: the slice's evaluated values, NaN elsewhere.
void checkAccurately(const AccurateOverViews& accurate, const LightingModel& model, const KeyObjectiveOptions& options,
                     const KeySearchSettings& s, const std::vector<float>& exact, KeySlice& slice) {
  const SphericalGrid& g = slice.grid;
  std::vector<int> candidates;
  {
    const std::vector<int> maxima = localMaximaBestFirst(g, exact);
    const double min_cos = std::cos(s.check_separation);
    for (const int m : maxima) {
      if (static_cast<int>(candidates.size()) >= s.accurate_check) break;
      bool apart = true;
      for (const int c : candidates)
        if (s.check_separation > 0.0 && glm::dot(g.eyeVector(m), g.eyeVector(c)) > min_cos) apart = false;
      if (apart) candidates.push_back(m);
    }
  }
  if (candidates.empty()) return;
  std::map<int, KeyLightTerms> done;  // node -> accurate terms
  // One evaluation per direction: the pole row's nodes are one direction (the first one).
  auto canonical = [&](int i) { return g.latIndex(i) == 0 && g.lat_min == 0.0 ? g.index(0, 0) : i; };
  auto evaluate = [&](std::vector<int> nodes) {
    for (int& i : nodes) i = canonical(i);
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    std::erase_if(nodes, [&](int i) { return done.count(i) > 0; });
    std::vector<KeyLightTerms> terms(nodes.size());
    tbb::parallel_for(0, static_cast<int>(nodes.size()), [&](int k) {
      terms[k] = accurate(model, g.worldVector(nodes[k], accurate.views[0].frame), options);
    });
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      done.emplace(nodes[k], terms[k]);
      slice.accurate_checked.emplace_back(nodes[k], terms[k]);
    }
  };
  auto better = [&](int a, int b) {  // a above b by the accurate objective (index on ties)
    const double va = done.at(a).key, vb = done.at(b).key;
    return va > vb || (va == vb && a < b);
  };
  // Steepest ascent of the accurate objective on the grid from the node given, to where it
  // ends (accurate_climb; with it off, the node itself).
  auto climb = [&](int best) {
    for (int step = 0; s.accurate_climb && step < s.max_climb_steps; ++step) {
      const int j = g.latIndex(best);
      std::vector<int> neighbours = gridNeighbours(g, g.lonIndex(best), j);
      // At the pole every node of the first ring is a neighbour, one grid step away; eight
      // of them at most, evenly spread in longitude (and the ring's last node on a grid that
      // does not wrap), since adjacent ones lie only step x sin(step) apart and all of them
      // would cost a light volume each (129 at n = 7).
      if (j == 0 && g.lat_min == 0.0 && g.lat_count > 1) {
        const int stride = std::max(1, g.lon_count / 8);
        for (int u = 0; u < g.lon_count; u += stride) neighbours.push_back(g.index(u, 1));
        if (!g.lon_wraps) neighbours.push_back(g.index(g.lon_count - 1, 1));
      }
      evaluate(neighbours);
      int next = best;
      for (const int nb : neighbours)
        if (better(canonical(nb), next)) next = canonical(nb);
      if (next == best) break;
      best = next;
    }
    return best;
  };
  evaluate(candidates);
  int best = canonical(candidates.front());
  for (const int c : candidates)
    if (better(canonical(c), best)) best = canonical(c);
  best = climb(best);
  // The corrected rounds (KeySearchSettings::check_correction_rounds). The simplified
  // landscape's error is smooth over the sphere (it comes from interpolating the basis),
  // so the accurate values already known say how it leans: fit log(accurate /
  // simplified) as c0 + c . l (fitCheckCorrection), rank the simplified maxima by the
  // corrected values, and evaluate the best ones not yet checked. `best` stays the best
  // of all nodes checked, so a round can only raise its accurate value.
  for (int round = 0; round < s.check_correction_rounds; ++round) {
    std::vector<std::pair<int, double>> known;  // node order: the same sums for any thread count
    for (const auto& [node, terms] : done) known.emplace_back(node, terms.key);
    const std::optional<std::array<double, 4>> fit = fitCheckCorrection(g, exact, known);
    if (!fit) break;
    // Over the evaluated nodes only: after the coarse-to-fine search that leaves the
    // basins it did not refine at their coarse nodes, which is why keylight plan runs the
    // rounds only on the whole slice (kDefaultCheckCorrectionRounds).
    std::vector<float> corrected(exact.size(), std::numeric_limits<float>::quiet_NaN());
    for (int i = 0; i < g.size(); ++i) {
      if (std::isnan(exact[i])) continue;
      const glm::dvec3 e = g.eyeVector(i);
      corrected[i] =
          static_cast<float>(exact[i] * std::exp((*fit)[0] + (*fit)[1] * e.x + (*fit)[2] * e.y + (*fit)[3] * e.z));
    }
    std::vector<int> fresh;
    for (const int m : localMaximaBestFirst(g, corrected)) {
      if (static_cast<int>(fresh.size()) >= s.check_correction_candidates) break;
      const int c = canonical(m);
      if (done.count(c) == 0 && std::find(fresh.begin(), fresh.end(), c) == fresh.end()) fresh.push_back(c);
    }
    if (fresh.empty()) break;
    evaluate(fresh);
    int round_best = fresh.front();
    for (const int c : fresh)
      if (better(c, round_best)) round_best = c;
    if (better(round_best, best)) best = climb(round_best);
  }
  slice.best = best;
}

}  // namespace

KeyLightTerms evaluateAccurateKeyLight(std::span<const ViewContext> views, const LightingModel& model,
                                       const glm::dvec3& to_light, const KeyObjectiveOptions& options,
                                       const StackedSamples* stacked) {
  if (views.empty()) throw std::invalid_argument("evaluateAccurateKeyLight: no view");
  if (views.size() == 1)
    return evaluateKeyLight(views[0], accurateIlluminance(views[0], model, to_light), to_light, options);
  StackedSamples own;
  if (!stacked || stacked->viewCount() != views.size()) own = stackSamples(views), stacked = &own;
  const std::vector<float> ill = accurateIlluminance(*stacked, model, to_light);
  std::vector<KeyLightTerms> terms(views.size());
  for (std::size_t v = 0; v < views.size(); ++v)
    terms[v] = evaluateKeyLight(views[v], stacked->part(ill, v), to_light, options);
  return meanKeyLightTerms(terms);
}

KeySlice searchKeyLight(const ViewContext& view, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const ProgressCallback& progress,
                        const BasisIlluminance* prebuilt_basis) {
  return searchKeyLight(view, model, grid, options, mode, KeySearchSettings{}, progress, prebuilt_basis);
}

KeySlice searchKeyLight(const ViewContext& view, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const KeySearchSettings& settings,
                        const ProgressCallback& progress, const BasisIlluminance* prebuilt_basis) {
  return searchKeyLight(
      std::span<const ViewContext>(&view, 1), model, grid, options, mode, settings, progress,
      prebuilt_basis ? std::span<const BasisIlluminance>(prebuilt_basis, 1) : std::span<const BasisIlluminance>());
}

KeySlice searchKeyLight(std::span<const ViewContext> views, const LightingModel& model, const SphericalGrid& grid,
                        const KeyObjectiveOptions& options, SearchMode mode, const KeySearchSettings& settings,
                        const ProgressCallback& progress, std::span<const BasisIlluminance> prebuilt_bases) {
  if (views.empty()) throw std::invalid_argument("searchKeyLight: no view");
  if (!shareEyeFrame(views)) throw std::invalid_argument("searchKeyLight: the views must share an eye frame");
  const auto start = std::chrono::steady_clock::now();
  // The stacked samples serve the accurate evaluations (the accurate mode, the check).
  StackedSamples stacked;
  if (views.size() > 1 && (mode == SearchMode::Accurate || settings.accurate_check > 0)) stacked = stackSamples(views);
  const AccurateOverViews accurate{views, &stacked};
  KeySlice slice;
  slice.grid = grid;
  slice.value.assign(grid.size(), 0.0f);
  slice.terms.assign(grid.size(), KeyLightTerms{});
  slice.evaluated.assign(grid.size(), 0);
  NodeEvaluator eval(accurate, model, grid, options, mode, settings, prebuilt_bases, progress, slice);
  if (settings.coarse_n > 0) {
    coarseToFine(eval, slice, settings);
  } else {
    std::vector<int> all(grid.size());
    for (int i = 0; i < grid.size(); ++i) all[i] = i;
    eval.evaluate(all);
  }
  // The best evaluated node; the first one on ties, as the exhaustive search.
  std::vector<float> exact(grid.size(), std::numeric_limits<float>::quiet_NaN());
  for (int i = 0; i < grid.size(); ++i)
    if (slice.evaluated[i]) exact[i] = slice.value[i];
  slice.best = argmax(exact).index;
  if (mode == SearchMode::Simplified && settings.accurate_check > 0) {
    const auto check_start = std::chrono::steady_clock::now();
    checkAccurately(accurate, settings.accurate_check_model ? *settings.accurate_check_model : model, options, settings,
                    exact, slice);
    slice.accurate_check_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - check_start).count();
  }
  slice.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The coarse-to-fine search ends before its count reaches the grid's: say it is done.
  if (progress && settings.coarse_n > 0) progress(grid.size(), grid.size());
  return slice;
}

}  // namespace keylight
