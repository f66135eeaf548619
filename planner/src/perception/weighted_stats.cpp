#include <keylight/planner/objective_math.h>
#include <keylight/planner/weighted_stats.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

template <typename T>
void checkSizes(std::span<const T> a, std::span<const T> w, const char* what) {
  if (a.size() != w.size())
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(a.size()) + " values but " +
                                std::to_string(w.size()) + " weights");
}

// Largest weight, after checking every weight is finite and >= 0. 0 when all are 0.
template <typename T>
double maxWeight(std::span<const T> w, const char* what) {
  double largest = 0.0;
  for (const T wi : w) {
    const double v = static_cast<double>(wi);
    if (!std::isfinite(v) || v < 0.0)
      throw std::invalid_argument(std::string(what) + ": weights must be finite and >= 0");
    largest = std::max(largest, v);
  }
  return largest;
}

template <typename T>
void checkValue(T value, const char* what) {
  if (!std::isfinite(static_cast<double>(value)))
    throw std::invalid_argument(std::string(what) + ": non-finite value with a positive weight");
}

// Weighted mean with weights divided by `scale` (their maximum), so each w x is finite.
// Returns false when no weight is positive. Points with weight 0 are skipped entirely, so
// appending them changes nothing, bit for bit.
template <typename T>
bool meanOf(std::span<const T> x, std::span<const T> w, double scale, double& mean, double& max_abs, const char* what) {
  double sw = 0.0, swx = 0.0;
  max_abs = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] == T(0)) continue;
    checkValue(x[i], what);
    const double wi = static_cast<double>(w[i]) / scale;
    const double xi = static_cast<double>(x[i]);
    sw += wi;
    swx += wi * xi;
    max_abs = std::max(max_abs, std::abs(xi));
  }
  if (!(sw > 0.0)) return false;
  if (!std::isfinite(swx)) {
    // Only values near the largest double overflow the sum; sum them pre-divided by the
    // largest |x| instead (slower, and rare).
    swx = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (w[i] != T(0)) swx += static_cast<double>(w[i]) / scale * (static_cast<double>(x[i]) / max_abs);
    mean = std::clamp(swx / sw, -1.0, 1.0) * max_abs;
    return true;
  }
  mean = swx / sw;
  return true;
}

template <typename T>
double meanImpl(std::span<const T> x, std::span<const T> w) {
  checkSizes(x, w, "weightedMean");
  const double scale = maxWeight(w, "weightedMean");
  if (scale == 0.0) return 0.0;
  double mean = 0.0, max_abs = 0.0;
  return meanOf(x, w, scale, mean, max_abs, "weightedMean") ? mean : 0.0;
}

template <typename T>
double varianceImpl(std::span<const T> x, std::span<const T> w) {
  checkSizes(x, w, "weightedVariance");
  const double scale = maxWeight(w, "weightedVariance");
  if (scale == 0.0) return 0.0;
  double mean = 0.0, max_abs = 0.0;
  if (!meanOf(x, w, scale, mean, max_abs, "weightedVariance")) return 0.0;
  double sw = 0.0, sxx = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] == T(0)) continue;
    const double wi = static_cast<double>(w[i]) / scale;
    const double dx = static_cast<double>(x[i]) - mean;
    sw += wi;
    sxx += wi * dx * dx;
  }
  const double variance = sxx / sw;
  return std::isfinite(variance) ? variance : std::numeric_limits<double>::max();
}

template <typename T>
double pearsonImpl(std::span<const T> x, std::span<const T> y, std::span<const T> w) {
  checkSizes(x, w, "weightedPearson");
  checkSizes(y, w, "weightedPearson");
  const double scale = maxWeight(w, "weightedPearson");
  if (scale == 0.0) return 0.0;

  // Pass 1: weighted means.
  double mx = 0.0, my = 0.0, max_x = 0.0, max_y = 0.0;
  if (!meanOf(x, w, scale, mx, max_x, "weightedPearson")) return 0.0;
  meanOf(y, w, scale, my, max_y, "weightedPearson");

  // Pass 2: the largest deviations, to tell variance from rounding noise and to scale
  // the centred sums into range.
  double dx_max = 0.0, dy_max = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] == T(0)) continue;
    dx_max = std::max(dx_max, std::abs(static_cast<double>(x[i]) - mx));
    dy_max = std::max(dy_max, std::abs(static_cast<double>(y[i]) - my));
  }
  if (objective_math::kl_pearson_spread_too_small(dx_max, max_x) ||
      objective_math::kl_pearson_spread_too_small(dy_max, max_y))
    return 0.0;

  // Pass 3: centred sums of deviations scaled to [-1, 1]; r is invariant to that scaling.
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] == T(0)) continue;
    const double wi = static_cast<double>(w[i]) / scale;
    const double dx = (static_cast<double>(x[i]) - mx) / dx_max;
    const double dy = (static_cast<double>(y[i]) - my) / dy_max;
    sxx += wi * dx * dx;
    syy += wi * dy * dy;
    sxy += wi * dx * dy;
  }
  // A weight underflowing to 0 after rescaling can leave a sum empty.
  return objective_math::kl_pearson_of_sums(sxx, syy, sxy);
}

template <typename T>
double effectiveSampleSizeImpl(std::span<const T> w) {
  const double scale = maxWeight(w, "effectiveSampleSize");
  if (scale == 0.0) return 0.0;
  // Invariant to the scale of w, so compute with w / max(w) <= 1: no overflow.
  double sw = 0.0, sww = 0.0;
  for (const T wi : w) {
    const double v = static_cast<double>(wi) / scale;
    sw += v;
    sww += v * v;
  }
  return sww > 0.0 ? sw * sw / sww : 0.0;
}

}  // namespace

double weightedMean(std::span<const double> x, std::span<const double> w) { return meanImpl(x, w); }
double weightedMean(std::span<const float> x, std::span<const float> w) { return meanImpl(x, w); }

double weightedVariance(std::span<const double> x, std::span<const double> w) { return varianceImpl(x, w); }
double weightedVariance(std::span<const float> x, std::span<const float> w) { return varianceImpl(x, w); }

double weightedPearson(std::span<const double> x, std::span<const double> y, std::span<const double> w) {
  return pearsonImpl(x, y, w);
}
double weightedPearson(std::span<const float> x, std::span<const float> y, std::span<const float> w) {
  return pearsonImpl(x, y, w);
}

double effectiveSampleSize(std::span<const double> w) { return effectiveSampleSizeImpl(w); }
double effectiveSampleSize(std::span<const float> w) { return effectiveSampleSizeImpl(w); }

double fisherLowerBound(double r, double n_eff, double z) {
  if (std::isnan(z) || z < 0.0) throw std::invalid_argument("fisherLowerBound: z must be >= 0");
  // docs/objectives.md, reading 4 (perceived shadow pairs): C_shadow uses the lower
  // confidence bound of the weighted correlation, so a few shadow pairs that happen to
  // line up cannot outscore many pairs with a slightly lower r. The standard error of atanh(r) is 1/sqrt(n - 3).
  return objective_math::kl_fisher_lower_bound(r, n_eff, z);
}

}  // namespace keylight
