// Weighted mean, variance, Pearson correlation, effective sample size and the Fisher-z
// lower bound (paper Eqs. 8-10; docs/objectives.md, "Degenerate correlations" and
// reading 4 (perceived shadow pairs)).

#include <keylight/planner/weighted_stats.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace keylight {
namespace {

using Vec = std::vector<double>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Sample {
  Vec x, y, w;
};

// Correlated noisy data with arbitrary positive weights.
Sample randomSample(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> weight(0.05, 3.0);
  Sample s;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = normal(rng);
    s.x.push_back(x);
    s.y.push_back(0.6 * x + 0.8 * normal(rng));
    s.w.push_back(weight(rng));
  }
  return s;
}

// Textbook unweighted Pearson, written independently of the library.
double plainPearson(const Vec& x, const Vec& y) {
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i] / n;
    my += y[i] / n;
  }
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  return sxy / std::sqrt(sxx * syy);
}

TEST(WeightedPearson, ExactLinearRelationsGivePlusAndMinusOne) {
  const Sample s = randomSample(50, 1);
  Vec up, down;
  for (double x : s.x) {
    up.push_back(3.0 * x - 2.0);
    down.push_back(-0.5 * x + 7.0);
  }
  EXPECT_NEAR(weightedPearson(s.x, up, s.w), 1.0, 1e-12);
  EXPECT_NEAR(weightedPearson(s.x, down, s.w), -1.0, 1e-12);
  EXPECT_NEAR(weightedPearson(down, up, s.w), -1.0, 1e-12);
}

TEST(WeightedPearson, EqualWeightsGiveThePlainPearson) {
  const Sample s = randomSample(200, 2);
  const double plain = plainPearson(s.x, s.y);
  EXPECT_GT(plain, 0.4);  // the data really are correlated, not 0 or 1
  EXPECT_LT(plain, 0.9);
  EXPECT_NEAR(weightedPearson(s.x, s.y, Vec(s.x.size(), 1.0)), plain, 1e-12);
  EXPECT_NEAR(weightedPearson(s.x, s.y, Vec(s.x.size(), 0.37)), plain, 1e-12);
  // Unequal weights give a different answer on the same data.
  EXPECT_GT(std::abs(weightedPearson(s.x, s.y, s.w) - plain), 1e-4);
}

TEST(WeightedPearson, IntegerWeightsEqualRepeatedPoints) {
  const Vec x{1, 2, 3, 4, 5}, y{2, 1, 4, 3, 6}, w{1, 3, 1, 2, 1};
  Vec rx, ry;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (int k = 0; k < static_cast<int>(w[i]); ++k) {
      rx.push_back(x[i]);
      ry.push_back(y[i]);
    }
  EXPECT_NEAR(weightedPearson(x, y, w), plainPearson(rx, ry), 1e-12);
}

TEST(WeightedPearson, InvariantToScalingTheWeights) {
  const Sample s = randomSample(100, 3);
  const double r = weightedPearson(s.x, s.y, s.w);
  for (double scale : {1e-6, 0.5, 1000.0, 1e200}) {
    Vec w = s.w;
    for (double& v : w) v *= scale;
    EXPECT_NEAR(weightedPearson(s.x, s.y, w), r, 1e-12) << scale;
  }
}

TEST(WeightedPearson, ZeroWeightPointsAreIgnored) {
  const Sample s = randomSample(60, 4);
  const double r = weightedPearson(s.x, s.y, s.w);
  Sample t = s;
  // Wild values, even NaN, carry no weight and must change nothing.
  for (double v : {1e6, -3e5, kNaN, 42.0}) {
    t.x.push_back(v);
    t.y.push_back(-v);
    t.w.push_back(0.0);
  }
  t.x.insert(t.x.begin(), 1e9);
  t.y.insert(t.y.begin(), 1e9);
  t.w.insert(t.w.begin(), 0.0);
  EXPECT_EQ(weightedPearson(t.x, t.y, t.w), r);
  EXPECT_EQ(weightedMean(t.x, t.w), weightedMean(s.x, s.w));
  EXPECT_EQ(weightedVariance(t.x, t.w), weightedVariance(s.x, s.w));
  EXPECT_EQ(effectiveSampleSize(t.w), effectiveSampleSize(s.w));
}

TEST(WeightedPearson, DegenerateInputGivesZero) {
  EXPECT_EQ(weightedPearson(Vec{}, Vec{}, Vec{}), 0.0);
  EXPECT_EQ(weightedPearson(Vec{1, 2, 3}, Vec{3, 1, 2}, Vec{0, 0, 0}), 0.0);
  EXPECT_EQ(weightedPearson(Vec{5}, Vec{2}, Vec{1}), 0.0);  // one point
  EXPECT_EQ(weightedPearson(Vec{2, 2, 2, 2}, Vec{1, 2, 3, 4}, Vec{1, 2, 3, 4}), 0.0);
  EXPECT_EQ(weightedPearson(Vec{1, 2, 3, 4}, Vec{7, 7, 7, 7}, Vec{1, 2, 3, 4}), 0.0);
  // 0.1 is not representable: the computed mean is off by an ulp, which must still
  // count as zero variance, not as a correlation of rounding residues.
  EXPECT_EQ(weightedPearson(Vec{0.1, 0.1, 0.1}, Vec{1, 5, 2}, Vec{0.3, 0.7, 0.11}), 0.0);
  EXPECT_EQ(weightedPearson(Vec{1e9 + 0.1, 1e9 + 0.1}, Vec{1, 5}, Vec{0.3, 0.7}), 0.0);
  // Only one point with weight: zero variance too.
  EXPECT_EQ(weightedPearson(Vec{1, 2, 3}, Vec{3, 1, 2}, Vec{0, 2, 0}), 0.0);
}

TEST(WeightedPearson, RejectsInvalidInput) {
  EXPECT_THROW(weightedPearson(Vec{1, 2}, Vec{1, 2, 3}, Vec{1, 1}), std::invalid_argument);
  EXPECT_THROW(weightedPearson(Vec{1, 2}, Vec{1, 2}, Vec{1}), std::invalid_argument);
  EXPECT_THROW(weightedPearson(Vec{1, 2, 3}, Vec{1, 2, 3}, Vec{1, -1, 1}), std::invalid_argument);
  EXPECT_THROW(weightedPearson(Vec{1, 2, 3}, Vec{1, 2, 3}, Vec{1, kNaN, 1}), std::invalid_argument);
  EXPECT_THROW(weightedPearson(Vec{1, kNaN, 3}, Vec{1, 2, 3}, Vec{1, 1, 1}), std::invalid_argument);
  EXPECT_THROW(weightedMean(Vec{1, 2}, Vec{1}), std::invalid_argument);
  EXPECT_THROW(weightedVariance(Vec{1, 2}, Vec{1, -2}), std::invalid_argument);
  EXPECT_THROW(effectiveSampleSize(Vec{1, -2}), std::invalid_argument);
}

TEST(WeightedPearson, StableForLargeOffsetsAndLargeValues) {
  // A one-pass formula (sum xy - n mx my) loses all digits here; the two-pass one must not.
  Vec x, y, w;
  for (int i = 0; i < 100; ++i) {
    x.push_back(1e9 + i);
    y.push_back(-1e9 + 2.0 * i);
    w.push_back(1.0 + (i % 7));
  }
  EXPECT_NEAR(weightedPearson(x, y, w), 1.0, 1e-9);
  // Values near the top of the double range: finite, still exact.
  Vec big_x, big_y;
  for (int i = 0; i < 10; ++i) {
    big_x.push_back(1e300 * i);
    big_y.push_back(-1e307 * i);
  }
  const double r = weightedPearson(big_x, big_y, Vec(10, 1.0));
  EXPECT_TRUE(std::isfinite(r));
  EXPECT_NEAR(r, -1.0, 1e-12);
  const Sample s = randomSample(30, 8);
  const double r_sum = weightedPearson(s.x, s.y, s.w);
  EXPECT_GE(r_sum, -1.0);
  EXPECT_LE(r_sum, 1.0);
}

TEST(WeightedPearson, FloatOverloadMatchesDouble) {
  const Sample s = randomSample(80, 5);
  std::vector<float> fx(s.x.begin(), s.x.end()), fy(s.y.begin(), s.y.end()), fw(s.w.begin(), s.w.end());
  const Vec dx(fx.begin(), fx.end()), dy(fy.begin(), fy.end()), dw(fw.begin(), fw.end());
  EXPECT_EQ(weightedPearson(fx, fy, fw), weightedPearson(dx, dy, dw));
  EXPECT_EQ(weightedMean(fx, fw), weightedMean(dx, dw));
  EXPECT_EQ(weightedVariance(fx, fw), weightedVariance(dx, dw));
  EXPECT_EQ(effectiveSampleSize(fw), effectiveSampleSize(dw));
  EXPECT_EQ(weightedPearson(std::vector<float>{}, std::vector<float>{}, std::vector<float>{}), 0.0);
}

TEST(WeightedMoments, MeanAndPopulationVariance) {
  const Vec x{1, 2, 3}, w{1, 1, 2};
  EXPECT_DOUBLE_EQ(weightedMean(x, w), 9.0 / 4.0);
  // sum w (x - 2.25)^2 / sum w = (1.5625 + 0.0625 + 2 * 0.5625) / 4
  EXPECT_DOUBLE_EQ(weightedVariance(x, w), 0.6875);
  // Scaling weights changes neither.
  EXPECT_DOUBLE_EQ(weightedMean(x, Vec{10, 10, 20}), 9.0 / 4.0);
  EXPECT_DOUBLE_EQ(weightedVariance(x, Vec{10, 10, 20}), 0.6875);
  // Equal weights: the plain population variance (divide by n, not n - 1).
  EXPECT_DOUBLE_EQ(weightedVariance(Vec{2, 4, 4, 4, 5, 5, 7, 9}, Vec(8, 3.0)), 4.0);
  EXPECT_EQ(weightedMean(Vec{}, Vec{}), 0.0);
  EXPECT_EQ(weightedMean(Vec{1, 2}, Vec{0, 0}), 0.0);
  EXPECT_EQ(weightedVariance(Vec{}, Vec{}), 0.0);
  EXPECT_EQ(weightedVariance(Vec{3, 3, 3}, Vec{1, 2, 3}), 0.0);
  EXPECT_DOUBLE_EQ(weightedMean(Vec{1e308, 1e308}, Vec{1, 1}), 1e308);  // no overflow
}

TEST(EffectiveSampleSize, KishFormula) {
  EXPECT_DOUBLE_EQ(effectiveSampleSize(Vec(25, 0.2)), 25.0);
  EXPECT_DOUBLE_EQ(effectiveSampleSize(Vec{1, 1, 2}), 16.0 / 6.0);
  EXPECT_DOUBLE_EQ(effectiveSampleSize(Vec{5, 0, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(effectiveSampleSize(Vec{1e300, 1e300}), 2.0);  // no overflow
  EXPECT_EQ(effectiveSampleSize(Vec{}), 0.0);
  EXPECT_EQ(effectiveSampleSize(Vec{0, 0}), 0.0);
}

TEST(FisherLowerBound, BelowAbsRAndGrowingWithN) {
  for (double r : {0.2, 0.5, -0.7, 0.95}) {
    double previous = 0.0;
    for (double n : {5.0, 10.0, 30.0, 100.0, 1000.0, 1e5}) {
      const double bound = fisherLowerBound(r, n);
      EXPECT_LT(bound, std::abs(r)) << r << " " << n;
      EXPECT_GE(bound, previous) << r << " " << n;
      if (previous > 0.0) {
        EXPECT_GT(bound, previous) << r << " " << n;
      }
      previous = bound;
    }
    EXPECT_GT(previous, 0.0);
    EXPECT_NEAR(fisherLowerBound(r, 1e15), std::abs(r), 1e-6);
  }
  // tanh(atanh(0.5) - 1.645 / sqrt(25))
  EXPECT_NEAR(fisherLowerBound(0.5, 28.0), 0.2168098344, 1e-9);
  EXPECT_NEAR(fisherLowerBound(0.5, 28.0, 1.0), std::tanh(std::atanh(0.5) - 0.2), 1e-12);
  EXPECT_DOUBLE_EQ(fisherLowerBound(0.5, 28.0, 0.0), 0.5);
}

TEST(FisherLowerBound, DegenerateCases) {
  EXPECT_EQ(fisherLowerBound(0.9, 3.0), 0.0);
  EXPECT_EQ(fisherLowerBound(0.9, 2.0), 0.0);
  EXPECT_EQ(fisherLowerBound(0.9, 0.0), 0.0);
  EXPECT_EQ(fisherLowerBound(0.9, kNaN), 0.0);
  EXPECT_EQ(fisherLowerBound(kNaN, 50.0), 0.0);
  EXPECT_EQ(fisherLowerBound(0.0, 50.0), 0.0);
  EXPECT_EQ(fisherLowerBound(0.1, 4.0), 0.0);  // clamped, not negative
  EXPECT_EQ(fisherLowerBound(1.0, 10.0), 1.0);
  EXPECT_EQ(fisherLowerBound(-1.0, 10.0), 1.0);
  EXPECT_EQ(fisherLowerBound(1.5, 10.0), 1.0);
  EXPECT_EQ(fisherLowerBound(-0.6, 40.0), fisherLowerBound(0.6, 40.0));
  EXPECT_THROW(fisherLowerBound(0.5, 10.0, -1.0), std::invalid_argument);
  EXPECT_THROW(fisherLowerBound(0.5, 10.0, kNaN), std::invalid_argument);
}

}  // namespace
}  // namespace keylight
