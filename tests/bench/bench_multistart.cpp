// Fig. 10 of the paper (docs/stability.md): the exhaustive key-light search against
// multi-start gradient ascent on the same simplified objective.
//
// Per volume: one view (camera frameVolume(volume, 30, 30, 20), planner image 128^2),
// the 13-volume basis, and SimplifiedEvaluator with KeyObjectiveOptions::defaults().
// 1. Exhaustive: searchKeyLight(Simplified) on the key grid n = 7 (129 x 43 = 5547 nodes),
//    as the planner runs it; its argmax is "the global maximum".
// 2. Grid structure of that slice: grid local maxima (8-neighbourhood, the pole row counted
//    as one direction), and the discrete basins of steepest ascent on the grid (share of
//    the domain's solid angle that climbs to the global maximum).
// 3. Multi-start projected gradient ascent: --starts starts drawn uniformly over the
//    domain's solid angle (lon U[0, pi], cos(lat) U[cos(pi/3), 1]), start k from its own
//    generator seeded (seed, k), so results do not depend on the thread count. Each start
//    climbs C_key(lon, lat) evaluated at continuous directions by
//    SimplifiedEvaluator::evaluate, the per-direction function the exhaustive search
//    calls: central-difference gradient in (lon, lat) with step h (one-sided at the
//    domain's edges, inward), projected onto the box, normalised; Armijo backtracking
//    (c = 1e-4) from a trial length that doubles after each accepted step (capped); stop
//    when a step shorter than --tol is accepted, when backtracking falls below --tol, when
//    the projected gradient vanishes, or after --max-iter iterations. Every objective call
//    is counted.
//    miss_value: final C_key < (1 - --miss-value) x exhaustive maximum; miss_angle: end point
//    farther than --miss-angle-deg from the exhaustive argmax (great circle).
//
// --survey runs steps 1-2 only, for choosing volumes.
//
// Outputs under --out (default bench-out/stability): multistart_NAME_summary.json,
// multistart_NAME_starts.csv (one line per start), multistart_NAME_tracks.csv (every
// accepted iterate), multistart_NAME_slice.csv (the exhaustive slice), and
// multistart_NAME.png (the landscape with tracks); --figure-dir also writes that PNG there.

#include "stability_common.h"

#include <keylight/planner/simplified_evaluator.h>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <random>

using namespace keylight;
using namespace stability;
using Clock = std::chrono::steady_clock;

namespace {

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

struct AscentSettings {
  double h = kPi / 128.0;            // finite-difference step (radians)
  double initial_step = kPi / 32.0;  // first trial length
  double max_step = kPi / 8.0;       // cap on the trial length
  double tol = kPi / 2048.0;         // smallest step (radians)
  double armijo = 1e-4;
  int max_iter = 200;
};

struct Domain {
  double lon0 = 0.0, lon1 = kPi, lat0 = 0.0, lat1 = kPi / 3.0;
  LonLat clamp(LonLat p) const { return {std::clamp(p.lon, lon0, lon1), std::clamp(p.lat, lat0, lat1)}; }
};

struct Point {
  double lon, lat, value;
};

struct Ascent {
  LonLat start{};
  double start_value = 0.0;
  std::vector<Point> track;  // start, then every accepted iterate
  LonLat end{};
  double end_value = 0.0;
  int evaluations = 0;
  int iterations = 0;
  std::string stop;
};

Ascent climb(const SimplifiedEvaluator& ev, const Domain& dom, const AscentSettings& s, LonLat x) {
  Ascent a;
  auto f = [&](LonLat p) {
    ++a.evaluations;
    return ev.evaluate(p).key;
  };
  a.start = x;
  double fx = f(x);
  a.start_value = fx;
  a.track.push_back({x.lon, x.lat, fx});
  double trial = s.initial_step;
  a.stop = "max_iter";
  for (a.iterations = 0; a.iterations < s.max_iter; ++a.iterations) {
    // Central differences, one-sided (inward) where x + h or x - h leaves the domain.
    auto partial = [&](bool lon) {
      const double lo = lon ? dom.lon0 : dom.lat0, hi = lon ? dom.lon1 : dom.lat1;
      const double c = lon ? x.lon : x.lat;
      const double a0 = std::max(lo, c - s.h), b0 = std::min(hi, c + s.h);
      LonLat pa = x, pb = x;
      (lon ? pa.lon : pa.lat) = a0;
      (lon ? pb.lon : pb.lat) = b0;
      const double fa = a0 == c ? fx : f(pa);
      const double fb = b0 == c ? fx : f(pb);
      return (fb - fa) / (b0 - a0);
    };
    double g_lon = partial(true), g_lat = partial(false);
    // Projection of the gradient onto the box: no component pushing out of an active bound.
    if ((x.lon <= dom.lon0 && g_lon < 0) || (x.lon >= dom.lon1 && g_lon > 0)) g_lon = 0;
    if ((x.lat <= dom.lat0 && g_lat < 0) || (x.lat >= dom.lat1 && g_lat > 0)) g_lat = 0;
    const double norm = std::hypot(g_lon, g_lat);
    if (!(norm > 0.0)) {
      a.stop = "zero_gradient";
      break;
    }
    const double d_lon = g_lon / norm, d_lat = g_lat / norm;
    double t = trial;
    bool accepted = false;
    LonLat y{};
    double fy = 0.0;
    while (t >= s.tol) {
      y = dom.clamp({x.lon + t * d_lon, x.lat + t * d_lat});
      fy = f(y);
      const double gain = g_lon * (y.lon - x.lon) + g_lat * (y.lat - x.lat);
      if (fy > fx + s.armijo * gain && fy > fx) {
        accepted = true;
        break;
      }
      t *= 0.5;
    }
    if (!accepted) {
      a.stop = "backtrack";
      break;
    }
    const double moved = std::hypot(y.lon - x.lon, y.lat - x.lat);
    x = y;
    fx = fy;
    a.track.push_back({x.lon, x.lat, fx});
    trial = std::min(2.0 * t, s.max_step);
    if (moved < s.tol) {
      a.stop = "small_step";
      ++a.iterations;
      break;
    }
  }
  a.end = x;
  a.end_value = fx;
  return a;
}

// Deterministic uniform [0, 1) from a 64-bit generator (53 bits).
double uniform01(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }

LonLat randomStart(std::uint64_t seed, int k, const Domain& dom) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(k)};
  std::mt19937_64 g(seq);
  const double u = uniform01(g), v = uniform01(g);
  const double c0 = std::cos(dom.lat0), c1 = std::cos(dom.lat1);
  return {dom.lon0 + u * (dom.lon1 - dom.lon0), std::acos(c0 - v * (c0 - c1))};
}

nlohmann::json dirJson(LonLat d) { return {{"lon_deg", d.lon * kDeg}, {"lat_deg", d.lat * kDeg}}; }

struct SliceStats {
  std::vector<int> maxima;
  std::vector<int> basin;
  double total_area = 0.0;
  std::map<int, double> basin_area;
};

SliceStats sliceStats(const SphericalGrid& grid, const std::vector<float>& v) {
  SliceStats s;
  SliceGraph g{&grid, grid.lat_min == 0.0};
  s.maxima = localMaxima(g, v);
  s.basin = discreteBasins(g, v);
  for (int i : g.nodes()) {
    const double a = g.area(i);
    s.total_area += a;
    s.basin_area[s.basin[i]] += a;
  }
  return s;
}

nlohmann::json maximaJson(const SphericalGrid& grid, const std::vector<float>& v, const SliceStats& s, int top) {
  nlohmann::json out = nlohmann::json::array();
  const double vmax = v[s.maxima.front()];
  for (int k = 0; k < std::min<int>(top, s.maxima.size()); ++k) {
    const int m = s.maxima[k];
    out.push_back({{"index", m},
                   {"lon_deg", grid.node(m).lon * kDeg},
                   {"lat_deg", grid.node(m).lat * kDeg},
                   {"value", v[m]},
                   {"relative", vmax != 0 ? v[m] / vmax : 0.0},
                   {"basin_share", s.basin_area.count(m) ? s.basin_area.at(m) / s.total_area : 0.0}});
  }
  return out;
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Fig. 10: exhaustive key-light search against multi-start gradient ascent (docs/stability.md)"};
  std::string data_dir = defaultDataDir();
  std::vector<std::string> names = {"neghip", "mrbrain"};
  std::string out_dir = "bench-out/stability", figure_dir;
  int threads = 2, n = 7, starts = 200, view_size = 128;
  std::uint64_t seed = 20130101;
  double h_deg = 180.0 / 128.0, miss_value = 0.01, miss_angle_deg = 3.0;
  bool survey = false;
  int fine_n = 9;
  bool profiles = true;
  std::string tag;
  AscentSettings as;
  double initial_deg = as.initial_step * kDeg, max_step_deg = as.max_step * kDeg, tol_deg = as.tol * kDeg;
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volumes", names, "volume names (comma-separated)")->delimiter(',');
  app.add_option("--out", out_dir, "output folder (CSV, JSON, PNG)");
  app.add_option("--figure-dir", figure_dir, "also write the figures here (e.g. docs/images/stability)");
  app.add_option("--threads", threads);
  app.add_option("--n", n, "exhaustive key grid step pi/2^n");
  app.add_option("--starts", starts);
  app.add_option("--seed", seed);
  app.add_option("--view", view_size, "planner image size");
  app.add_option("--fd-step-deg", h_deg, "finite-difference step (degrees)");
  app.add_option("--initial-step-deg", initial_deg);
  app.add_option("--max-step-deg", max_step_deg);
  app.add_option("--tol-deg", tol_deg, "smallest step (degrees)");
  app.add_option("--max-iter", as.max_iter);
  app.add_option("--miss-value", miss_value, "relative shortfall of C_key that counts as a miss");
  app.add_option("--miss-angle-deg", miss_angle_deg, "distance from the exhaustive argmax that counts as a miss");
  app.add_flag("--survey", survey, "only the exhaustive slices and their local maxima");
  app.add_option("--fine-n", fine_n,
                 "also search a finer grid pi/2^fine_n as a reference for the continuous maximum (0: off)");
  app.add_option("--profiles", profiles, "write fine profiles through the exhaustive argmax (1/0)");
  app.add_option("--tag", tag, "suffix of the output file names (for variants of the settings)");
  CLI11_PARSE(app, argc, argv);
  as.h = h_deg / kDeg;
  as.initial_step = initial_deg / kDeg;
  as.max_step = max_step_deg / kDeg;
  as.tol = tol_deg / kDeg;
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  fs::create_directories(out_dir);
  const fs::path out(out_dir);
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  const SphericalGrid grid = keyLightGrid(n);
  const Domain dom;

  for (const auto& name : names) {
    const auto t0 = Clock::now();
    const Volume volume = readVolume(volumeFile(data_dir, name));
    const TransferFunction tf = loadTransferFunction(fs::path(data_dir) / "tf" / (name + ".json"));
    PreparedView pv;
    prepareView(pv, volume, tf, frameVolume(volume, 30.0, 30.0, 20.0), view_size);
    const auto t1 = Clock::now();
    const KeySlice slice = searchKeyLight(pv.view, pv.model, grid, options, SearchMode::Simplified, {}, &pv.basis);
    const auto t2 = Clock::now();
    const SimplifiedEvaluator ev(pv.view, pv.basis, options);
    const auto t3 = Clock::now();
    const LonLat best = grid.node(slice.best);
    const double vmax = slice.value[slice.best];
    const SliceStats st = sliceStats(grid, slice.value);
    const auto [lo_it, hi_it] = std::minmax_element(slice.value.begin(), slice.value.end());
    int near_maxima = 0;
    for (int m : st.maxima)
      if (slice.value[m] >= 0.9 * vmax) ++near_maxima;
    nlohmann::json term_ranges;
    for (int k = 0; k < 3; ++k) {
      double lo = 1e300, hi = -1e300;
      for (const auto& t : slice.terms) {
        const double x = k == 0 ? t.local : (k == 1 ? t.shadow : t.aerial);
        lo = std::min(lo, x), hi = std::max(hi, x);
      }
      term_ranges[k == 0 ? "local" : (k == 1 ? "shadow" : "aerial")] = {lo, hi};
    }
    nlohmann::json summary = {{"volume", name},
                              {"grid",
                               {{"n", n},
                                {"lon_count", grid.lon_count},
                                {"lat_count", grid.lat_count},
                                {"nodes", grid.size()},
                                {"step_deg", grid.step * kDeg}}},
                              {"exhaustive",
                               {{"argmax", dirJson(best)},
                                {"value", vmax},
                                {"min", *lo_it},
                                {"seconds", slice.seconds},
                                {"evaluations", grid.size()},
                                {"terms_at_max",
                                 {{"local", slice.terms[slice.best].local},
                                  {"shadow", slice.terms[slice.best].shadow},
                                  {"aerial", slice.terms[slice.best].aerial}}},
                                {"term_ranges", term_ranges}}},
                              {"grid_local_maxima",
                               {{"count", st.maxima.size()},
                                {"within_10pct", near_maxima},
                                {"global_basin_share", st.basin_area.at(st.maxima.front()) / st.total_area},
                                {"top", maximaJson(grid, slice.value, st, 12)}}},
                              {"prepare_s", seconds(t0, t1)},
                              {"evaluator_prepare_s", seconds(t2, t3)},
                              {"threads", threads}};
    // Consistency: the per-direction evaluator gives the slice's values at the nodes.
    double max_node_diff = 0.0;
    for (int i = 0; i < grid.size(); i += 97)
      max_node_diff = std::max(max_node_diff, std::abs(ev.evaluate(grid.node(i)).key - slice.value[i]));
    summary["evaluator_vs_slice_max_abs_diff"] = max_node_diff;
    {
      std::ofstream f(out / ("multistart_" + name + "_slice.csv"));
      f << "lon_index,lat_index,lon_deg,lat_deg,key,local,shadow,aerial\n";
      for (int i = 0; i < grid.size(); ++i) {
        const LonLat d = grid.node(i);
        const auto& t = slice.terms[i];
        f << grid.lonIndex(i) << "," << grid.latIndex(i) << "," << d.lon * kDeg << "," << d.lat * kDeg << ","
          << slice.value[i] << "," << t.local << "," << t.shadow << "," << t.aerial << "\n";
      }
    }
    if (survey) {
      std::ofstream(out / ("survey_" + name + ".json")) << summary.dump(1) << "\n";
      std::cout << summary.dump() << std::endl;
      continue;
    }

    // Multi-start ascent.
    std::vector<Ascent> runs(starts);
    const auto t4 = Clock::now();
    tbb::parallel_for(
        0, starts, [&](int k) { runs[k] = climb(ev, dom, as, randomStart(seed, k, dom)); }, tbb::simple_partitioner());
    const auto t5 = Clock::now();
    const double ascent_s = seconds(t4, t5);

    // End points: clusters (greedy, best end first, radius = miss angle) and the grid local
    // maximum nearest to each end.
    std::vector<int> order(starts);
    for (int k = 0; k < starts; ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return runs[a].end_value > runs[b].end_value || (runs[a].end_value == runs[b].end_value && a < b);
    });
    std::vector<int> cluster(starts, -1);
    std::vector<int> centre;
    for (int k : order) {
      for (std::size_t c = 0; c < centre.size(); ++c)
        if (angleBetween(runs[k].end, runs[centre[c]].end) <= miss_angle_deg / kDeg) {
          cluster[k] = static_cast<int>(c);
          break;
        }
      if (cluster[k] < 0) {
        cluster[k] = static_cast<int>(centre.size());
        centre.push_back(k);
      }
    }
    auto nearestMax = [&](LonLat p) {
      int bestm = st.maxima.front();
      double bd = 1e9;
      for (int m : st.maxima) {
        const double d = angleBetween(p, grid.node(m));
        if (d < bd) bd = d, bestm = m;
      }
      return std::pair<int, double>(bestm, bd);
    };

    long total_evals = 0;
    int miss_v = 0, miss_a = 0, miss_either = 0, miss_both = 0, above_grid = 0;
    std::vector<int> evals;
    std::map<std::string, int> stops;
    std::ofstream fs_starts(out / ("multistart_" + name + tag + "_starts.csv"));
    fs_starts << "start,lon0_deg,lat0_deg,value0,lon_end_deg,lat_end_deg,value_end,relative_end,dist_to_global_deg,"
                 "evaluations,iterations,stop,miss_value,miss_angle,cluster,nearest_grid_max_lon_deg,"
                 "nearest_grid_max_lat_deg,nearest_grid_max_dist_deg,start_grid_basin_is_global\n";
    for (int k = 0; k < starts; ++k) {
      const Ascent& r = runs[k];
      const double dist = angleBetween(r.end, best) * kDeg;
      const bool mv = r.end_value < (1.0 - miss_value) * vmax;
      const bool ma = dist > miss_angle_deg;
      miss_v += mv, miss_a += ma, miss_either += (mv || ma), miss_both += (mv && ma);
      above_grid += r.end_value > vmax;
      total_evals += r.evaluations;
      evals.push_back(r.evaluations);
      ++stops[r.stop];
      const auto [m, md] = nearestMax(r.end);
      // Which discrete basin the start lies in (nearest node).
      const int si = grid.index(
          static_cast<int>(std::lround((r.start.lon - grid.lon_min) / grid.step)),
          std::min(grid.lat_count - 1, static_cast<int>(std::lround((r.start.lat - grid.lat_min) / grid.step))));
      fs_starts << k << "," << r.start.lon * kDeg << "," << r.start.lat * kDeg << "," << r.start_value << ","
                << r.end.lon * kDeg << "," << r.end.lat * kDeg << "," << r.end_value << ","
                << (vmax != 0 ? r.end_value / vmax : 0.0) << "," << dist << "," << r.evaluations << "," << r.iterations
                << "," << r.stop << "," << mv << "," << ma << "," << cluster[k] << "," << grid.node(m).lon * kDeg << ","
                << grid.node(m).lat * kDeg << "," << md * kDeg << "," << (st.basin[si] == st.maxima.front()) << "\n";
    }
    {
      std::ofstream f(out / ("multistart_" + name + tag + "_tracks.csv"));
      f << "start,step,lon_deg,lat_deg,value\n";
      for (int k = 0; k < starts; ++k)
        for (std::size_t j = 0; j < runs[k].track.size(); ++j)
          f << k << "," << j << "," << runs[k].track[j].lon * kDeg << "," << runs[k].track[j].lat * kDeg << ","
            << runs[k].track[j].value << "\n";
    }
    // Where the ends lie relative to the simplified evaluator's interpolation kinks
    // (basisWeights: piecewise linear in latitude with a break at the pi/6 ring, and linear
    // in longitude between ring directions k pi/3) and the domain's edges; within 0.25 deg.
    int on_lat30 = 0, on_lon_ring = 0, on_edge = 0, in_global_basin = 0, hits_from_global_basin = 0;
    const double near = 0.25;
    for (int k = 0; k < starts; ++k) {
      const double lo = runs[k].end.lon * kDeg, la = runs[k].end.lat * kDeg;
      on_lat30 += std::abs(la - 30.0) < near;
      on_lon_ring += std::abs(lo - 60.0) < near || std::abs(lo - 120.0) < near;
      on_edge += la < near || la > dom.lat1 * kDeg - near || lo < near || lo > 180.0 - near;
      const int si = grid.index(
          static_cast<int>(std::lround((runs[k].start.lon - grid.lon_min) / grid.step)),
          std::min(grid.lat_count - 1, static_cast<int>(std::lround((runs[k].start.lat - grid.lat_min) / grid.step))));
      const bool gb = st.basin[si] == st.maxima.front();
      in_global_basin += gb;
      hits_from_global_basin += gb && runs[k].end_value >= (1.0 - miss_value) * vmax;
    }
    std::sort(evals.begin(), evals.end());
    nlohmann::json clusters = nlohmann::json::array();
    for (std::size_t c = 0; c < centre.size(); ++c) {
      int count = 0;
      for (int k = 0; k < starts; ++k) count += cluster[k] == static_cast<int>(c);
      const Ascent& r = runs[centre[c]];
      const auto [m, md] = nearestMax(r.end);
      clusters.push_back({{"centre", dirJson(r.end)},
                          {"value", r.end_value},
                          {"relative", r.end_value / vmax},
                          {"starts", count},
                          {"dist_to_global_deg", angleBetween(r.end, best) * kDeg},
                          {"nearest_grid_max", dirJson(grid.node(m))},
                          {"nearest_grid_max_dist_deg", md * kDeg}});
    }
    const int hits = starts - miss_v;
    // Reference for the continuous maximum: the same search on a finer grid.
    LonLat fine_best{};
    double fine_max = std::numeric_limits<double>::quiet_NaN();
    if (fine_n > 0) {
      const SphericalGrid fine = keyLightGrid(fine_n);
      const KeySlice fs_slice = searchKeyLight(pv.view, pv.model, fine, options, SearchMode::Simplified, {}, &pv.basis);
      fine_best = fine.node(fs_slice.best);
      fine_max = fs_slice.value[fs_slice.best];
      int within = 0, within_angle = 0;
      for (const auto& r : runs) {
        within += r.end_value >= (1.0 - miss_value) * fine_max;
        within_angle += angleBetween(r.end, fine_best) * kDeg <= miss_angle_deg;
      }
      summary["fine_reference"] = {{"n", fine_n},
                                   {"nodes", fine.size()},
                                   {"argmax", dirJson(fine_best)},
                                   {"value", fine_max},
                                   {"seconds", fs_slice.seconds},
                                   {"coarse_max_relative", vmax / fine_max},
                                   {"coarse_argmax_dist_deg", angleBetween(best, fine_best) * kDeg},
                                   {"ascent_ends_within_value", within},
                                   {"ascent_ends_within_angle", within_angle}};
    }
    // Best of K starts. p_hit: probability that K starts drawn without replacement from
    // these ones include one within the value criterion (hypergeometric, exact); first_K:
    // the best end among starts 0..K-1 (value relative to the exhaustive maximum, and its
    // distance to the exhaustive argmax).
    nlohmann::json best_of = nlohmann::json::array();
    for (int K : {1, 2, 5, 10, 20, 50, 100, 136, 200}) {
      if (K > starts) continue;
      double p_none = 1.0;  // C(starts - hits, K) / C(starts, K)
      for (int i = 0; i < K; ++i) p_none *= std::max(0.0, double(starts - hits - i)) / double(starts - i);
      int bk = 0;
      long ev_k = 0;
      for (int k = 0; k < K; ++k) {
        ev_k += runs[k].evaluations;
        if (runs[k].end_value > runs[bk].end_value) bk = k;
      }
      best_of.push_back({{"K", K},
                         {"p_hit", 1.0 - p_none},
                         {"evaluations_mean", K * double(total_evals) / starts},
                         {"first_K",
                          {{"evaluations", ev_k},
                           {"best_relative", runs[bk].end_value / vmax},
                           {"best_end", dirJson(runs[bk].end)},
                           {"best_dist_to_global_deg", angleBetween(runs[bk].end, best) * kDeg}}}});
    }
    summary["ascent"] = {
        {"starts", starts},
        {"seed", seed},
        {"settings",
         {{"fd_step_deg", as.h * kDeg},
          {"initial_step_deg", as.initial_step * kDeg},
          {"max_step_deg", as.max_step * kDeg},
          {"tol_deg", as.tol * kDeg},
          {"armijo", as.armijo},
          {"max_iter", as.max_iter}}},
        {"miss_definition", {{"value", miss_value}, {"angle_deg", miss_angle_deg}}},
        {"miss_value", miss_v},
        {"miss_angle", miss_a},
        {"miss_either", miss_either},
        {"miss_both", miss_both},
        {"miss_value_share", double(miss_v) / starts},
        {"miss_angle_share", double(miss_a) / starts},
        {"miss_either_share", double(miss_either) / starts},
        {"ends_above_grid_max", above_grid},
        {"ends_near", {{"lat_30", on_lat30}, {"lon_60_or_120", on_lon_ring}, {"domain_edge", on_edge}}},
        {"starts_in_discrete_global_basin", in_global_basin},
        {"hits_from_discrete_global_basin", hits_from_global_basin},
        {"evaluations",
         {{"mean", double(total_evals) / starts},
          {"median", evals[evals.size() / 2]},
          {"min", evals.front()},
          {"max", evals.back()},
          {"total", total_evals},
          {"per_value_hit", hits ? double(total_evals) / hits : -1.0}}},
        {"stops", stops},
        {"seconds", ascent_s},
        {"seconds_per_start_mean_wall", ascent_s / starts},
        {"end_clusters", clusters},
        {"best_of_K", best_of},
        {"end_cluster_count", centre.size()}};
    // Profiles through the exhaustive argmax at fine spacing (below the n = 7 step): along
    // latitude (0..60 deg, 0.05 deg) and along longitude (0..180 deg, 0.1 deg); 1D local
    // maxima counted (strictly above both neighbours).
    if (profiles) {
      std::vector<std::pair<double, double>> lat_prof(1201), lon_prof(1801);
      tbb::parallel_for(0, 1201, [&](int i) {
        const double la = std::min(dom.lat1, i * 0.05 / kDeg);
        lat_prof[i] = {la * kDeg, ev.evaluate({best.lon, la}).key};
      });
      tbb::parallel_for(0, 1801, [&](int i) {
        const double lo = std::min(dom.lon1, i * 0.1 / kDeg);
        lon_prof[i] = {lo * kDeg, ev.evaluate({lo, best.lat}).key};
      });
      auto count = [](const std::vector<std::pair<double, double>>& p) {
        int c = 0;
        for (std::size_t i = 1; i + 1 < p.size(); ++i)
          c += p[i].second > p[i - 1].second && p[i].second > p[i + 1].second;
        return c;
      };
      std::ofstream f(out / ("multistart_" + name + tag + "_profiles.csv"));
      f << "axis,lon_deg,lat_deg,key\n";
      for (const auto& [la, v] : lat_prof) f << "lat," << best.lon * kDeg << "," << la << "," << v << "\n";
      for (const auto& [lo, v] : lon_prof) f << "lon," << lo << "," << best.lat * kDeg << "," << v << "\n";
      summary["profiles"] = {{"lat_profile_local_maxima", count(lat_prof)},
                             {"lat_profile_points", lat_prof.size()},
                             {"lon_profile_local_maxima", count(lon_prof)},
                             {"lon_profile_points", lon_prof.size()}};
      // Figure: the two profiles with the n = 7 nodes marked.
      Figure fig(1000, 560);
      auto panel = [&](int row, const std::vector<std::pair<double, double>>& p, double x1, bool along_lat) {
        double lo = 1e300, hi = -1e300;
        for (const auto& [x, v] : p) lo = std::min(lo, v), hi = std::max(hi, v);
        const double pad = 0.05 * (hi - lo);
        const Rect r{90, 50.0 + row * 255, 860, 180};
        const Axes a{r, 0.0, x1, lo - pad, hi + pad};
        std::vector<double> xt, yt;
        for (double x = 0; x <= x1 + 1e-9; x += along_lat ? 10 : 30) xt.push_back(x);
        for (int k = 0; k <= 4; ++k) yt.push_back(lo + (hi - lo) * k / 4.0);
        drawAxes(fig, a, xt, yt, along_lat ? "latitude (deg)" : "longitude (deg)", "C_key", "%g", "%.3g");
        std::vector<double> xs, ys, nx, ny;
        for (const auto& [x, v] : p) xs.push_back(x), ys.push_back(v);
        polyline(fig, a, xs, ys, 0.1, 0.3, 0.8, 1.2);
        for (int i = 0; i < (along_lat ? grid.lat_count : grid.lon_count); ++i) {
          const int idx =
              along_lat ? grid.index(grid.lonIndex(slice.best), i) : grid.index(i, grid.latIndex(slice.best));
          const LonLat d = grid.node(idx);
          marker(fig, a.px((along_lat ? d.lat : d.lon) * kDeg), a.py(slice.value[idx]), 2.5, 0.9, 0.3, 0.1, false);
        }
        label(fig, r.x, r.y - 10,
              std::string(along_lat ? "along latitude at longitude " + fmt("%.1f", best.lon * kDeg)
                                    : "along longitude at latitude " + fmt("%.1f", best.lat * kDeg)) +
                  " (line: every " + (along_lat ? "0.05" : "0.1") + " deg; dots: the n = " + std::to_string(n) +
                  " nodes); " + std::to_string(count(p)) + " local maxima on the line",
              13, 0.0, 1.0, true);
      };
      panel(0, lat_prof, dom.lat1 * kDeg, true);
      panel(1, lon_prof, 180.0, false);
      fig.writePng(out / ("multistart_" + name + tag + "_profiles.png"));
      if (!figure_dir.empty()) fig.writePng(fs::path(figure_dir) / ("multistart_" + name + tag + "_profiles.png"));
    }
    std::ofstream(out / ("multistart_" + name + tag + "_summary.json")) << summary.dump(1) << "\n";
    std::cout << summary.dump() << std::endl;

    // Figure: landscape, tracks, start (white), end (red: miss_value, green: hit), global max (star).
    {
      const Rect r{80, 60, 900, 900.0 * (grid.lat_count) / grid.lon_count};
      const int W = 1100, H = static_cast<int>(r.y + r.h + 110);
      Figure fig(W, H);
      const Axes a = drawLandscape(fig, r, grid, slice.value, *lo_it, vmax,
                                   "C_key of " + name + " (simplified, n = " + std::to_string(n) + "), " +
                                       std::to_string(starts) + " gradient ascents: " + std::to_string(miss_v) +
                                       " end more than " + fmt("%g", miss_value * 100) + " % below the maximum");
      drawColourBar(fig, {r.x + r.w + 25, r.y, 18, r.h}, *lo_it, vmax, "C_key");
      // The evaluator's interpolation kinks: latitude 30 deg, longitudes 60 and 120 deg.
      {
        cairo_save(fig.cr());
        const double dash[] = {5.0, 4.0};
        cairo_set_dash(fig.cr(), dash, 2, 0);
        cairo_set_source_rgba(fig.cr(), 1, 1, 1, 0.6);
        cairo_set_line_width(fig.cr(), 1.0);
        cairo_move_to(fig.cr(), a.px(a.x0), a.py(30));
        cairo_line_to(fig.cr(), a.px(a.x1), a.py(30));
        for (double x : {60.0, 120.0}) {
          cairo_move_to(fig.cr(), a.px(x), a.py(a.y0));
          cairo_line_to(fig.cr(), a.px(x), a.py(a.y1));
        }
        cairo_stroke(fig.cr());
        cairo_restore(fig.cr());
      }
      for (int k = 0; k < starts; ++k) {
        std::vector<double> xs, ys;
        for (const auto& p : runs[k].track) xs.push_back(p.lon * kDeg), ys.push_back(p.lat * kDeg);
        polyline(fig, a, xs, ys, 1, 1, 1, 1.1, 0.75);
      }
      for (int k = 0; k < starts; ++k)
        marker(fig, a.px(runs[k].start.lon * kDeg), a.py(runs[k].start.lat * kDeg), 2.0, 1, 1, 1, false);
      for (int k = 0; k < starts; ++k) {
        const bool mv = runs[k].end_value < (1.0 - miss_value) * vmax;
        marker(fig, a.px(runs[k].end.lon * kDeg), a.py(runs[k].end.lat * kDeg), 4.0, mv ? 0.9 : 0.2, mv ? 0.15 : 0.85,
               mv ? 0.1 : 0.3);
      }
      star(fig, a.px(best.lon * kDeg), a.py(best.lat * kDeg), 11.0, 1.0, 0.2, 0.9);
      if (fine_n > 0) {
        const double fx = a.px(fine_best.lon * kDeg), fy = a.py(fine_best.lat * kDeg);
        cairo_new_path(fig.cr());
        cairo_move_to(fig.cr(), fx, fy - 8);
        cairo_line_to(fig.cr(), fx + 8, fy);
        cairo_line_to(fig.cr(), fx, fy + 8);
        cairo_line_to(fig.cr(), fx - 8, fy);
        cairo_close_path(fig.cr());
        cairo_set_source_rgb(fig.cr(), 0.2, 0.9, 1.0);
        cairo_fill_preserve(fig.cr());
        cairo_set_source_rgb(fig.cr(), 0, 0, 0);
        cairo_set_line_width(fig.cr(), 1.2);
        cairo_stroke(fig.cr());
      }
      const double ly = r.y + r.h + 60;
      marker(fig, r.x + 8, ly, 2.5, 1, 1, 1);
      label(fig, r.x + 18, ly, "start (track in white)", 13);
      marker(fig, r.x + 218, ly, 4, 0.2, 0.85, 0.3);
      label(fig, r.x + 228, ly, "end within " + fmt("%g", miss_value * 100) + " % of max", 13);
      marker(fig, r.x + 438, ly, 4, 0.9, 0.15, 0.1);
      label(fig, r.x + 448, ly, "end on a lower maximum", 13);
      star(fig, r.x + 658, ly, 9, 1.0, 0.2, 0.9);
      label(fig, r.x + 672, ly, "exhaustive n = " + std::to_string(n) + " maximum", 13);
      if (fine_n > 0) {
        const double fx = r.x + 658, fy = ly + 24;
        cairo_new_path(fig.cr());
        cairo_move_to(fig.cr(), fx, fy - 7);
        cairo_line_to(fig.cr(), fx + 7, fy);
        cairo_line_to(fig.cr(), fx, fy + 7);
        cairo_line_to(fig.cr(), fx - 7, fy);
        cairo_close_path(fig.cr());
        cairo_set_source_rgb(fig.cr(), 0.2, 0.9, 1.0);
        cairo_fill_preserve(fig.cr());
        cairo_set_source_rgb(fig.cr(), 0, 0, 0);
        cairo_stroke(fig.cr());
        label(fig, r.x + 672, fy, "n = " + std::to_string(fine_n) + " maximum (finer grid)", 13);
      }
      label(fig, r.x + 8, ly + 24, "dashed: kinks of the basis interpolation (lat 30, lon 60, 120)", 13);
      fig.writePng(out / ("multistart_" + name + tag + ".png"));
      if (!figure_dir.empty()) fig.writePng(fs::path(figure_dir) / ("multistart_" + name + tag + ".png"));
    }
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
