#include "internal.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <stdexcept>

namespace keylight::dp_detail {

namespace {

// C2: states are feasible steps (i at frame p, k at frame p+1), "pair p". A state's value
// is the best sum over paths ending with that step; a step (k, j) of pair p+1 may follow
// (i, k) when turnAngle(d_i, d_k, d_j) <= max_turn.
//
// The turn test, rewritten: turnAngle is the angle between d_j and d_i reflected through
// d_k (a half turn about d_k), an isometry, so it is also the angle between d_i and
// q = 2 (d_j . d_k) d_k - d_j. For a middle node k the predecessors i allowed before a
// given j are therefore those within max_turn of one point q: a disc query. The solver
// takes the middle nodes one at a time: it bins k's incoming states in k's tangent plane
// (a small grid that stays in the L1 cache) and answers the queries of all of k's
// outgoing states from it. A pair's states are stored by their earlier node, so the
// outgoing states of k are one contiguous row; the incoming ones are gathered for each
// pair by a (parallel, deterministic) counting sort.

// Builds rows for the given (ascending) nodes of a frame of n nodes; gen(node, out)
// appends a row. Rows are computed in parallel in fixed blocks and joined in node order,
// so the result does not depend on the thread count.
class RowBuilder {
 public:
  template <class Gen>
  void build(std::size_t n, const std::vector<int>& rows, Gen gen, std::vector<int>& offset,
             std::vector<int>& entries) {
    constexpr std::size_t kBlock = 256;
    const std::size_t blocks = (rows.size() + kBlock - 1) / kBlock;
    if (block_.size() < blocks) block_.resize(blocks);
    count_.assign(n, 0);
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t blk) {
      auto& out = block_[blk];
      out.clear();
      for (std::size_t r = blk * kBlock; r < std::min(rows.size(), (blk + 1) * kBlock); ++r) {
        const std::size_t before = out.size();
        gen(rows[r], out);
        count_[rows[r]] = static_cast<int>(out.size() - before);
      }
    });
    offset.resize(n + 1);
    offset[0] = 0;
    std::int64_t total = 0;
    for (std::size_t k = 0; k < n; ++k) {
      total += count_[k];
      if (total > INT32_MAX) throw std::runtime_error("path solver: too many states (tighten max_step_rad)");
      offset[k + 1] = static_cast<int>(total);
    }
    entries.resize(static_cast<std::size_t>(total));
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t blk) {
      if (block_[blk].empty()) return;
      std::copy(block_[blk].begin(), block_[blk].end(), entries.begin() + offset[rows[blk * kBlock]]);
    });
  }

 private:
  std::vector<std::vector<int>> block_;
  std::vector<int> count_;
};

// A pair's states, rows by earlier node. offset and back are kept for every pair (the
// backtrack needs them); later nodes and values only while the pair is being built and
// extended, in buffers reused from pair to pair.
struct PairRows {
  std::vector<int> offset;     // earlier frame node count + 1
  std::unique_ptr<int[]> back;  // state of pair p-1 it follows; -1: no feasible predecessor, -2: a start
};

// A reachable state entering a middle node.
struct InEntry {
  int node;   // earlier node
  int state;  // in the previous pair
  double value;
};

// The reachable states of a pair grouped by later node, earlier node ascending: a
// counting sort in fixed chunks of earlier nodes (counts per chunk, then each chunk
// scatters into its own slots), so it runs in parallel and gives the same result for
// any thread count.
class Incoming {
 public:
  std::vector<int> offset;  // later frame node count + 1
  std::vector<InEntry> entry;

  void build(const std::vector<int>& pair_offset, const std::vector<int>& succ, const int* back,
             const std::vector<double>& value, std::size_t later_nodes) {
    constexpr int kChunks = 16;
    const int rows = static_cast<int>(pair_offset.size()) - 1;
    count_.assign(static_cast<std::size_t>(kChunks) * later_nodes, 0);
    auto rowsOf = [&](int c) { return std::pair{rows * c / kChunks, rows * (c + 1) / kChunks}; };
    tbb::parallel_for(0, kChunks, [&](int c) {
      int* count = &count_[static_cast<std::size_t>(c) * later_nodes];
      const auto [r0, r1] = rowsOf(c);
      for (int s = pair_offset[r0]; s < pair_offset[r1]; ++s)
        if (back[s] != -1) ++count[succ[s]];
    });
    offset.assign(later_nodes + 1, 0);
    int total = 0;
    for (std::size_t k = 0; k < later_nodes; ++k) {
      offset[k] = total;
      for (int c = 0; c < kChunks; ++c) {
        int& n = count_[static_cast<std::size_t>(c) * later_nodes + k];
        const int here = n;
        n = total;  // becomes chunk c's first slot for k
        total += here;
      }
    }
    offset[later_nodes] = total;
    entry.resize(total);
    tbb::parallel_for(0, kChunks, [&](int c) {
      int* fill = &count_[static_cast<std::size_t>(c) * later_nodes];
      const auto [r0, r1] = rowsOf(c);
      for (int i = r0; i < r1; ++i)
        for (int s = pair_offset[i]; s < pair_offset[i + 1]; ++s)
          if (back[s] != -1) entry[fill[succ[s]]++] = InEntry{i, s, value[s]};
    });
  }

 private:
  std::vector<int> count_;
};

// One middle node's incoming states binned by cell for the turn queries, stored by field
// so that a scan over a run of cells is a loop of vector loads. The grid stays in the L1
// cache while all of the node's outgoing states query it. Four entries of padding let
// the vector scan read past a run's end (those lanes are masked off).
struct MidGrid {
  std::vector<double> x, y, z, value;
  std::vector<int> node, state;
  std::vector<int> start;  // cells + 1
  std::vector<int> cell_of;
  void resize(int n) {
    for (auto* v : {&x, &y, &z, &value}) v->resize(static_cast<std::size_t>(n) + 4);
    node.resize(static_cast<std::size_t>(n) + 4);
    state.resize(static_cast<std::size_t>(n) + 4);
  }
};

// The best entry for one query over runs of a grid: the highest value among entries
// whose direction passes the turn test against q (dot >= accept; exact when in the band
// below), lowest node on ties. Both scans are free of data-dependent branches: which
// entries pass is unpredictable, and a mispredicted branch costs more than the test.
// They return false when an entry fell in the band or tied the best value so far (both
// rare); the caller then redoes the query exactly. Either scan gives the same answer.
struct RunBest {
  double value = -std::numeric_limits<double>::infinity();
  int node = INT32_MAX;
  int entry = -1;
};

inline bool scanScalar(const MidGrid& g, const int* run, int runs, const glm::dvec3& q, double accept, double reject,
                       RunBest& best) {
  double bv = best.value;
  int be = best.entry;
  bool unsure = false;
  for (int u = 0; u < runs; u += 2)
    for (int e = run[u]; e < run[u + 1]; ++e) {
      const double dot = g.x[e] * q.x + g.y[e] * q.y + g.z[e] * q.z;
      const bool ok = dot >= accept;
      unsure |= ((dot >= reject) & !ok) | (ok & (g.value[e] == bv));
      const bool win = ok & (g.value[e] > bv);
      bv = win ? g.value[e] : bv;
      be = win ? e : be;
    }
  best.value = bv;
  best.entry = be;
  if (be >= 0) best.node = g.node[be];
  return !unsure;
}
struct ScalarScan {
  static bool scan(const MidGrid& g, const int* run, int runs, const glm::dvec3& q, double accept, double reject,
                   RunBest& best) {
    return scanScalar(g, run, runs, q, accept, reject, best);
  }
};

#if defined(__GNUC__) && defined(__x86_64__)
#define KEYLIGHT_DP_AVX2 1
// Four entries at a time (AVX2, chosen at run time: the build targets baseline x86-64).
// Products and sums are the scalar scan's, in the same order and without fused
// multiply-adds, so both see the same dot products.
__attribute__((target("avx2"))) inline bool scanAvx2(const MidGrid& g, const int* run, int runs,
                                                                    const glm::dvec3& q, double accept,
                                                                    double reject, RunBest& best) {
  const __m256d qx = _mm256_set1_pd(q.x), qy = _mm256_set1_pd(q.y), qz = _mm256_set1_pd(q.z);
  const __m256d acc = _mm256_set1_pd(accept), rej = _mm256_set1_pd(reject);
  const __m256d ninf = _mm256_set1_pd(-kInf), lane = _mm256_set_pd(3.0, 2.0, 1.0, 0.0);
  __m256d bv = ninf, bi = _mm256_set1_pd(-1.0), unsure = _mm256_setzero_pd();
  for (int u = 0; u < runs; u += 2) {
    const __m256d end = _mm256_set1_pd(run[u + 1]);
    for (int e = run[u]; e < run[u + 1]; e += 4) {
      const __m256d idx = _mm256_add_pd(_mm256_set1_pd(e), lane);
      const __m256d valid = _mm256_cmp_pd(idx, end, _CMP_LT_OQ);
      const __m256d dot = _mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(&g.x[e]), qx), _mm256_mul_pd(_mm256_loadu_pd(&g.y[e]), qy)),
          _mm256_mul_pd(_mm256_loadu_pd(&g.z[e]), qz));
      const __m256d ok = _mm256_and_pd(_mm256_cmp_pd(dot, acc, _CMP_GE_OQ), valid);
      const __m256d maybe = _mm256_and_pd(_mm256_cmp_pd(dot, rej, _CMP_GE_OQ), valid);
      const __m256d key = _mm256_blendv_pd(ninf, _mm256_loadu_pd(&g.value[e]), ok);
      unsure = _mm256_or_pd(unsure, _mm256_andnot_pd(ok, maybe));
      unsure = _mm256_or_pd(unsure, _mm256_and_pd(ok, _mm256_cmp_pd(key, bv, _CMP_EQ_OQ)));
      const __m256d win = _mm256_cmp_pd(key, bv, _CMP_GT_OQ);
      bv = _mm256_blendv_pd(bv, key, win);
      bi = _mm256_blendv_pd(bi, idx, win);
    }
  }
  if (_mm256_movemask_pd(unsure)) return false;
  alignas(32) double lv[4], li[4];
  _mm256_store_pd(lv, bv);
  _mm256_store_pd(li, bi);
  for (int l = 0; l < 4; ++l) {
    if (li[l] < 0.0) continue;
    const int e = static_cast<int>(li[l]);
    if (better(lv[l], g.node[e], best.value, best.node)) best = {lv[l], g.node[e], e};
  }
  return true;
}
struct Avx2Scan {
  __attribute__((target("avx2"))) static bool scan(const MidGrid& g, const int* run, int runs,
                                                                  const glm::dvec3& q, double accept, double reject,
                                                                  RunBest& best) {
    return scanAvx2(g, run, runs, q, accept, reject, best);
  }
};
#endif

constexpr std::size_t kMaxPatternRows = 8;  // rows of the query pattern: 5 with cells of half its radius

// The tangent-plane geometry shared by all middle nodes. Orthographic projection never
// lengthens a 3D distance, so predecessors passing the turn test project within
// turn_chord of q's projection, and every feasible predecessor within `extent` of 0.
// Cells are half the query radius.
struct TurnGeometry {
  double turn_chord, extent, side, inv;
  int dim, cells;
  double accept, reject;  // of the turn test on dot products
  // For a query point anywhere in a cell, the rows (dy) and cell spans (dx0..dx1) that
  // its disc can reach, relative to that cell: the union of those discs is a rounded
  // square, the same for every cell and middle node. Scanning it costs a few more entries
  // than the exact disc but saves the per-row square root and rounding of each query.
  struct PatternRow {
    int dy, dx0, dx1;
  };
  std::vector<PatternRow> pattern;

  TurnGeometry(const AngleBound& step, const AngleBound& turn)
      : turn_chord(turn.chord()), extent(step.chord()), accept(turn.accept()), reject(turn.reject()) {
    side = std::max({0.5 * turn_chord, 2.0 * extent / 32.0, 1e-12});
    dim = std::max(1, std::min(32, static_cast<int>(std::ceil(2.0 * extent / side))));
    inv = 1.0 / side;
    cells = dim * dim;
    const int reach = static_cast<int>(std::ceil(turn_chord / side));
    for (int dy = -reach; dy <= reach; ++dy) {
      const double gap = dy > 0 ? (dy - 1) * side : dy < 0 ? (-dy - 1) * side : 0.0;
      if (gap > turn_chord) continue;
      // (+1e-9: a half-width that is a whole number of cells, up to rounding, gets one more.)
      const int wx = static_cast<int>(std::ceil(std::sqrt(turn_chord * turn_chord - gap * gap) / side + 1e-9));
      pattern.push_back({dy, -wx, wx});
    }
    if (pattern.size() > kMaxPatternRows) throw std::logic_error("path solver: turn pattern too tall");
  }
  int cellCoord(double u) const { return std::min(dim - 1, std::max(0, floorToInt((u + extent) * inv))); }
};

// One pair's transition: for middle nodes mids[m0..m1) of frame p, bin each node's
// incoming states and answer the turn queries of all its outgoing states.
struct TurnStep {
  const TurnGeometry& geo;
  const AngleBound& turn;
  const Frame &prev, &mid, &next;
  const std::vector<int>& mids;
  const std::vector<int>& in_offset;
  const std::vector<InEntry>& in_entry;
  const std::vector<int>& offset;  // this pair's rows
  const std::vector<int>& succ;
  double* value_out;
  int* back_out;

  template <class Scan>
  void run(std::size_t m0, std::size_t m1, MidGrid& g) const {
    const auto& value = *next.value;
    g.start.resize(geo.cells + 1);
    for (std::size_t m = m0; m < m1; ++m) {
      const int k = mids[m];
      const glm::dvec3 dk = mid.direction[k];
      glm::dvec3 e1, e2;
      tangentBasis(dk, e1, e2);
      // Bin k's incoming states by their projection (counting sort).
      const int in0 = in_offset[k], n_in = in_offset[k + 1] - in0;
      const InEntry* src = &in_entry[in0];
      std::fill(g.start.begin(), g.start.end(), 0);
      g.cell_of.resize(n_in);
      g.resize(n_in);
      for (int e = 0; e < n_in; ++e) {
        const glm::dvec3& d = prev.direction[src[e].node];
        const int c = geo.cellCoord(glm::dot(d, e2)) * geo.dim + geo.cellCoord(glm::dot(d, e1));
        g.cell_of[e] = c;
        ++g.start[c + 1];
      }
      for (int c = 0; c < geo.cells; ++c) g.start[c + 1] += g.start[c];
      for (int e = 0; e < n_in; ++e) {
        const int at = g.start[g.cell_of[e]]++;
        const glm::dvec3& d = prev.direction[src[e].node];
        g.x[at] = d.x;
        g.y[at] = d.y;
        g.z[at] = d.z;
        g.value[at] = src[e].value;
        g.node[at] = src[e].node;
        g.state[at] = src[e].state;
      }
      for (int c = geo.cells; c > 0; --c) g.start[c] = g.start[c - 1];
      g.start[0] = 0;
      const int* start = g.start.data();
      const int dim = geo.dim;

      for (int s = offset[k]; s < offset[k + 1]; ++s) {
        const int j = succ[s];
        const glm::dvec3 dj = next.direction[j];
        const glm::dvec3 q = 2.0 * glm::dot(dj, dk) * dk - dj;
        const double qx = -glm::dot(dj, e1), qy = -glm::dot(dj, e2);
        // The runs of cells that discs centred anywhere in q's cell can reach.
        const int qcx = floorToInt((qx + geo.extent) * geo.inv), qcy = floorToInt((qy + geo.extent) * geo.inv);
        int run[2 * kMaxPatternRows];
        int runs = 0;
        for (const auto& row : geo.pattern) {
          const int cy = qcy + row.dy;
          if (cy < 0 || cy >= dim) continue;
          const int a0 = std::max(0, qcx + row.dx0), a1 = std::min(dim - 1, qcx + row.dx1);
          if (a0 > a1) continue;
          run[runs++] = start[cy * dim + a0];
          run[runs++] = start[cy * dim + a1 + 1];
        }
        RunBest best;
        if (!Scan::scan(g, run, runs, q, geo.accept, geo.reject, best)) [[unlikely]] {
          // Some entry is within rounding of the bound, or ties: the exact, branchy test.
          best = RunBest{};
          for (int u = 0; u < runs; u += 2)
            for (int e = run[u]; e < run[u + 1]; ++e) {
              const glm::dvec3 di(g.x[e], g.y[e], g.z[e]);
              if (!turn.holds(glm::dot(di, q), [&] { return turnAngle(di, dk, dj); })) continue;
              if (better(g.value[e], g.node[e], best.value, best.node)) best = {g.value[e], g.node[e], e};
            }
        }
        if (best.entry >= 0) {
          value_out[s] = best.value + static_cast<double>(value[j]);
          back_out[s] = g.state[best.entry];
        } else {
          back_out[s] = -1;
        }
      }
    }
  }
};

void runScalar(const TurnStep& step, std::size_t m0, std::size_t m1, MidGrid& g) {
  step.run<ScalarScan>(m0, m1, g);
}
#ifdef KEYLIGHT_DP_AVX2
// The whole per-node loop compiled for AVX2, so that the scan inlines into it.
__attribute__((target("avx2"), flatten)) void runAvx2(const TurnStep& step, std::size_t m0, std::size_t m1,
                                                      MidGrid& g) {
  step.run<Avx2Scan>(m0, m1, g);
}
#endif

}  // namespace

std::vector<int> solveC2(const std::vector<Frame>& frames, const PathBounds& bounds, PathSolveStats& stats) {
  const int T = static_cast<int>(frames.size());
  const AngleBound step(bounds.max_step_rad), turn(*bounds.max_turn_rad);
  const TurnGeometry geo(step, turn);
#ifdef KEYLIGHT_DP_AVX2
  // KEYLIGHT_DP_NO_AVX2 (any value) forces the scalar scan: for tests, which check that
  // both scans give the same paths, and for comparing their speed.
  const bool avx2 = __builtin_cpu_supports("avx2") && !std::getenv("KEYLIGHT_DP_NO_AVX2");
#endif

  std::vector<PairRows> pairs(T - 1);
  std::vector<int> succ_prev, succ_cur, mids;  // later node per state
  std::vector<double> value_prev, value_cur;
  DirectionIndex index;
  RowBuilder rows;
  Incoming in;
  tbb::enumerable_thread_specific<MidGrid> scratch;

  // Rows of pair p: for each `from` node of frame p, the allowed nodes of frame p+1
  // within the step bound.
  auto buildRows = [&](int p, const std::vector<int>& from) {
    auto t0 = Clock::now();
    const Frame& a = frames[p];
    const Frame& b = frames[p + 1];
    index.build(b.direction, b.allowed, step.chord(), DirectionIndex::kListCells);
    const auto& slots = index.slots();
    rows.build(
        a.direction.size(), from,
        [&](int k, std::vector<int>& out) {
          const glm::dvec3 q = a.direction[k];
          index.forEachRun(q, [&](int s0, int s1) {
            for (int s = s0; s < s1; ++s)
              if (step.holds(glm::dot(slots[s].d, q), [&] { return stepAngle(q, slots[s].d); }))
                out.push_back(slots[s].node);
          });
        },
        pairs[p].offset, succ_cur);
    stats.neighbour_seconds += since(t0);
  };

  // Pair 0: every feasible first step, valued by both frames.
  buildRows(0, frames[0].allowed);
  {
    const auto& off = pairs[0].offset;
    value_cur.resize(succ_cur.size());
    pairs[0].back.reset(new int[succ_cur.size()]);
    std::fill(pairs[0].back.get(), pairs[0].back.get() + succ_cur.size(), -2);
    const auto& v0 = *frames[0].value;
    const auto& v1 = *frames[1].value;
    for (int i : frames[0].allowed)
      for (int s = off[i]; s < off[i + 1]; ++s)
        value_cur[s] = static_cast<double>(v0[i]) + static_cast<double>(v1[succ_cur[s]]);
    stats.states += static_cast<std::int64_t>(succ_cur.size());
  }

  for (int p = 1; p + 1 < T; ++p) {
    const Frame& prev = frames[p - 1];
    const Frame& mid = frames[p];
    const Frame& next = frames[p + 1];
    succ_prev.swap(succ_cur);
    value_prev.swap(value_cur);
    auto t0 = Clock::now();
    in.build(pairs[p - 1].offset, succ_prev, pairs[p - 1].back.get(), value_prev, mid.direction.size());
    mids.clear();
    for (int k : mid.allowed)
      if (in.offset[k + 1] > in.offset[k]) mids.push_back(k);
    stats.neighbour_seconds += since(t0);
    if (mids.empty()) throwInfeasible(frames, bounds);
    buildRows(p, mids);

    t0 = Clock::now();
    PairRows& cur = pairs[p];
    value_cur.resize(succ_cur.size());
    cur.back.reset(new int[succ_cur.size()]);  // every entry is written: no zero fill
    const TurnStep turn_step{geo, turn, prev, mid, next, mids, in.offset, in.entry, cur.offset, succ_cur,
                             value_cur.data(), cur.back.get()};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mids.size(), 8), [&](const auto& r) {
      MidGrid& g = scratch.local();
#ifdef KEYLIGHT_DP_AVX2
      if (avx2) return runAvx2(turn_step, r.begin(), r.end(), g);
#endif
      runScalar(turn_step, r.begin(), r.end(), g);
    });
    stats.dp_seconds += since(t0);
    stats.states += static_cast<std::int64_t>(succ_cur.size());
  }

  auto t0 = Clock::now();
  const PairRows& last = pairs[T - 2];
  int bs = -1, bj = INT32_MAX;
  double bv = 0.0;
  // Best final step: value desc, then last node asc, then second-to-last node asc (rows
  // are taken in ascending second-to-last node, so equal (value, last node) keeps the first).
  for (int k : frames[T - 2].allowed)
    for (int s = last.offset[k]; s < last.offset[k + 1]; ++s) {
      if (last.back[s] == -1) continue;
      const double v = value_cur[s];
      const int j = succ_cur[s];
      if (bs < 0 || v > bv || (v == bv && j < bj)) {
        bs = s;
        bv = v;
        bj = j;
      }
    }
  if (bs < 0) throwInfeasible(frames, bounds);
  std::vector<int> path(T);
  path[T - 1] = bj;
  int s = bs;
  for (int p = T - 2; p >= 0; --p) {
    const auto& off = pairs[p].offset;
    path[p] = static_cast<int>(std::upper_bound(off.begin(), off.end(), s) - off.begin()) - 1;
    s = pairs[p].back[s];
  }
  stats.backtrack_seconds += since(t0);
  return path;
}

}  // namespace keylight::dp_detail
