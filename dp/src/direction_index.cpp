#include "internal.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif
#include <cstdlib>

namespace keylight::dp_detail {

void DirectionIndex::build(std::span<const glm::dvec3> direction, const std::vector<int>& nodes, double radius,
                           double cell_fraction, bool by_field) {
  radius_ = radius;
  slots_.clear();
  cell_start_.assign(2, 0);
  dims_[0] = dims_[1] = dims_[2] = 1;
  if (nodes.empty()) return;

  glm::dvec3 lo = direction[nodes[0]], hi = lo;
  for (int n : nodes) {
    lo = glm::min(lo, direction[n]);
    hi = glm::max(hi, direction[n]);
  }
  // The cell count stays linear in the node count so that tiny bounds cannot blow the
  // grid up (the cells then just hold more nodes each).
  const double limit = 4.0 * static_cast<double>(nodes.size()) + 64.0;
  double side = std::max(cell_fraction * radius, 1e-12);
  auto cells = [&](double s) {
    double c = 1.0;
    for (int a = 0; a < 3; ++a) c *= std::floor((hi[a] - lo[a]) / s) + 1.0;
    return c;
  };
  while (cells(side) > limit) side *= 1.25;
  for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int>(std::floor((hi[a] - lo[a]) / side)) + 1;
  min_ = lo;
  side_ = side;
  inv_side_ = 1.0 / side;

  const int count = dims_[0] * dims_[1] * dims_[2];
  auto cellOf = [&](const glm::dvec3& d) {
    int c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = std::min(dims_[a] - 1, std::max(0, static_cast<int>(std::floor((d[a] - min_[a]) * inv_side_))));
    return (c[2] * dims_[1] + c[1]) * dims_[0] + c[0];
  };
  std::vector<int> cell(nodes.size());
  cell_start_.assign(static_cast<std::size_t>(count) + 1, 0);
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    cell[k] = cellOf(direction[nodes[k]]);
    ++cell_start_[cell[k] + 1];
  }
  for (int c = 0; c < count; ++c) cell_start_[c + 1] += cell_start_[c];
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  slots_.resize(nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) slots_[fill[cell[k]]++] = Slot{direction[nodes[k]], 0.0, nodes[k]};
  if (!by_field) return;
  const std::size_t padded = nodes.size() + 4;
  x_.assign(padded, 0.0);
  y_.assign(padded, 0.0);
  z_.assign(padded, 0.0);
  node_.assign(padded, 0);
  for (std::size_t s = 0; s < nodes.size(); ++s) {
    x_[s] = slots_[s].d.x;
    y_[s] = slots_[s].d.y;
    z_[s] = slots_[s].d.z;
    node_[s] = slots_[s].node;
  }
}

bool useAvx2() {
#if defined(__GNUC__) && defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx2");
  return has && !std::getenv("KEYLIGHT_DP_NO_AVX2");
#else
  return false;
#endif
}

namespace {

// One run of appendWithin, scalar. Returns the new count, or -1 when some candidate was
// in the band (the caller then takes the exact path).
int appendRunScalar(const DirectionIndex& index, int s0, int s1, const glm::dvec3& q, double accept, double reject,
                    int* w) {
  const double *x = index.x(), *y = index.y(), *z = index.z();
  const int* node = index.node();
  int n = 0;
  bool unsure = false;
  for (int s = s0; s < s1; ++s) {
    const double dot = x[s] * q.x + y[s] * q.y + z[s] * q.z;
    const bool ok = dot >= accept;
    unsure |= (dot >= reject) & !ok;
    w[n] = node[s];
    n += ok;
  }
  return unsure ? -1 : n;
}

#if defined(__GNUC__) && defined(__x86_64__)
// The same four candidates at a time; the products and sums are the scalar loop's, in its
// order and without fused multiply-adds.
__attribute__((target("avx2"))) int appendRunAvx2(const DirectionIndex& index, int s0, int s1, const glm::dvec3& q,
                                                  double accept, double reject, int* w) {
  const double *x = index.x(), *y = index.y(), *z = index.z();
  const int* node = index.node();
  const __m256d qx = _mm256_set1_pd(q.x), qy = _mm256_set1_pd(q.y), qz = _mm256_set1_pd(q.z);
  const __m256d acc = _mm256_set1_pd(accept), rej = _mm256_set1_pd(reject);
  int n = 0, unsure = 0;
  for (int s = s0; s < s1; s += 4) {
    const __m256d dot = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(x + s), qx), _mm256_mul_pd(_mm256_loadu_pd(y + s), qy)),
        _mm256_mul_pd(_mm256_loadu_pd(z + s), qz));
    const int valid = s1 - s >= 4 ? 0xF : (1 << (s1 - s)) - 1;
    const int ok = _mm256_movemask_pd(_mm256_cmp_pd(dot, acc, _CMP_GE_OQ)) & valid;
    unsure |= _mm256_movemask_pd(_mm256_cmp_pd(dot, rej, _CMP_GE_OQ)) & valid & ~ok;
    for (int l = 0; l < 4; ++l) {
      w[n] = node[s + l];
      n += ok >> l & 1;
    }
  }
  return unsure ? -1 : n;
}
#endif

}  // namespace

void appendWithin(const DirectionIndex& index, const AngleBound& bound, const glm::dvec3& q, bool avx2,
                  std::vector<int>& out) {
  const auto& slots = index.slots();
  const double accept = bound.accept(), reject = bound.reject();
  index.forEachRun(q, [&](int s0, int s1) {
    const std::size_t before = out.size();
    out.resize(before + static_cast<std::size_t>(s1 - s0) + 4);  // the vector loop writes up to 3 past
    int* w = out.data() + before;
#if defined(__GNUC__) && defined(__x86_64__)
    int n = avx2 ? appendRunAvx2(index, s0, s1, q, accept, reject, w)
                 : appendRunScalar(index, s0, s1, q, accept, reject, w);
#else
    int n = appendRunScalar(index, s0, s1, q, accept, reject, w);
#endif
    if (n < 0) [[unlikely]] {
      n = 0;
      for (int s = s0; s < s1; ++s)
        if (bound.holds(glm::dot(slots[s].d, q), [&] { return stepAngle(slots[s].d, q); })) w[n++] = slots[s].node;
    }
    out.resize(before + static_cast<std::size_t>(n));
  });
  (void)avx2;
}

void DirectionIndex::sortCellsByValue() {
  // In parallel over blocks of cells: the C1 solver calls this once per frame, between
  // two parallel loops, and serially it would take a tenth of the solve.
  const int cells = static_cast<int>(cell_start_.size()) - 1;
  tbb::parallel_for(tbb::blocked_range<int>(0, cells, 256), [&](const tbb::blocked_range<int>& r) {
    for (int c = r.begin(); c < r.end(); ++c)
      for (int x = cell_start_[c] + 1; x < cell_start_[c + 1]; ++x) {
        // Insertion sort: cells hold a few slots, and it is stable, so equal values keep
        // the ascending node order of the build.
        const Slot moving = slots_[x];
        int y = x;
        for (; y > cell_start_[c] && slots_[y - 1].value < moving.value; --y) slots_[y] = slots_[y - 1];
        slots_[y] = moving;
      }
  });
}

}  // namespace keylight::dp_detail
