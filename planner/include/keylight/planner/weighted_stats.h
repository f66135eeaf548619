#pragma once
// Weighted statistics for the planner's correlation terms: C_shadow and C_aerial (paper
// Eqs. 8-10), S_fill and S_detail (sections 4.2, 4.3) are weighted Pearson coefficients.
//
// Shared rules (docs/objectives.md, "Degenerate correlations": every weighted Pearson is
// defined for degenerate input): x, y and w have equal sizes (else std::invalid_argument);
// weights are finite and >= 0 (else std::invalid_argument); a point with weight 0 is
// ignored completely, its x and y included; the values of points with positive weight
// must be finite (else std::invalid_argument). Empty input, or weights that sum to 0,
// give 0. No function here returns NaN. Sums are taken in double with the weights
// rescaled by their maximum, so large weights or values do not overflow.

#include <span>

namespace keylight {

// sum w x / sum w.
double weightedMean(std::span<const double> x, std::span<const double> w);
double weightedMean(std::span<const float> x, std::span<const float> w);

// Population variance with normalised weights: sum w (x - mean)^2 / sum w.
double weightedVariance(std::span<const double> x, std::span<const double> w);
double weightedVariance(std::span<const float> x, std::span<const float> w);

// Weighted Pearson correlation in [-1, 1], by the two-pass formula (weighted means
// first, then centred sums), which stays accurate when the values share a large offset.
// 0 when the weighted variance of x or of y is 0 (to within rounding of the values).
double weightedPearson(std::span<const double> x, std::span<const double> y, std::span<const double> w);
double weightedPearson(std::span<const float> x, std::span<const float> y, std::span<const float> w);

// Kish's effective sample size (sum w)^2 / sum w^2: the number of equally weighted points
// that would give the same variance of the mean. 0 for empty input or all-zero weights.
double effectiveSampleSize(std::span<const double> w);
double effectiveSampleSize(std::span<const float> w);

// Lower one-sided confidence bound of |r| from Fisher's z transform,
// tanh(atanh(|r|) - z / sqrt(n_eff - 3)), clamped at 0; z = 1.645 is the 95 % one-sided
// normal quantile. Guards C_shadow against correlations of a handful of shadow pairs
// (docs/objectives.md, reading 4 (perceived shadow pairs), with n_eff from
// effectiveSampleSize). 0 when
// n_eff <= 3 (the z transform's standard error 1/sqrt(n - 3) is undefined) or r is NaN;
// |r| > 1 counts as 1. Throws std::invalid_argument for a negative or NaN z.
// The one-sided 95 % bound (z = 1.645) is the objective's (shadowTermOfPairs).
inline constexpr double kFisherBoundZ = 1.645;
double fisherLowerBound(double r, double n_eff, double z = kFisherBoundZ);

}  // namespace keylight
