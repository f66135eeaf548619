#include "internal.h"

#include <tbb/parallel_for.h>

#include <bit>
#include <cstdint>
#include <exception>
#include <stdexcept>
#include <string>

namespace keylight::dp_detail {

namespace {
std::string at(int frame) { return "path problem frame " + std::to_string(frame) + ": "; }
}  // namespace

Frame checkedFrame(const PathSlice& slice, int frame) {
  if (slice.value.size() != slice.direction.size())
    throw std::invalid_argument(at(frame) + std::to_string(slice.value.size()) + " values but " +
                                std::to_string(slice.direction.size()) + " directions");
  if (slice.value.size() > static_cast<std::size_t>(INT32_MAX))
    throw std::invalid_argument(at(frame) + "too many nodes");
  Frame f;
  f.value = &slice.value;
  f.direction = slice.direction;
  f.allowed.reserve(slice.direction.size());
  bool unit = true;
  for (std::size_t n = 0; n < slice.direction.size(); ++n) {
    const glm::dvec3 d = slice.direction[n];
    const double len2 = glm::dot(d, d);
    // Loose on purpose: normalising below makes the tests exact for any input; the
    // check only catches directions that were never meant to be unit (lon/lat, points).
    if (!std::isfinite(len2) || std::abs(len2 - 1.0) > 2e-6)
      throw std::invalid_argument(at(frame) + "direction " + std::to_string(n) + " is not a unit vector");
    unit = unit && std::abs(len2 - 1.0) <= 4e-15;
    const float v = slice.value[n];
    if (std::isinf(v)) throw std::invalid_argument(at(frame) + "value " + std::to_string(n) + " is infinite");
    if (!std::isnan(v)) f.allowed.push_back(static_cast<int>(n));
  }
  if (!unit) {
    f.normalised.resize(slice.direction.size());
    for (std::size_t n = 0; n < slice.direction.size(); ++n)
      f.normalised[n] = slice.direction[n] / glm::length(slice.direction[n]);
    f.direction = f.normalised;
  }
  return f;
}

std::vector<Frame> checkedFrames(const PathProblem& problem) {
  const std::size_t T = problem.slices.size();
  std::vector<Frame> frames(T);
  std::vector<std::exception_ptr> error(T);
  tbb::parallel_for(std::size_t{0}, T, [&](std::size_t t) {
    try {
      frames[t] = checkedFrame(problem.slices[t], static_cast<int>(t));
    } catch (...) {
      error[t] = std::current_exception();
    }
  });
  // The first bad frame, whichever thread met it first.
  for (const auto& e : error)
    if (e) std::rethrow_exception(e);
  return frames;
}

void keepOnePerDirection(Frame& f) {
  if (f.allowed.size() < 2) return;
  std::size_t size = 1;
  while (size < 2 * f.allowed.size()) size *= 2;
  std::vector<int> table(size, -1);
  auto bits = [](double x) { return std::bit_cast<std::uint64_t>(x + 0.0); };  // -0 hashes as +0
  const auto& value = *f.value;
  std::vector<char> keep(f.direction.size(), 0);
  for (int n : f.allowed) {
    const glm::dvec3& d = f.direction[n];
    std::uint64_t h =
        bits(d.x) * 0x9E3779B97F4A7C15ull ^ bits(d.y) * 0xC2B2AE3D27D4EB4Full ^ bits(d.z) * 0x165667B19E3779F9ull;
    h ^= h >> 29;
    for (std::size_t slot = h & (size - 1);; slot = (slot + 1) & (size - 1)) {
      int& rep = table[slot];
      if (rep < 0) {
        rep = n;
        keep[n] = 1;
        break;
      }
      if (f.direction[rep] == d) {
        // Allowed nodes come in ascending order: a twin replaces the kept node only when
        // strictly better, so ties keep the lowest index.
        if (value[n] > value[rep]) {
          keep[rep] = 0;
          keep[n] = 1;
          rep = n;
        }
        break;
      }
    }
  }
  std::erase_if(f.allowed, [&](int n) { return !keep[n]; });
}

void checkBound(double bound, const char* name) {
  if (!(bound >= 0.0)) throw std::invalid_argument(std::string("path bounds: ") + name + " must be >= 0");
}

}  // namespace keylight::dp_detail
