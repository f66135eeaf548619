// The path solver (dp/, docs/dp.md): exactness against brute force, the bounds, a planted
// path, feasibility and the bottleneck step, the tie rule, neighbour lists, thread counts
// and scans (AVX2 or scalar).

#include <keylight/dp/neighbours.h>
#include <keylight/dp/path_solver.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace keylight {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

glm::dvec3 randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    const glm::dvec3 v{g(rng), g(rng), g(rng)};
    if (glm::length(v) > 1e-3) return glm::normalize(v);
  }
}

// Random unit vector within `cap` radians of +z (small instances need clustered nodes for
// the bounds to leave some paths and rule others out).
glm::dvec3 randomInCap(std::mt19937& rng, double cap) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double z = 1.0 - u(rng) * (1.0 - std::cos(cap)), phi = 2.0 * kPi * u(rng);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// Longitude/latitude grid, longitude fastest: x = sin(lat) cos(lon), y = sin(lat) sin(lon), z = cos(lat).
std::vector<glm::dvec3> lonLatGrid(double lon_min, int lon_count, int lat_count, double step) {
  std::vector<glm::dvec3> d;
  for (int j = 0; j < lat_count; ++j)
    for (int i = 0; i < lon_count; ++i) {
      const double lon = lon_min + i * step, lat = j * step;
      d.push_back({std::sin(lat) * std::cos(lon), std::sin(lat) * std::sin(lon), std::cos(lat)});
    }
  return d;
}

glm::dvec3 rotateZ(const glm::dvec3& v, double a) {
  return {std::cos(a) * v.x - std::sin(a) * v.y, std::sin(a) * v.x + std::cos(a) * v.y, v.z};
}

struct Brute {
  bool feasible = false;
  double total = -std::numeric_limits<double>::infinity();
};

// Every path, depth first, pruned by the bounds as it goes; sums in frame order as the
// solver does, so totals compare exactly.
Brute bruteForce(const PathProblem& p, const PathBounds& b) {
  Brute best;
  const int T = static_cast<int>(p.slices.size());
  std::vector<int> path(T);
  std::function<void(int, double)> go = [&](int t, double sum) {
    if (t == T) {
      if (!best.feasible || sum > best.total) best.total = sum;
      best.feasible = true;
      return;
    }
    const auto& s = p.slices[t];
    for (int n = 0; n < static_cast<int>(s.value.size()); ++n) {
      if (std::isnan(s.value[n])) continue;
      if (t > 0 && stepAngle(p.slices[t - 1].direction[path[t - 1]], s.direction[n]) > b.max_step_rad) continue;
      if (t > 1 && b.max_turn_rad &&
          turnAngle(p.slices[t - 2].direction[path[t - 2]], p.slices[t - 1].direction[path[t - 1]], s.direction[n]) >
              *b.max_turn_rad)
        continue;
      path[t] = n;
      go(t + 1, sum + static_cast<double>(s.value[n]));
    }
  };
  go(0, 0.0);
  return best;
}

// Minimum over paths of the largest step, by enumeration.
double bruteBottleneck(const PathProblem& p) {
  const int T = static_cast<int>(p.slices.size());
  double best = std::numeric_limits<double>::infinity();
  std::vector<int> path(T);
  std::function<void(int, double)> go = [&](int t, double worst) {
    if (worst >= best) return;
    if (t == T) {
      best = worst;
      return;
    }
    const auto& s = p.slices[t];
    for (int n = 0; n < static_cast<int>(s.value.size()); ++n) {
      if (std::isnan(s.value[n])) continue;
      path[t] = n;
      go(t + 1, t ? std::max(worst, stepAngle(p.slices[t - 1].direction[path[t - 1]], s.direction[n])) : 0.0);
    }
  };
  go(0, 0.0);
  return best;
}

// The returned path is well formed, satisfies the bounds, and its reported value and
// angles are its own.
void expectValidPath(const PathProblem& p, const PathBounds& b, const PathSolution& s) {
  const int T = static_cast<int>(p.slices.size());
  ASSERT_EQ(static_cast<int>(s.node.size()), T);
  ASSERT_EQ(static_cast<int>(s.step_rad.size()), std::max(0, T - 1));
  ASSERT_EQ(static_cast<int>(s.turn_rad.size()), std::max(0, T - 2));
  double sum = 0.0;
  for (int t = 0; t < T; ++t) {
    ASSERT_GE(s.node[t], 0);
    ASSERT_LT(s.node[t], static_cast<int>(p.slices[t].value.size()));
    ASSERT_FALSE(std::isnan(p.slices[t].value[s.node[t]])) << "frame " << t << " uses a forbidden node";
    sum += static_cast<double>(p.slices[t].value[s.node[t]]);
  }
  EXPECT_DOUBLE_EQ(s.total_value, sum);
  for (int t = 0; t + 1 < T; ++t) {
    const double step = stepAngle(p.slices[t].direction[s.node[t]], p.slices[t + 1].direction[s.node[t + 1]]);
    EXPECT_NEAR(s.step_rad[t], step, 1e-12);
    EXPECT_LE(step, b.max_step_rad + 1e-12) << "step " << t;
  }
  for (int t = 1; t + 1 < T; ++t) {
    const double turn = turnAngle(p.slices[t - 1].direction[s.node[t - 1]], p.slices[t].direction[s.node[t]],
                                  p.slices[t + 1].direction[s.node[t + 1]]);
    EXPECT_NEAR(s.turn_rad[t - 1], turn, 1e-12);
    if (b.max_turn_rad) {
      EXPECT_LE(turn, *b.max_turn_rad + 1e-12) << "turn at " << t;
    }
  }
}

std::string degreesText(double rad) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f deg", rad / kDeg);
  return buf;
}

// ---------------------------------------------------------------------------------------

TEST(PathGeometry, AnglesAndPrediction) {
  const glm::dvec3 x{1, 0, 0}, y{0, 1, 0}, z{0, 0, 1};
  EXPECT_NEAR(stepAngle(x, y), kPi / 2, 1e-15);
  EXPECT_NEAR(stepAngle(x, -x), kPi, 1e-15);
  EXPECT_EQ(stepAngle(z, z), 0.0);
  // Tiny angles keep their digits (acos would return 0 or 1.5e-8 here).
  const glm::dvec3 near = glm::normalize(glm::dvec3(1e-9, 0, 1));
  EXPECT_NEAR(stepAngle(z, near), 1e-9, 1e-18);
  // Constant velocity along a great circle: x -> y predicts -x; turning to z is 90 deg.
  const glm::dvec3 p = predictedDirection(x, y);
  EXPECT_NEAR(glm::length(p - (-x)), 0.0, 1e-15);
  EXPECT_NEAR(turnAngle(x, y, -x), 0.0, 1e-12);
  EXPECT_NEAR(turnAngle(x, y, z), kPi / 2, 1e-12);
  // Standing still predicts standing still; a 10 deg step then a 10 deg step on the
  // equator turns by 0, a reversal by 20 deg.
  EXPECT_NEAR(glm::length(predictedDirection(z, z) - z), 0.0, 1e-15);
  const glm::dvec3 a = rotateZ(x, -10 * kDeg), c = rotateZ(x, 10 * kDeg);
  EXPECT_NEAR(turnAngle(a, x, c), 0.0, 1e-12);
  EXPECT_NEAR(turnAngle(a, x, a), 20 * kDeg, 1e-12);
}

TEST(PathSolver, UnboundedSpeedGivesPerFrameArgmax) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PathProblem p;
  for (int t = 0; t < 30; ++t) {
    PathSlice s;
    for (int n = 0; n < 200; ++n) {
      s.direction.push_back(randomUnit(rng));
      s.value.push_back(n % 17 == 3 ? kNaN : u(rng));
    }
    p.slices.push_back(s);
  }
  std::vector<int> argmax;
  for (const auto& s : p.slices) {
    int best = -1;
    for (int n = 0; n < static_cast<int>(s.value.size()); ++n)
      if (!std::isnan(s.value[n]) && (best < 0 || s.value[n] > s.value[best])) best = n;
    argmax.push_back(best);
  }
  for (const PathBounds b : {PathBounds{kPi, std::nullopt}, PathBounds{10.0, std::nullopt}, PathBounds{kPi, kPi}}) {
    const PathSolution s = solvePath(p, b);
    EXPECT_EQ(s.node, argmax);
    expectValidPath(p, b, s);
  }
}

// Sets KEYLIGHT_DP_NO_AVX2 for its lifetime, so that C2 uses its scalar scan.
struct ScalarScanOnly {
  ScalarScanOnly() { setenv("KEYLIGHT_DP_NO_AVX2", "1", 1); }
  ~ScalarScanOnly() { unsetenv("KEYLIGHT_DP_NO_AVX2"); }
};

// Small instances: random directions in a cap, or (every third trial) a coarse lon/lat
// grid whose pole row repeats one direction with different values, frames rotated.
PathProblem smallInstance(std::mt19937& rng, int trial) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PathProblem p;
  const std::vector<glm::dvec3> grid = lonLatGrid(0.0, 5, 3, 0.25);
  const int T = 4 + static_cast<int>(rng() % (trial % 3 == 2 ? 2 : 3));
  for (int t = 0; t < T; ++t) {
    PathSlice s;
    const int n = trial % 3 == 2 ? static_cast<int>(grid.size()) : 10 + static_cast<int>(rng() % 11);
    for (int k = 0; k < n; ++k) {
      s.direction.push_back(trial % 3 == 2 ? rotateZ(grid[k], 0.1 * t) : randomInCap(rng, 0.8));
      s.value.push_back(u(rng) < 0.1 ? kNaN : static_cast<float>(u(rng)));
    }
    p.slices.push_back(s);
  }
  return p;
}

void matchBruteForce(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int feasible_c1 = 0, feasible_c2 = 0, infeasible = 0, c2_binding = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const PathProblem p = smallInstance(rng, trial);
    PathBounds c1{0.05 + 0.5 * u(rng), std::nullopt};
    PathBounds c2{c1.max_step_rad, 0.05 + 1.0 * u(rng)};
    const Brute want_c1 = bruteForce(p, c1);
    for (const PathBounds& b : {c1, c2}) {
      const Brute want = b.max_turn_rad ? bruteForce(p, b) : want_c1;
      if (!want.feasible) {
        ++infeasible;
        EXPECT_THROW(solvePath(p, b), std::runtime_error) << "trial " << trial;
        continue;
      }
      (b.max_turn_rad ? feasible_c2 : feasible_c1)++;
      PathSolution got;
      ASSERT_NO_THROW(got = solvePath(p, b)) << "trial " << trial;
      EXPECT_EQ(got.total_value, want.total) << "trial " << trial << (b.max_turn_rad ? " C2" : " C1");
      expectValidPath(p, b, got);
      if (b.max_turn_rad && want.total < want_c1.total) ++c2_binding;
    }
  }
  // The instances exercise both outcomes and a turn bound that matters.
  EXPECT_GT(feasible_c1, 100);
  EXPECT_GT(feasible_c2, 100);
  EXPECT_GT(infeasible, 50);
  EXPECT_GT(c2_binding, 50);
}

TEST(PathSolver, SmallRandomInstancesMatchBruteForce) { matchBruteForce(20240611); }

TEST(PathSolver, SmallRandomInstancesMatchBruteForceScalarScan) {
  const ScalarScanOnly scalar;
  matchBruteForce(777);
}

// Key grid at n = 5 (33 x 11 nodes), frames rotating about z like an orbiting camera's
// eye-frame grid, random values with a few forbidden nodes.
PathProblem rotatingKeyGrid(int frames, double rotate_rad, unsigned seed) {
  const double step = kPi / 32;
  const std::vector<glm::dvec3> grid = lonLatGrid(0.0, 33, 11, step);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PathProblem p;
  for (int t = 0; t < frames; ++t) {
    PathSlice s;
    for (std::size_t n = 0; n < grid.size(); ++n) {
      s.direction.push_back(rotateZ(grid[n], t * rotate_rad));
      s.value.push_back(u(rng) < 0.02f ? kNaN : u(rng));
    }
    p.slices.push_back(s);
  }
  return p;
}

TEST(PathSolver, BoundsHoldOnLargerInstance) {
  const PathProblem p = rotatingKeyGrid(80, 2.0 * kDeg, 3);
  const PathBounds c1{8.0 * kDeg, std::nullopt}, c2{8.0 * kDeg, 3.0 * kDeg};
  const PathSolution s1 = solvePath(p, c1);
  expectValidPath(p, c1, s1);
  const PathSolution s2 = solvePath(p, c2);
  expectValidPath(p, c2, s2);
  // C2 only removes paths; on random values it binds, and an unbounded step does better.
  EXPECT_LT(s2.total_value, s1.total_value);
  const PathSolution free = solvePath(p, PathBounds{kPi, std::nullopt});
  EXPECT_LT(s1.total_value, free.total_value);
  const double worst_turn = *std::max_element(s1.turn_rad.begin(), s1.turn_rad.end());
  EXPECT_GT(worst_turn, 3.0 * kDeg);  // without C2 the path turns harder than C2 allows
}

TEST(PathSolver, FindsPlantedPath) {
  // Hemisphere grid at n = 5: longitude [-pi, pi) by pi/32, latitude [0, pi/2].
  const double step = kPi / 32;
  const int lon_count = 64, lat_count = 17, frames = 60;
  const std::vector<glm::dvec3> grid = lonLatGrid(-kPi, lon_count, lat_count, step);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  // A smooth trajectory: drifting in longitude, swinging in latitude, snapped to nodes
  // (away from the pole row, whose nodes all share one direction).
  std::vector<int> planted;
  for (int t = 0; t < frames; ++t) {
    const double lon = -2.0 + 0.03 * t, lat = 0.8 + 0.35 * std::sin(0.08 * t);
    const int i = static_cast<int>(std::lround((lon + kPi) / step));
    const int j = static_cast<int>(std::lround(lat / step));
    planted.push_back(j * lon_count + i);
  }
  PathProblem p;
  for (int t = 0; t < frames; ++t) {
    PathSlice s;
    s.direction = grid;
    for (std::size_t n = 0; n < grid.size(); ++n) s.value.push_back(u(rng));
    s.value[planted[t]] = 2.0f;
    p.slices.push_back(s);
  }
  double max_step = 0.0, max_turn = 0.0;
  for (int t = 0; t + 1 < frames; ++t) max_step = std::max(max_step, stepAngle(grid[planted[t]], grid[planted[t + 1]]));
  for (int t = 1; t + 1 < frames; ++t)
    max_turn = std::max(max_turn, turnAngle(grid[planted[t - 1]], grid[planted[t]], grid[planted[t + 1]]));
  ASSERT_LT(max_step, 1.5 * step);  // the planted path does move at most about one node per frame
  ASSERT_GT(max_step, 0.0);

  // Any other path loses at least 1 at each frame where it leaves the planted one.
  const PathBounds c1{1.01 * max_step, std::nullopt};
  const PathSolution s1 = solvePath(p, c1);
  EXPECT_EQ(s1.node, planted);
  EXPECT_DOUBLE_EQ(s1.total_value, 2.0 * frames);
  const PathBounds c2{1.01 * max_step, 1.01 * max_turn};
  const PathSolution s2 = solvePath(p, c2);
  EXPECT_EQ(s2.node, planted);
  // Generous bounds still find it: noise never sums past a planted node.
  const PathSolution loose = solvePath(p, PathBounds{3.0 * step, max_turn + step});
  EXPECT_EQ(loose.node, planted);
}

TEST(PathSolver, InfeasibleBoundsNameTheSlowestFeasibleStep) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    PathProblem p;
    const int T = 3 + trial % 4;
    for (int t = 0; t < T; ++t) {
      PathSlice s;
      const int n = 5 + static_cast<int>(rng() % 10);
      for (int k = 0; k < n; ++k) {
        s.direction.push_back(trial % 2 ? randomUnit(rng) : randomInCap(rng, 0.5));
        s.value.push_back(u(rng) < 0.15 ? kNaN : static_cast<float>(u(rng)));
      }
      s.value[0] = 0.5f;  // keep every frame usable
      p.slices.push_back(s);
    }
    const double b = slowestFeasibleStep(p);
    ASSERT_GT(b, 0.0);
    EXPECT_EQ(b, bruteBottleneck(p)) << "trial " << trial;
    // Feasible at the bound, where the optimum must then use a step of exactly b ...
    PathSolution at;
    ASSERT_NO_THROW(at = solvePath(p, PathBounds{b, std::nullopt})) << "trial " << trial;
    expectValidPath(p, PathBounds{b, std::nullopt}, at);
    EXPECT_EQ(*std::max_element(at.step_rad.begin(), at.step_rad.end()), b);
    // ... and not below it, with the bound in the message.
    try {
      solvePath(p, PathBounds{0.99 * b, std::nullopt});
      ADD_FAILURE() << "trial " << trial << ": no throw below the slowest feasible step";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(degreesText(b)), std::string::npos) << e.what();
    }
    EXPECT_THROW(solvePath(p, PathBounds{std::nextafter(b, 0.0), std::nullopt}), std::runtime_error);
    ++checked;
  }
  EXPECT_EQ(checked, 60);
}

TEST(PathSolver, InfeasibleTurnBoundSaysSo) {
  // Three frames, one node each, on a right angle: any step bound >= 90 deg passes C1, and
  // the turn (90 deg from the predicted continuation) fails a 45 deg turn bound.
  PathProblem p;
  for (const glm::dvec3 d : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1)})
    p.slices.push_back(PathSlice{{1.0f}, {d}});
  EXPECT_NEAR(slowestFeasibleStep(p), kPi / 2, 1e-15);
  EXPECT_NO_THROW(solvePath(p, PathBounds{kPi / 2, std::nullopt}));
  try {
    solvePath(p, PathBounds{kPi / 2, kPi / 4});
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("turn"), std::string::npos) << m;
    EXPECT_NE(m.find(degreesText(slowestFeasibleStep(p))), std::string::npos) << m;
  }
  EXPECT_NO_THROW(solvePath(p, PathBounds{kPi / 2, kPi / 2 + 1e-9}));
}

TEST(PathSolver, ForbiddenFramesAndBadInput) {
  PathProblem p;
  p.slices.push_back(PathSlice{{1.0f, 2.0f}, {{0, 0, 1}, {1, 0, 0}}});
  p.slices.push_back(PathSlice{{kNaN, kNaN}, {{0, 0, 1}, {1, 0, 0}}});
  EXPECT_THROW(solvePath(p, PathBounds{kPi, std::nullopt}), std::runtime_error);
  EXPECT_EQ(slowestFeasibleStep(p), std::numeric_limits<double>::infinity());
  p.slices[1].value = {kNaN, 1.0f};
  EXPECT_EQ(solvePath(p, PathBounds{kPi, std::nullopt}).node, (std::vector<int>{1, 1}));
  EXPECT_EQ(solvePath(p, PathBounds{0.0, std::nullopt}).node, (std::vector<int>{1, 1}));
  EXPECT_THROW(solvePath(p, PathBounds{-1.0, std::nullopt}), std::invalid_argument);
  EXPECT_THROW(solvePath(p, PathBounds{std::nan(""), std::nullopt}), std::invalid_argument);
  EXPECT_THROW(solvePath(p, PathBounds{1.0, -1.0}), std::invalid_argument);
  PathProblem bad = p;
  bad.slices[0].direction.pop_back();
  EXPECT_THROW(solvePath(bad, PathBounds{1.0, std::nullopt}), std::invalid_argument);
  bad = p;
  bad.slices[0].direction[0] = {0.0, 0.0, 2.0};
  EXPECT_THROW(solvePath(bad, PathBounds{1.0, std::nullopt}), std::invalid_argument);
  bad = p;
  bad.slices[0].value[0] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(solvePath(bad, PathBounds{1.0, std::nullopt}), std::invalid_argument);
  EXPECT_TRUE(solvePath(PathProblem{}, PathBounds{1.0, std::nullopt}).node.empty());
  // One frame: its argmax, no steps.
  PathProblem one;
  one.slices.push_back(p.slices[0]);
  const PathSolution s = solvePath(one, PathBounds{0.0, 0.0});
  EXPECT_EQ(s.node, std::vector<int>{1});
  EXPECT_EQ(slowestFeasibleStep(one), 0.0);
}

TEST(PathSolver, TiesGoToTheLowestIndex) {
  // Equal values everywhere: every frame's lowest node, from the last frame backwards.
  const std::vector<glm::dvec3> grid = lonLatGrid(0.0, 9, 5, kPi / 16);
  PathProblem p;
  for (int t = 0; t < 12; ++t) p.slices.push_back(PathSlice{std::vector<float>(grid.size(), 1.0f), grid});
  for (const PathBounds b : {PathBounds{0.3, std::nullopt}, PathBounds{0.3, 0.1}, PathBounds{kPi, std::nullopt}})
    EXPECT_EQ(solvePath(p, b).node, std::vector<int>(12, 0));
  // Node 0 forbidden in the last frame: the path ends at node 1 and, at node 1's
  // direction (the pole row), goes back through node 0 of earlier frames.
  p.slices.back().value[0] = kNaN;
  std::vector<int> want(12, 0);
  want.back() = 1;
  EXPECT_EQ(solvePath(p, PathBounds{0.3, std::nullopt}).node, want);
  EXPECT_EQ(solvePath(p, PathBounds{0.3, 0.1}).node, want);
}

// Straightforward DPs over all pairs (C1) and all pairs of pairs (C2) with the documented
// tie rule spelled out: the lowest last node, then (C2) the lowest second-to-last node,
// then going backwards the lowest node among the optimal predecessors. Empty when
// infeasible.
std::vector<int> referenceC1(const PathProblem& p, double max_step) {
  const int T = static_cast<int>(p.slices.size());
  const double none = -std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> best(T);
  for (int t = 0; t < T; ++t) {
    const auto& s = p.slices[t];
    best[t].assign(s.value.size(), none);
    for (std::size_t j = 0; j < s.value.size(); ++j) {
      if (std::isnan(s.value[j])) continue;
      if (t == 0) {
        best[t][j] = s.value[j];
        continue;
      }
      double m = none;
      for (std::size_t i = 0; i < best[t - 1].size(); ++i)
        if (best[t - 1][i] > none && stepAngle(p.slices[t - 1].direction[i], s.direction[j]) <= max_step)
          m = std::max(m, best[t - 1][i]);
      if (m > none) best[t][j] = m + static_cast<double>(s.value[j]);
    }
  }
  std::vector<int> path(T, -1);
  for (std::size_t j = 0; j < best[T - 1].size(); ++j)
    if (best[T - 1][j] > none && (path[T - 1] < 0 || best[T - 1][j] > best[T - 1][path[T - 1]]))
      path[T - 1] = static_cast<int>(j);
  if (path[T - 1] < 0) return {};
  for (int t = T - 1; t > 0; --t) {
    const glm::dvec3 d = p.slices[t].direction[path[t]];
    double m = none;
    for (std::size_t i = 0; i < best[t - 1].size(); ++i)
      if (best[t - 1][i] > none && stepAngle(p.slices[t - 1].direction[i], d) <= max_step)
        m = std::max(m, best[t - 1][i]);
    for (std::size_t i = 0; i < best[t - 1].size() && path[t - 1] < 0; ++i)
      if (best[t - 1][i] == m && stepAngle(p.slices[t - 1].direction[i], d) <= max_step)
        path[t - 1] = static_cast<int>(i);
  }
  return path;
}

std::vector<int> referenceC2(const PathProblem& p, double max_step, double max_turn) {
  const int T = static_cast<int>(p.slices.size());
  const double none = -std::numeric_limits<double>::infinity();
  auto dir = [&](int t, int n) { return p.slices[t].direction[n]; };
  auto size = [&](int t) { return static_cast<int>(p.slices[t].value.size()); };
  auto allowed = [&](int t, int n) { return !std::isnan(p.slices[t].value[n]); };
  // val[t][i][k]: best sum over paths whose frames t and t+1 are i and k.
  std::vector<std::vector<std::vector<double>>> val(T - 1);
  for (int t = 0; t + 1 < T; ++t) {
    val[t].assign(size(t), std::vector<double>(size(t + 1), none));
    for (int i = 0; i < size(t); ++i)
      for (int k = 0; k < size(t + 1); ++k) {
        if (!allowed(t, i) || !allowed(t + 1, k) || stepAngle(dir(t, i), dir(t + 1, k)) > max_step) continue;
        if (t == 0) {
          val[t][i][k] = static_cast<double>(p.slices[0].value[i]) + static_cast<double>(p.slices[1].value[k]);
          continue;
        }
        double m = none;
        for (int h = 0; h < size(t - 1); ++h)
          if (val[t - 1][h][i] > none && turnAngle(dir(t - 1, h), dir(t, i), dir(t + 1, k)) <= max_turn)
            m = std::max(m, val[t - 1][h][i]);
        if (m > none) val[t][i][k] = m + static_cast<double>(p.slices[t + 1].value[k]);
      }
  }
  std::vector<int> path(T, -1);
  double m = none;
  for (int j = 0; j < size(T - 1); ++j)
    for (int k = 0; k < size(T - 2); ++k)
      if (val[T - 2][k][j] > m) {
        m = val[T - 2][k][j];
        path[T - 1] = j;
        path[T - 2] = k;
      }
  if (path[T - 1] < 0) return {};
  for (int t = T - 3; t >= 0; --t) {
    const int i = path[t + 1], k = path[t + 2];
    double b = none;
    for (int h = 0; h < size(t); ++h)
      if (val[t][h][i] > none && turnAngle(dir(t, h), dir(t + 1, i), dir(t + 2, k)) <= max_turn)
        b = std::max(b, val[t][h][i]);
    for (int h = 0; h < size(t) && path[t] < 0; ++h)
      if (val[t][h][i] == b && turnAngle(dir(t, h), dir(t + 1, i), dir(t + 2, k)) <= max_turn) path[t] = h;
  }
  return path;
}

TEST(PathSolver, TiesFollowTheDocumentedRule) {
  // Values from {0, 1, 2}: many equal totals, so the tie rule decides most paths.
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    PathProblem p = smallInstance(rng, trial);
    for (auto& s : p.slices)
      for (auto& v : s.value)
        if (!std::isnan(v)) v = static_cast<float>(std::floor(3.0 * v));
    const double max_step = 0.1 + 0.5 * u(rng), max_turn = 0.1 + 1.0 * u(rng);
    const std::vector<int> want1 = referenceC1(p, max_step), want2 = referenceC2(p, max_step, max_turn);
    if (!want1.empty()) {
      EXPECT_EQ(solvePath(p, PathBounds{max_step, std::nullopt}).node, want1) << "trial " << trial;
      ++compared;
    }
    if (!want2.empty()) {
      EXPECT_EQ(solvePath(p, PathBounds{max_step, max_turn}).node, want2) << "trial " << trial << " C2";
      const ScalarScanOnly scalar;
      EXPECT_EQ(solvePath(p, PathBounds{max_step, max_turn}).node, want2) << "trial " << trial << " C2 scalar";
      ++compared;
    }
  }
  EXPECT_GT(compared, 300);
}

TEST(PathSolver, ResultsDoNotDependOnThreadCountOrScan) {
  const PathProblem p = rotatingKeyGrid(40, 1.5 * kDeg, 9);
  const PathBounds c1{6.0 * kDeg, std::nullopt}, c2{6.0 * kDeg, 2.0 * kDeg};
  std::vector<PathSolution> s1, s2;
  for (int threads : {1, 2, 4}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    s1.push_back(solvePath(p, c1));
    s2.push_back(solvePath(p, c2));
  }
  {
    const ScalarScanOnly scalar;
    s2.push_back(solvePath(p, c2));
  }
  for (std::size_t k = 1; k < s1.size(); ++k) {
    EXPECT_EQ(s1[k].node, s1[0].node);
    EXPECT_EQ(s1[k].total_value, s1[0].total_value);
  }
  for (std::size_t k = 1; k < s2.size(); ++k) {
    EXPECT_EQ(s2[k].node, s2[0].node);
    EXPECT_EQ(s2[k].total_value, s2[0].total_value);
  }
}

void neighbourListsMatchAllPairs() {
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (const double bound : {0.0, 0.05, 0.2, 1.0, 2.5, kPi}) {
    PathSlice a, b;
    for (int n = 0; n < 300; ++n) {
      a.direction.push_back(randomUnit(rng));
      a.value.push_back(n % 11 == 0 ? kNaN : u(rng));
    }
    for (int n = 0; n < 250; ++n) {
      // Some exact duplicates of `a` so that a zero bound has neighbours too.
      b.direction.push_back(n % 5 == 0 ? a.direction[n] : randomUnit(rng));
      b.value.push_back(n % 13 == 0 ? kNaN : u(rng));
    }
    const NeighbourLists lists = buildNeighbourLists(a, b, bound);
    ASSERT_EQ(lists.offset.size(), b.direction.size() + 1);
    std::size_t total = 0;
    for (int j = 0; j < 250; ++j) {
      std::vector<int> want;
      if (!std::isnan(b.value[j]))
        for (int i = 0; i < 300; ++i)
          if (!std::isnan(a.value[i]) && stepAngle(a.direction[i], b.direction[j]) <= bound) want.push_back(i);
      const std::vector<int> got(lists.node.begin() + lists.offset[j], lists.node.begin() + lists.offset[j + 1]);
      EXPECT_EQ(got, want) << "bound " << bound << " node " << j;
      total += want.size();
    }
    if (bound > 0.0) {
      EXPECT_GT(total, 0u);
    }
  }
}

TEST(NeighbourLists, MatchAllPairs) { neighbourListsMatchAllPairs(); }

TEST(NeighbourLists, MatchAllPairsScalarScan) {
  const ScalarScanOnly scalar;
  neighbourListsMatchAllPairs();
}

}  // namespace
}  // namespace keylight
