#include "internal.h"


namespace keylight::dp_detail {

void DirectionIndex::build(std::span<const glm::dvec3> direction, const std::vector<int>& nodes,
                           double radius, double cell_fraction) {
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
}

void DirectionIndex::sortCellsByValue() {
  for (std::size_t c = 0; c + 1 < cell_start_.size(); ++c)
    for (int x = cell_start_[c] + 1; x < cell_start_[c + 1]; ++x) {
      // Insertion sort: cells hold a few slots, and it is stable, so equal values keep
      // the ascending node order of the build.
      const Slot moving = slots_[x];
      int y = x;
      for (; y > cell_start_[c] && slots_[y - 1].value < moving.value; --y) slots_[y] = slots_[y - 1];
      slots_[y] = moving;
    }
}

}  // namespace keylight::dp_detail
