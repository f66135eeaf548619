// Path solver speed (dp/, docs/dp.md "Benchmark"): random objective slices on the
// key-light grid (129 x 43 = 5547 directions at n = 7), 240 frames, C1 (max step) and C2
// (max step and max turn), medians of --repeats solves at --threads threads. Two node
// layouts: every frame's directions rotated about z relative to the previous frame (as an
// orbiting camera's eye-frame grid seen in the world), and identical frames.

#include <keylight/dp/neighbours.h>
#include <keylight/dp/path_solver.h>

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

using namespace keylight;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Key-light grid: longitude [0, pi], latitude [0, pi/3] at step pi / 2^n, pole row included.
std::vector<glm::dvec3> keyGrid(int n) {
  const double step = kPi / (1 << n);
  const int lon_count = (1 << n) + 1;
  const int lat_count = static_cast<int>(std::floor((kPi / 3.0) / step + 1e-9)) + 1;
  std::vector<glm::dvec3> d;
  for (int j = 0; j < lat_count; ++j)
    for (int i = 0; i < lon_count; ++i) {
      const double lon = i * step, lat = j * step;
      d.push_back({std::sin(lat) * std::cos(lon), std::sin(lat) * std::sin(lon), std::cos(lat)});
    }
  return d;
}

PathProblem makeProblem(int frames, int n, double rotate_rad, unsigned seed) {
  const std::vector<glm::dvec3> grid = keyGrid(n);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  PathProblem p;
  p.slices.resize(frames);
  for (int t = 0; t < frames; ++t) {
    const double c = std::cos(t * rotate_rad), s = std::sin(t * rotate_rad);
    auto& slice = p.slices[t];
    for (const auto& g : grid) {
      slice.direction.push_back({c * g.x - s * g.y, s * g.x + c * g.y, g.z});
      slice.value.push_back(u(rng));
    }
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Keylight path solver speed (C1, C2)"};
  int frames = 240, repeats = 5, threads = 2, n = 7;
  double step_deg = 3.0, turn_deg = 1.0, rotate_deg = 1.5;
  unsigned seed = 1;
  std::string only;
  app.add_option("--frames", frames);
  app.add_option("--repeats", repeats);
  app.add_option("--threads", threads);
  app.add_option("--n", n, "key grid resolution: step pi / 2^n");
  app.add_option("--step-deg", step_deg, "C1: max step");
  app.add_option("--turn-deg", turn_deg, "C2: max turn");
  app.add_option("--rotate-deg", rotate_deg, "rotation of each frame's directions about z, per frame");
  app.add_option("--seed", seed);
  app.add_option("--only", only, "C1 or C2: run just that solver");
  bool no_lists = false;
  app.add_flag("--no-lists", no_lists, "skip timing buildNeighbourLists");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  std::printf("frames %d, nodes %zu, step %.2f deg, turn %.2f deg, threads %d, repeats %d\n", frames, keyGrid(n).size(),
              step_deg, turn_deg, threads, repeats);
  // The machine is shared: the load says how much of it the numbers had.
  if (std::FILE* f = std::fopen("/proc/loadavg", "r")) {
    char line[128] = {};
    if (std::fgets(line, sizeof line, f))
      std::printf("hardware threads %u, load average %s", std::thread::hardware_concurrency(), line);
    std::fclose(f);
  }
  // total_s: solvePath, medians; neigh_s and dp_s: its PathSolveStats; lists_s:
  // buildNeighbourLists for every frame pair on its own (sorted lists, checked input).
  std::printf("%-10s %-4s %8s %8s %8s %10s %10s %9s %9s %8s\n", "layout", "C", "total_s", "neigh_s", "dp_s", "states",
              "value", "max_step", "max_turn", "lists_s");
  for (const double rot : {rotate_deg, 0.0}) {
    const PathProblem problem = makeProblem(frames, n, rot * kDeg, seed);
    const char* layout = rot != 0.0 ? "rotating" : "identical";

    // Neighbour lists alone, every frame pair (what C2 builds; C1 fuses the scan into its DP).
    std::vector<double> lists_s;
    for (int r = 0; r < (no_lists ? 0 : repeats); ++r) {
      const auto t0 = Clock::now();
      std::size_t edges = 0;
      for (int t = 0; t + 1 < frames; ++t)
        edges += buildNeighbourLists(problem.slices[t], problem.slices[t + 1], step_deg * kDeg).node.size();
      lists_s.push_back(since(t0));
      if (edges == 0) std::printf("no edges\n");
    }

    for (const bool c2 : {false, true}) {
      if (!only.empty() && only != (c2 ? "C2" : "C1")) continue;
      PathBounds bounds{step_deg * kDeg, std::nullopt};
      if (c2) bounds.max_turn_rad = turn_deg * kDeg;
      std::vector<double> total, neigh, dp;
      PathSolveStats stats;
      PathSolution sol = solvePath(problem, bounds, &stats);  // untimed: first-touch of the allocator's memory
      for (int r = 0; r < repeats; ++r) {
        const auto t0 = Clock::now();
        sol = solvePath(problem, bounds, &stats);
        total.push_back(since(t0));
        neigh.push_back(stats.neighbour_seconds);
        dp.push_back(stats.dp_seconds);
      }
      const double max_step = sol.step_rad.empty() ? 0.0 : *std::max_element(sol.step_rad.begin(), sol.step_rad.end());
      const double max_turn = sol.turn_rad.empty() ? 0.0 : *std::max_element(sol.turn_rad.begin(), sol.turn_rad.end());
      std::printf("%-10s %-4s %8.3f %8.3f %8.3f %10lld %10.3f %9.3f %9.3f %8.3f\n", layout, c2 ? "C2" : "C1",
                  median(total), median(neigh), median(dp), static_cast<long long>(stats.states), sol.total_value,
                  max_step / kDeg, max_turn / kDeg, lists_s.empty() ? 0.0 : median(lists_s));
      std::fflush(stdout);
    }
  }
  return 0;
}
