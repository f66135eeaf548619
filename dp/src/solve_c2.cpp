#include "internal.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif
#include <cstdint>
#include <new>
#include <stdexcept>
#ifdef __linux__
#include <sys/mman.h>
#endif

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
  std::vector<int> offset;  // earlier frame node count + 1
  int* back = nullptr;      // state of pair p-1 it follows; -1: no feasible predecessor, -2: a start
};

// Storage for the back pointers of all pairs (a quarter of a gigabyte on the benchmark),
// in 64 MiB chunks. On Linux the chunks ask for transparent huge pages: first touches of
// fresh 4 KiB pages were a tenth of the C2 time on the 2-core VM. Entries are not
// initialised (the solver writes each once).
class BackArena {
 public:
  BackArena() = default;
  BackArena(const BackArena&) = delete;
  BackArena& operator=(const BackArena&) = delete;
  ~BackArena() {
    for (void* c : chunks_) std::free(c);
  }
  int* take(std::size_t n) {
    if (used_ + n > capacity_) {
      constexpr std::size_t kAlign = std::size_t{1} << 21, kChunk = std::size_t{64} << 20;
      const std::size_t bytes = (std::max(kChunk, n * sizeof(int)) + kAlign - 1) / kAlign * kAlign;
      void* chunk = std::aligned_alloc(kAlign, bytes);
      if (!chunk) throw std::bad_alloc();
#ifdef __linux__
      madvise(chunk, bytes, MADV_HUGEPAGE);  // a hint: failure only costs speed
#endif
      chunks_.push_back(chunk);
      base_ = static_cast<int*>(chunk);
      capacity_ = bytes / sizeof(int);
      used_ = 0;
    }
    int* out = base_ + used_;
    used_ += n;
    return out;
  }

 private:
  std::vector<void*> chunks_;
  int* base_ = nullptr;
  std::size_t used_ = 0, capacity_ = 0;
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
  std::vector<int> start;  // cells + 2: see the counting sort
  std::vector<int> cell_of;
  void resize(int n) {
    for (auto* v : {&x, &y, &z, &value}) v->resize(static_cast<std::size_t>(n) + 4);
    node.resize(static_cast<std::size_t>(n) + 4);
    state.resize(static_cast<std::size_t>(n) + 4);
  }
};

// The best entry of grid entries [e0, e1) for one query, into an empty `best`: the
// highest value among entries whose direction passes the turn test against q (dot >=
// accept; exact when in the band below), lowest node on ties. Both scans are free of
// data-dependent branches: which entries pass is unpredictable, and a mispredicted branch
// costs more than the test. They return false when an entry fell in the band or tied the
// best value so far (both rare); the caller then redoes the query exactly. Either scan
// gives the same answer.
struct RunBest {
  double value = -std::numeric_limits<double>::infinity();
  int node = INT32_MAX;
  int entry = -1;
};

inline bool scanScalar(const MidGrid& g, int e0, int e1, const glm::dvec3& q, double accept, double reject,
                       RunBest& best) {
  double bv = best.value;
  int be = best.entry;
  bool unsure = false;
  for (int e = e0; e < e1; ++e) {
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
  static bool scan(const MidGrid& g, int e0, int e1, const glm::dvec3& q, double accept, double reject, RunBest& best) {
    return scanScalar(g, e0, e1, q, accept, reject, best);
  }
};

#if defined(__GNUC__) && defined(__x86_64__)
#define KEYLIGHT_DP_AVX2 1
// Four entries at a time (AVX2, chosen at run time: the build targets baseline x86-64).
// Products and sums are the scalar scan's, in the same order and without fused
// multiply-adds, so both see the same dot products.
__attribute__((target("avx2"))) inline bool scanAvx2(const MidGrid& g, int e0, int e1, const glm::dvec3& q,
                                                     double accept, double reject, RunBest& best) {
  const __m256d qx = _mm256_set1_pd(q.x), qy = _mm256_set1_pd(q.y), qz = _mm256_set1_pd(q.z);
  const __m256d acc = _mm256_set1_pd(accept), rej = _mm256_set1_pd(reject);
  const __m256d ninf = _mm256_set1_pd(-kInf), four = _mm256_set1_pd(4.0);
  __m256d bv = ninf, bi = _mm256_set1_pd(-1.0), unsure = _mm256_setzero_pd();
  const __m256d end = _mm256_set1_pd(e1);
  __m256d idx = _mm256_add_pd(_mm256_set1_pd(e0), _mm256_set_pd(3.0, 2.0, 1.0, 0.0));
  for (int e = e0; e < e1; e += 4, idx = _mm256_add_pd(idx, four)) {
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
  if (_mm256_movemask_pd(unsure)) return false;
  // The best lane: the maximum across lanes, then (if two lanes hold it) the lower node.
  __m256d m = _mm256_max_pd(bv, _mm256_permute2f128_pd(bv, bv, 1));
  m = _mm256_max_pd(m, _mm256_permute_pd(m, 0b0101));
  const double top = _mm256_cvtsd_f64(m);
  if (top == -kInf) return true;  // nothing feasible
  const int lanes = _mm256_movemask_pd(_mm256_cmp_pd(bv, m, _CMP_EQ_OQ));
  alignas(32) double li[4];
  _mm256_store_pd(li, bi);
  if ((lanes & (lanes - 1)) == 0) {  // one lane holds the maximum: the usual case
    const int e = static_cast<int>(li[__builtin_ctz(lanes)]);
    best = {top, g.node[e], e};
    return true;
  }
  for (int l = 0; l < 4; ++l) {
    if (!(lanes >> l & 1)) continue;
    const int e = static_cast<int>(li[l]);
    if (better(top, g.node[e], best.value, best.node)) best = {top, g.node[e], e};
  }
  return true;
}
struct Avx2Scan {
  __attribute__((target("avx2"))) static bool scan(const MidGrid& g, int e0, int e1, const glm::dvec3& q, double accept,
                                                   double reject, RunBest& best) {
    return scanAvx2(g, e0, e1, q, accept, reject, best);
  }
};
#endif

// The tangent-plane geometry shared by all middle nodes. Orthographic projection never
// lengthens a 3D distance, so predecessors passing the turn test project within
// turn_chord of q's projection, and every feasible predecessor within `extent` of 0.
// The grid has dim x dim cells over [-extent, extent]^2, stored row after row.
//
// A query scans one contiguous run of cells: from the first cell its disc can reach in
// the lowest row it reaches to the last in the highest, whole rows in between. That
// scans about twice the entries of the cells the disc touches, but as one loop: with a
// run per row, the exits of loops of 0, 1 or 2 vector steps were mispredicted often
// enough to cost more (measured, 2-core VM: 10% slower).
struct TurnGeometry {
  double turn_chord, extent, side, inv;
  int dim, cells;
  int reach;              // rows (and columns) of cells a disc centred in a cell can reach
  double accept, reject;  // of the turn test on dot products

  TurnGeometry(const AngleBound& step, const AngleBound& turn)
      : turn_chord(turn.chord()), extent(step.chord()), accept(turn.accept()), reject(turn.reject()) {
    // Cells of half the query radius (measured best, against a third and a whole one).
    side = std::max({0.5 * turn_chord, 2.0 * extent / 64.0, 1e-12});
    dim = std::max(1, std::min(64, static_cast<int>(std::ceil(2.0 * extent / side))));
    inv = 1.0 / side;
    cells = dim * dim;
    // A disc of radius r centred in [0, side) reaches [-r, side + r): cells -ceil(r/side)
    // to ceil(r/side). A whole number of cells is enough even when r/side is one:
    // turn_chord is padded beyond the rounding of the projections, so the discs are
    // strictly inside.
    reach = static_cast<int>(std::ceil(turn_chord / side));
  }
  int coord(double u) const { return std::min(dim - 1, std::max(0, floorToInt((u + extent) * inv))); }
  int cellOf(double u, double v) const { return coord(v) * dim + coord(u); }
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
    g.start.resize(geo.cells + 2);
    for (std::size_t m = m0; m < m1; ++m) {
      const int k = mids[m];
      const glm::dvec3 dk = mid.direction[k];
      glm::dvec3 e1, e2;
      tangentBasis(dk, e1, e2);
      // Bin k's incoming states by their projection: a counting sort that places entries
      // from the back, so that the cell starts need no second pass. Afterwards start[c]
      // is the first entry of cell c and start[c + 1] its end.
      const int in0 = in_offset[k], n_in = in_offset[k + 1] - in0;
      const InEntry* src = &in_entry[in0];
      std::fill(g.start.begin(), g.start.end(), 0);
      g.cell_of.resize(n_in);
      g.resize(n_in);
      int* count = g.start.data() + 1;  // count[c] ends as cell c's end
      for (int e = 0; e < n_in; ++e) {
        const glm::dvec3& d = prev.direction[src[e].node];
        const int c = geo.cellOf(glm::dot(d, e1), glm::dot(d, e2));
        g.cell_of[e] = c;
        ++count[c];
      }
      for (int c = 1; c < geo.cells; ++c) count[c] += count[c - 1];
      for (int e = n_in - 1; e >= 0; --e) {
        const int at = --count[g.cell_of[e]];
        const glm::dvec3& d = prev.direction[src[e].node];
        g.x[at] = d.x;
        g.y[at] = d.y;
        g.z[at] = d.z;
        g.value[at] = src[e].value;
        g.node[at] = src[e].node;
        g.state[at] = src[e].state;
      }
      count[geo.cells] = n_in;
      const int* start = count;
      const int dim = geo.dim;

      for (int s = offset[k]; s < offset[k + 1]; ++s) {
        const int j = succ[s];
        const glm::dvec3 dj = next.direction[j];
        const glm::dvec3 q = 2.0 * glm::dot(dj, dk) * dk - dj;
        // q's projection is minus dj's (the half turn about dk).
        const int qcx = geo.coord(-glm::dot(dj, e1)), qcy = geo.coord(-glm::dot(dj, e2));
        // The run of cells that discs centred anywhere in q's cell can reach.
        const int r0 = std::max(0, qcy - geo.reach), r1 = std::min(dim - 1, qcy + geo.reach);
        const int a0 = std::max(0, qcx - geo.reach), a1 = std::min(dim - 1, qcx + geo.reach);
        const int first = start[r0 * dim + a0], last = start[r1 * dim + a1 + 1];
        RunBest best;
        if (!Scan::scan(g, first, last, q, geo.accept, geo.reject, best)) [[unlikely]] {
          // Some entry is within rounding of the bound, or ties: the exact, branchy test.
          best = RunBest{};
          for (int e = first; e < last; ++e) {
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

void runScalar(const TurnStep& step, std::size_t m0, std::size_t m1, MidGrid& g) { step.run<ScalarScan>(m0, m1, g); }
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
  [[maybe_unused]] const bool avx2 = useAvx2();

  BackArena arena;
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
    index.build(b.direction, b.allowed, step.chord(), DirectionIndex::kListCells, true);
    rows.build(
        a.direction.size(), from,
        [&](int k, std::vector<int>& out) { appendWithin(index, step, a.direction[k], avx2, out); }, pairs[p].offset,
        succ_cur);
    stats.neighbour_seconds += since(t0);
  };

  // Pair 0: every feasible first step, valued by both frames.
  buildRows(0, frames[0].allowed);
  {
    const auto& off = pairs[0].offset;
    value_cur.resize(succ_cur.size());
    pairs[0].back = arena.take(succ_cur.size());
    std::fill(pairs[0].back, pairs[0].back + succ_cur.size(), -2);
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
    in.build(pairs[p - 1].offset, succ_prev, pairs[p - 1].back, value_prev, mid.direction.size());
    mids.clear();
    for (int k : mid.allowed)
      if (in.offset[k + 1] > in.offset[k]) mids.push_back(k);
    stats.neighbour_seconds += since(t0);
    if (mids.empty()) throwInfeasible(frames, bounds);
    buildRows(p, mids);

    t0 = Clock::now();
    PairRows& cur = pairs[p];
    value_cur.resize(succ_cur.size());
    cur.back = arena.take(succ_cur.size());
    const TurnStep turn_step{
        geo, turn, prev, mid, next, mids, in.offset, in.entry, cur.offset, succ_cur, value_cur.data(), cur.back};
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
