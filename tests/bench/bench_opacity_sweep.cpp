// Fig. 17 of the paper (docs/stability.md): the key light as the opacity of an outer
// translucent layer changes.
//
// One volume with its reference transfer function tf/NAME.json; the opacity nodes whose
// position lies in [--layer-min, --layer-max] (data units; the outer layer) are scaled by
// s = 0, ds, ..., --scale-max (--steps values, clamped to opacity 1); every other node is
// kept. For each s: classify, 128^3 extinction grid, view (camera frameVolume(volume, 30,
// 30, 20), fixed, 128^2), 13-volume basis, and the simplified key search on the n = 7 grid
// with KeyObjectiveOptions::defaults() (the planner's key light, `keylight plan` without
// accessories). Recorded per step: the chosen (lon, lat), C_key and its terms; the
// runner-up (the best grid local maximum more than --runner-up-deg from the choice) and
// its value relative to the choice; the great-circle jump from the previous step's choice.
// With --no-aerial-too the same sweep is also planned with alpha = 1 (C_key = C_local x
// C_shadow: the translucent layer's aerial term not considered, the paper's "without
// considering translucent structures" reading) on the same views.
//
// Before the sweep, at s = 1 (the preset), the program reports which transfer-function
// interval the layer is: per interval between opacity nodes, the share of image pixels
// whose first contributing sample lies in it ("first hit"), and the visibility-weighted
// share of samples the view flags as translucent layer in front of an opaque surface.
//
// --dp-step-deg D (default 3; 0: off) also treats the sweep like an animation: the
// stacked slices go to the path solver of dp/ (the camera is fixed, so the nodes' eye
// vectors are the directions) with a bound of D degrees per opacity step, and the summary
// gets that path's largest step and the share of the per-step maxima it keeps.
//
// Outputs under --out (default bench-out/stability): sweep_NAME.csv (one line per step),
// sweep_NAME_summary.json, sweep_NAME_slices.json (every step's C_key slice),
// sweep_NAME.png (lon, lat, C_key and runner-up ratio against the layer's opacity) and
// sweep_NAME_jump.png (the landscapes at the two sides of the largest jump); --figure-dir
// also writes the PNGs there.

#include "stability_common.h"

#include <keylight/dp/path_solver.h>

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <iostream>

using namespace keylight;
using namespace stability;
using Clock = std::chrono::steady_clock;

namespace {

struct Choice {
  int best = -1;
  double value = 0.0;
  KeyLightTerms terms;
  int runner_up = -1;  // best grid local maximum farther than the runner-up radius
  double runner_up_value = 0.0;
  int maxima = 0;
  std::vector<float> slice;
};

Choice choose(const KeySlice& s, double runner_up_rad) {
  Choice c;
  c.best = s.best;
  c.value = s.value[s.best];
  c.terms = s.terms[s.best];
  c.slice = s.value;
  SliceGraph g{&s.grid, s.grid.lat_min == 0.0};
  const std::vector<int> maxima = localMaxima(g, s.value);
  c.maxima = static_cast<int>(maxima.size());
  for (int m : maxima)
    if (angleBetween(s.grid.node(m), s.grid.node(s.best)) > runner_up_rad) {
      c.runner_up = m;
      c.runner_up_value = s.value[m];
      break;
    }
  return c;
}

// Scalar value at a world point (trilinear, as the ray caster samples it).
float valueAt(const ClassifiedVolume& cv, const glm::vec3& p) {
  const glm::dvec3 u = glm::clamp((glm::dvec3(p) - cv.origin) / cv.spacing, glm::dvec3(0.0), glm::dvec3(cv.dims - 1));
  const glm::ivec3 i0 = glm::min(glm::ivec3(glm::floor(u)), cv.dims - 2);
  const glm::dvec3 f = u - glm::dvec3(i0);
  auto at = [&](int x, int y, int z) { return static_cast<double>(cv.volume.at(x, y, z)); };
  double v = 0.0;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx)
        v += (dx ? f.x : 1 - f.x) * (dy ? f.y : 1 - f.y) * (dz ? f.z : 1 - f.z) * at(i0.x + dx, i0.y + dy, i0.z + dz);
  return static_cast<float>(v);
}

nlohmann::json layerReport(const ViewContext& view, const ClassifiedVolume& cv, const TransferFunction& tf) {
  const int k = static_cast<int>(tf.opacity.size());
  auto interval = [&](float v) {
    for (int i = 0; i + 1 < k; ++i)
      if (v < tf.opacity[i + 1].x) return i;
    return k - 2;
  };
  std::vector<double> first(k - 1, 0.0), translucent(k - 1, 0.0), surface(k - 1, 0.0), weight(k - 1, 0.0);
  double pixels = 0.0, tw = 0.0, sw = 0.0, all_w = 0.0;
  for (int p = 0; p < view.width * view.height; ++p) {
    const PixelComposite& px = view.samples.pixels[p];
    if (px.sample_count == 0) continue;
    pixels += 1.0;
    first[interval(valueAt(cv, view.samples.samples[px.first_sample].position))] += 1.0;
    for (std::uint32_t j = px.first_sample; j < px.first_sample + px.sample_count; ++j) {
      const ViewSample& s = view.samples.samples[j];
      const int b = interval(valueAt(cv, s.position));
      weight[b] += s.visibility;
      all_w += s.visibility;
      if (view.translucent[j]) translucent[b] += s.visibility, tw += s.visibility;
    }
    if (view.opaque_sample[p] >= 0) {
      surface[interval(valueAt(cv, view.samples.samples[view.opaque_sample[p]].position))] += 1.0;
      sw += 1.0;
    }
  }
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i + 1 < k; ++i)
    out.push_back({{"from", tf.opacity[i].x},
                   {"to", tf.opacity[i + 1].x},
                   {"opacity", {tf.opacity[i].opacity, tf.opacity[i + 1].opacity}},
                   {"first_hit_pixel_share", pixels > 0 ? first[i] / pixels : 0.0},
                   {"visible_weight_share", all_w > 0 ? weight[i] / all_w : 0.0},
                   {"translucent_weight_share", tw > 0 ? translucent[i] / tw : 0.0},
                   {"opaque_surface_pixel_share", sw > 0 ? surface[i] / sw : 0.0}});
  return {{"intervals", out},
          {"foreground_pixels", pixels},
          {"translucent_share_of_visible_weight", all_w > 0 ? tw / all_w : 0.0},
          {"pixels_with_opaque_surface", sw}};
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Fig. 17: the key light against the opacity of the outer translucent layer (docs/stability.md)"};
  std::string data_dir = defaultDataDir();
  std::string name = "cthead";
  std::string out_dir = "bench-out/stability", figure_dir;
  double layer_min = 600, layer_max = 1200, scale_max = 2.0, runner_up_deg = 10.0, jump_deg = 5.0, track_deg = 3.0;
  int steps = 41, n = 7, threads = 2, view_size = 128;
  bool no_aerial_too = false;
  double dp_step_deg = 3.0;
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volume", name);
  app.add_option("--layer-min", layer_min, "outer layer: opacity nodes at or above this value (data units)");
  app.add_option("--layer-max", layer_max, "outer layer: opacity nodes at or below this value (data units)");
  app.add_option("--scale-max", scale_max, "largest opacity scale (1 = the preset)");
  app.add_option("--steps", steps, "number of scales from 0 to --scale-max")->check(CLI::Range(2, 1000));
  app.add_option("--n", n, "key grid step pi/2^n");
  app.add_option("--threads", threads);
  app.add_option("--view", view_size, "planner image size");
  app.add_option("--runner-up-deg", runner_up_deg, "the runner-up is the best local maximum farther than this");
  app.add_option("--jump-deg", jump_deg, "a step of the choice larger than this counts as a jump");
  app.add_option("--track-deg", track_deg, "radius around a visited optimum's centre for its per-step value");
  app.add_flag("--no-aerial-too", no_aerial_too, "also plan every step with alpha = 1 (no aerial term)");
  app.add_option("--dp-step-deg", dp_step_deg, "also solve a bounded path over the sweep (deg per step; 0: off)");
  app.add_option("--out", out_dir);
  app.add_option("--figure-dir", figure_dir, "also write the figures here (e.g. docs/images/stability)");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  fs::create_directories(out_dir);
  const fs::path out(out_dir);

  const auto t0 = Clock::now();
  const Volume volume = readVolume(volumeFile(data_dir, name));
  const TransferFunction preset = loadTransferFunction(fs::path(data_dir) / "tf" / (name + ".json"));
  const Camera camera = frameVolume(volume, 30.0, 30.0, 20.0);
  const SphericalGrid grid = keyLightGrid(n);
  std::vector<int> layer_nodes;
  double preset_layer_opacity = 0.0;
  for (int i = 0; i < static_cast<int>(preset.opacity.size()); ++i)
    if (preset.opacity[i].x >= layer_min && preset.opacity[i].x <= layer_max) {
      layer_nodes.push_back(i);
      preset_layer_opacity = std::max(preset_layer_opacity, preset.opacity[i].opacity);
    }
  if (layer_nodes.empty() || preset_layer_opacity <= 0.0) {
    std::cerr << "no opacity node with positive opacity in [" << layer_min << ", " << layer_max << "]\n";
    return 1;
  }
  KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  KeyObjectiveOptions no_aerial = options;
  no_aerial.alpha = 1.0;

  nlohmann::json summary = {
      {"volume", name},
      {"layer", {{"min", layer_min}, {"max", layer_max}, {"preset_max_opacity", preset_layer_opacity}}},
      {"steps", steps},
      {"scale_max", scale_max},
      {"n", n},
      {"threads", threads},
      {"camera", {{"view_angle_deg", 30}, {"azimuth_deg", 30}, {"elevation_deg", 20}}}};
  nlohmann::json nodes = nlohmann::json::array();
  for (int i : layer_nodes) nodes.push_back({{"x", preset.opacity[i].x}, {"opacity", preset.opacity[i].opacity}});
  summary["layer"]["nodes"] = nodes;

  std::vector<double> scales;
  std::vector<Choice> chosen, chosen_na;
  std::vector<int> aerial_pixels_any;
  nlohmann::json slices = {{"volume", name},
                           {"lon_count", grid.lon_count},
                           {"lat_count", grid.lat_count},
                           {"step_deg", grid.step * kDeg},
                           {"layout", "value[lat_index * lon_count + lon_index]"},
                           {"steps", nlohmann::json::array()}};
  double search_s = 0.0;
  bool preset_in_sweep = false;
  for (int k = 0; k < steps; ++k) preset_in_sweep |= std::abs(scale_max * k / (steps - 1) - 1.0) < 1e-9;
  if (!preset_in_sweep) {
    PreparedView pv;
    prepareView(pv, volume, preset, camera, view_size);
    summary["layers_at_preset"] = layerReport(pv.view, pv.classified, preset);
  }
  for (int k = 0; k < steps; ++k) {
    const double s = scale_max * k / (steps - 1);
    TransferFunction tf = preset;
    for (int i : layer_nodes) tf.opacity[i].opacity = std::min(1.0, preset.opacity[i].opacity * s);
    PreparedView pv;
    prepareView(pv, volume, tf, camera, view_size);
    if (std::abs(s - 1.0) < 1e-9) summary["layers_at_preset"] = layerReport(pv.view, pv.classified, tf);
    const auto a = Clock::now();
    const KeySlice slice = searchKeyLight(pv.view, pv.model, grid, options, SearchMode::Simplified, {}, &pv.basis);
    search_s += std::chrono::duration<double>(Clock::now() - a).count();
    scales.push_back(s);
    chosen.push_back(choose(slice, runner_up_deg / kDeg));
    int ap = 0;
    for (const auto& t : slice.terms) ap = std::max(ap, t.aerial_pixels);
    aerial_pixels_any.push_back(ap);
    slices["steps"].push_back({{"scale", s}, {"key", slice.value}});
    if (no_aerial_too) {
      const KeySlice sn = searchKeyLight(pv.view, pv.model, grid, no_aerial, SearchMode::Simplified, {}, &pv.basis);
      chosen_na.push_back(choose(sn, runner_up_deg / kDeg));
      slices["steps"].back()["key_no_aerial"] = sn.value;
    }
    const Choice& c = chosen.back();
    std::fprintf(stderr, "step %2d scale %.3f opacity %.4f: key (%.1f, %.1f) C_key %.4f aerial %.3f shadow %.3f%s\n", k,
                 s, preset_layer_opacity * s, grid.node(c.best).lon * kDeg, grid.node(c.best).lat * kDeg, c.value,
                 c.terms.aerial, c.terms.shadow,
                 no_aerial_too ? fmt("; no aerial (%.1f,", grid.node(chosen_na.back().best).lon * kDeg)
                                     .append(fmt(" %.1f)", grid.node(chosen_na.back().best).lat * kDeg))
                                     .c_str()
                               : "");
  }

  // Per-step table and jumps.
  auto jumps = [&](const std::vector<Choice>& cs) {
    std::vector<double> j(cs.size(), 0.0);
    for (std::size_t k = 1; k < cs.size(); ++k)
      j[k] = angleBetween(grid.node(cs[k].best), grid.node(cs[k - 1].best)) * kDeg;
    return j;
  };
  const std::vector<double> jump = jumps(chosen);
  const std::vector<double> jump_na = no_aerial_too ? jumps(chosen_na) : std::vector<double>{};
  // The sweep as an animation (section 4.4): the bounded path of maximum summed C_key.
  std::vector<int> dp_node;
  nlohmann::json dp_summary;
  if (dp_step_deg > 0.0) {
    PathProblem problem;
    std::vector<glm::dvec3> directions(grid.size());
    for (int i = 0; i < grid.size(); ++i) directions[i] = grid.eyeVector(i);
    for (const Choice& c : chosen) problem.slices.push_back({c.slice, directions});
    const PathSolution sol = solvePath(problem, PathBounds{dp_step_deg / kDeg, std::nullopt});
    dp_node = sol.node;
    double kept = 0.0, best_sum = 0.0, worst = 1.0, largest = 0.0;
    for (int k = 0; k < steps; ++k) {
      kept += chosen[k].slice[dp_node[k]];
      best_sum += chosen[k].value;
      worst = std::min(worst, chosen[k].slice[dp_node[k]] / chosen[k].value);
      if (k > 0) largest = std::max(largest, angleBetween(grid.node(dp_node[k]), grid.node(dp_node[k - 1])) * kDeg);
    }
    dp_summary = {{"step_bound_deg", dp_step_deg},
                  {"largest_step_deg", largest},
                  {"kept_share_of_step_maxima", kept / best_sum},
                  {"worst_step_relative", worst}};
  }
  {
    std::ofstream f(out / ("sweep_" + name + ".csv"));
    f << "step,scale,layer_opacity,lon_deg,lat_deg,key,local,shadow,aerial,aerial_pixels,shadow_pairs,jump_deg,"
         "grid_local_maxima,runner_up_lon_deg,runner_up_lat_deg,runner_up_relative,max_aerial_pixels_over_slice";
    if (no_aerial_too) f << ",na_lon_deg,na_lat_deg,na_key,na_jump_deg";
    f << "\n";
    for (int k = 0; k < steps; ++k) {
      const Choice& c = chosen[k];
      const LonLat d = grid.node(c.best);
      const LonLat r = c.runner_up >= 0 ? grid.node(c.runner_up) : LonLat{NAN, NAN};
      f << k << "," << scales[k] << "," << preset_layer_opacity * scales[k] << "," << d.lon * kDeg << ","
        << d.lat * kDeg << "," << c.value << "," << c.terms.local << "," << c.terms.shadow << "," << c.terms.aerial
        << "," << c.terms.aerial_pixels << "," << c.terms.shadow_pairs << "," << jump[k] << "," << c.maxima << ","
        << r.lon * kDeg << "," << r.lat * kDeg << "," << (c.value != 0 ? c.runner_up_value / c.value : 0.0) << ","
        << aerial_pixels_any[k];
      if (no_aerial_too) {
        const LonLat e = grid.node(chosen_na[k].best);
        f << "," << e.lon * kDeg << "," << e.lat * kDeg << "," << chosen_na[k].value << "," << jump_na[k];
      }
      f << "\n";
    }
  }
  auto jumpStats = [&](const std::vector<double>& j) {
    int big = 0, largest = 1;
    double total = 0.0;
    for (int k = 1; k < steps; ++k) {
      big += j[k] > jump_deg;
      total += j[k];
      if (j[k] > j[largest]) largest = k;
    }
    return std::tuple<int, int, double>(largest, big, total);
  };
  const auto [largest, big, total] = jumpStats(jump);
  auto sideJson = [&](const Choice& c, double s) {
    return nlohmann::json{
        {"scale", s},
        {"layer_opacity", preset_layer_opacity * s},
        {"choice", {{"lon_deg", grid.node(c.best).lon * kDeg}, {"lat_deg", grid.node(c.best).lat * kDeg}}},
        {"value", c.value},
        {"terms", {{"local", c.terms.local}, {"shadow", c.terms.shadow}, {"aerial", c.terms.aerial}}},
        {"runner_up", c.runner_up >= 0 ? nlohmann::json{{"lon_deg", grid.node(c.runner_up).lon * kDeg},
                                                        {"lat_deg", grid.node(c.runner_up).lat * kDeg},
                                                        {"relative", c.runner_up_value / c.value}}
                                       : nlohmann::json()}};
  };
  // Value at the other side's choice, in each side's slice: how close to a tie the two optima are.
  const Choice& A = chosen[largest - 1];
  const Choice& B = chosen[largest];
  summary["largest_jump"] = {{"deg", jump[largest]},
                             {"between_steps", {largest - 1, largest}},
                             {"before", sideJson(A, scales[largest - 1])},
                             {"after", sideJson(B, scales[largest])},
                             {"before_slice_at_after_choice_relative", A.slice[B.best] / A.value},
                             {"after_slice_at_before_choice_relative", B.slice[A.best] / B.value}};
  // Every jump over the threshold, with each side's value at the other side's choice; the
  // most tie-like jump is the one where both cross values are highest (min of the two).
  nlohmann::json jump_list = nlohmann::json::array();
  int tie_like = -1;
  double tie_score = -1.0;
  for (int k = 1; k < steps; ++k) {
    if (jump[k] <= jump_deg) continue;
    const double ab = chosen[k - 1].slice[chosen[k].best] / chosen[k - 1].value;
    const double ba = chosen[k].slice[chosen[k - 1].best] / chosen[k].value;
    jump_list.push_back(
        {{"between_steps", {k - 1, k}},
         {"deg", jump[k]},
         {"from",
          {{"lon_deg", grid.node(chosen[k - 1].best).lon * kDeg},
           {"lat_deg", grid.node(chosen[k - 1].best).lat * kDeg}}},
         {"to", {{"lon_deg", grid.node(chosen[k].best).lon * kDeg}, {"lat_deg", grid.node(chosen[k].best).lat * kDeg}}},
         {"before_slice_at_after_choice_relative", ab},
         {"after_slice_at_before_choice_relative", ba}});
    if (std::min(ab, ba) > tie_score) tie_score = std::min(ab, ba), tie_like = k;
  }
  summary["jumps"] = jump_list;
  // The optima the choice visits: the distinct chosen directions clustered greedily (in
  // order of first appearance, radius --jump-deg); per step, each optimum's value = the
  // best node within --track-deg of its centre, relative to the step's maximum.
  std::vector<int> centres;
  for (const auto& c : chosen) {
    bool found = false;
    for (int m : centres) found |= angleBetween(grid.node(m), grid.node(c.best)) <= jump_deg / kDeg;
    if (!found) centres.push_back(c.best);
  }
  std::vector<std::vector<double>> tracked(centres.size(), std::vector<double>(steps, 0.0));
  nlohmann::json tracked_json = nlohmann::json::array();
  for (std::size_t m = 0; m < centres.size(); ++m) {
    int times = 0;
    for (int k = 0; k < steps; ++k) {
      double v = -1e300;
      for (int i = 0; i < grid.size(); ++i)
        if (angleBetween(grid.node(i), grid.node(centres[m])) <= track_deg / kDeg)
          v = std::max(v, double(chosen[k].slice[i]));
      tracked[m][k] = v / chosen[k].value;
      times += angleBetween(grid.node(chosen[k].best), grid.node(centres[m])) <= jump_deg / kDeg;
    }
    tracked_json.push_back(
        {{"centre", {{"lon_deg", grid.node(centres[m]).lon * kDeg}, {"lat_deg", grid.node(centres[m]).lat * kDeg}}},
         {"steps_chosen", times},
         {"relative_min", *std::min_element(tracked[m].begin(), tracked[m].end())},
         {"relative", tracked[m]}});
  }
  summary["visited_optima"] = tracked_json;
  summary["most_tie_like_jump_step"] = tie_like;
  summary["jumps_over_threshold"] = big;
  summary["jump_threshold_deg"] = jump_deg;
  summary["path_length_deg"] = total;
  std::vector<double> rel;
  for (const auto& c : chosen) rel.push_back(c.runner_up >= 0 ? c.runner_up_value / c.value : 0.0);
  summary["runner_up_relative"] = {{"min", *std::min_element(rel.begin(), rel.end())},
                                   {"max", *std::max_element(rel.begin(), rel.end())}};
  if (no_aerial_too) {
    const auto [l2, b2, t2] = jumpStats(jump_na);
    summary["no_aerial"] = {{"largest_jump_deg", jump_na[l2]},
                            {"between_steps", {l2 - 1, l2}},
                            {"jumps_over_threshold", b2},
                            {"path_length_deg", t2}};
  }
  if (!dp_summary.is_null()) summary["dp_path"] = dp_summary;
  summary["search_seconds_total"] = search_s;
  summary["seconds_total"] = std::chrono::duration<double>(Clock::now() - t0).count();
  std::ofstream(out / ("sweep_" + name + "_summary.json")) << summary.dump(1) << "\n";
  std::ofstream(out / ("sweep_" + name + "_slices.json")) << slices.dump() << "\n";
  std::cout << summary.dump() << std::endl;

  // Figure 1: lon, lat, C_key (and runner-up ratio) against the layer's opacity.
  {
    const int W = 1000, panel_h = 170, top = 50, gap = 55;
    const int panels = 4;
    Figure fig(W, top + panels * (panel_h + gap) + 40);
    const double x0 = 0.0, x1 = preset_layer_opacity * scale_max;
    std::vector<double> xs;
    for (double s : scales) xs.push_back(preset_layer_opacity * s);
    std::vector<double> xt;
    for (int k = 0; k <= 8; ++k) xt.push_back(x1 * k / 8.0);
    label(fig, 90, 28,
          "Key light of " + name + " vs the outer layer's opacity (nodes " + fmt("%g", layer_min) + "-" +
              fmt("%g", layer_max) + "; preset " + fmt("%g", preset_layer_opacity) +
              "), simplified, n = " + std::to_string(n),
          14, 0.0, 1.0, true);
    auto series = [&](int panel, const std::string& label, const std::vector<double>& ys,
                      const std::vector<double>& ys2, double y0, double y1, const std::vector<double>& yt,
                      const char* yf, bool show_x, const std::vector<double>& ys3 = {}) {
      const Rect r{90, static_cast<double>(top + panel * (panel_h + gap)), 760, static_cast<double>(panel_h)};
      const Axes a{r, x0, x1, y0, y1};
      drawAxes(fig, a, xt, yt, show_x ? "opacity of the outer layer's nodes (per voxel)" : "", label, "%.3g", yf);
      // preset line
      cairo_set_source_rgb(fig.cr(), 0.6, 0.6, 0.6);
      cairo_set_line_width(fig.cr(), 1.0);
      const double dash[] = {4.0, 3.0};
      cairo_set_dash(fig.cr(), dash, 2, 0);
      cairo_move_to(fig.cr(), a.px(preset_layer_opacity), r.y);
      cairo_line_to(fig.cr(), a.px(preset_layer_opacity), r.y + r.h);
      cairo_stroke(fig.cr());
      cairo_set_dash(fig.cr(), nullptr, 0, 0);
      if (!ys2.empty()) {
        polyline(fig, a, xs, ys2, 0.85, 0.45, 0.1, 1.5, 0.9);
        for (std::size_t k = 0; k < xs.size(); ++k) marker(fig, a.px(xs[k]), a.py(ys2[k]), 2.5, 0.85, 0.45, 0.1, false);
      }
      polyline(fig, a, xs, ys, 0.1, 0.3, 0.8, 1.8);
      for (std::size_t k = 0; k < xs.size(); ++k) marker(fig, a.px(xs[k]), a.py(ys[k]), 3.0, 0.1, 0.3, 0.8, false);
      if (!ys3.empty()) polyline(fig, a, xs, ys3, 0.1, 0.6, 0.2, 2.2, 0.9);
      // mark jumps
      for (int k = 1; k < steps; ++k)
        if (jump[k] > jump_deg) {
          cairo_set_source_rgba(fig.cr(), 0.9, 0.1, 0.1, 0.5);
          cairo_set_line_width(fig.cr(), 1.0);
          const double xm = 0.5 * (a.px(xs[k - 1]) + a.px(xs[k]));
          cairo_move_to(fig.cr(), xm, r.y);
          cairo_line_to(fig.cr(), xm, r.y + r.h);
          cairo_stroke(fig.cr());
        }
    };
    std::vector<double> lon, lat, key, lon2, lat2, key2, rup, lon3, lat3;
    for (int node : dp_node) {
      lon3.push_back(grid.node(node).lon * kDeg);
      lat3.push_back(grid.node(node).lat * kDeg);
    }
    for (int k = 0; k < steps; ++k) {
      lon.push_back(grid.node(chosen[k].best).lon * kDeg);
      lat.push_back(grid.node(chosen[k].best).lat * kDeg);
      key.push_back(chosen[k].value);
      rup.push_back(rel[k]);
      if (no_aerial_too) {
        lon2.push_back(grid.node(chosen_na[k].best).lon * kDeg);
        lat2.push_back(grid.node(chosen_na[k].best).lat * kDeg);
        key2.push_back(chosen_na[k].value);
      }
    }
    series(0, "longitude (deg)", lon, lon2, 0, 180, {0, 45, 90, 135, 180}, "%g", false, lon3);
    series(1, "latitude (deg)", lat, lat2, 0, 60, {0, 15, 30, 45, 60}, "%g", false, lat3);
    double kmax = 0;
    for (double v : key) kmax = std::max(kmax, v);
    for (double v : key2) kmax = std::max(kmax, v);
    kmax = std::ceil(kmax * 1.1);
    series(2, "C_key at the choice", key, key2, 0, kmax, {0, kmax / 4, kmax / 2, 3 * kmax / 4, kmax}, "%.3g", false);
    double lowest = *std::min_element(rup.begin(), rup.end());
    for (const auto& t : tracked) lowest = std::min(lowest, *std::min_element(t.begin(), t.end()));
    const double rlo = std::clamp(std::floor(lowest * 20.0) / 20.0, 0.85, 0.9);  // lower values are clipped
    std::vector<double> rt;
    for (double y = rlo; y <= 1.0 + 1e-9; y += (1.0 - rlo) / 4.0) rt.push_back(y);
    series(3, "value / step maximum", rup, {}, rlo, 1.0, rt, "%.3g", true);
    {
      const Rect r{90, static_cast<double>(top + 3 * (panel_h + gap)), 760, static_cast<double>(panel_h)};
      const Axes a{r, x0, x1, rlo, 1.0, false};
      const double colours[6][3] = {{0.85, 0.1, 0.1},  {0.1, 0.6, 0.2}, {0.6, 0.2, 0.7},
                                    {0.55, 0.35, 0.1}, {0.2, 0.7, 0.8}, {0.5, 0.5, 0.5}};
      for (std::size_t m = 0; m < std::min<std::size_t>(6, tracked.size()); ++m) {
        polyline(fig, a, xs, tracked[m], colours[m][0], colours[m][1], colours[m][2], 1.3, 0.9);
        const double ly2 = r.y + 8 + 17 * m;
        marker(fig, 870, ly2, 3, colours[m][0], colours[m][1], colours[m][2], false);
        label(fig, 880, ly2,
              "(" + fmt("%.0f", grid.node(centres[m]).lon * kDeg) + ", " +
                  fmt("%.0f", grid.node(centres[m]).lat * kDeg) + ")",
              11);
      }
      label(fig, 865, r.y - 8, "visited optima:", 11);
      label(fig, 865, r.y + 17 * std::min<std::size_t>(6, tracked.size()) + 14, "blue: runner-up", 11);
      label(fig, 865, r.y + 17 * std::min<std::size_t>(6, tracked.size()) + 30,
            "(clipped below " + fmt("%.2f", rlo) + ")", 11);
    }
    // legend
    const double lx = 870, ly = top + 10;
    marker(fig, lx, ly, 3, 0.1, 0.3, 0.8, false);
    label(fig, lx + 10, ly, "default C_key", 12);
    if (no_aerial_too) {
      marker(fig, lx, ly + 20, 3, 0.85, 0.45, 0.1, false);
      label(fig, lx + 10, ly + 20, "alpha = 1", 12);
      label(fig, lx + 10, ly + 36, "(no aerial term)", 12);
    }
    label(fig, lx - 5, ly + 60, "dashed: preset", 12);
    label(fig, lx - 5, ly + 78, "red: jump > " + fmt("%g", jump_deg) + " deg", 12);
    if (!dp_node.empty()) {
      cairo_set_source_rgb(fig.cr(), 0.1, 0.6, 0.2);
      cairo_set_line_width(fig.cr(), 2.2);
      cairo_move_to(fig.cr(), lx - 6, ly + 100);
      cairo_line_to(fig.cr(), lx + 6, ly + 100);
      cairo_stroke(fig.cr());
      label(fig, lx + 10, ly + 100, "DP, " + fmt("%g", dp_step_deg) + " deg/step", 12);
    }
    fig.writePng(out / ("sweep_" + name + ".png"));
    if (!figure_dir.empty()) fig.writePng(fs::path(figure_dir) / ("sweep_" + name + ".png"));
  }
  // Figure 2: the landscapes at the two sides of a jump, each on its own scale, with both
  // sides' choices marked (star: this side's choice, white circle: the other side's).
  auto drawPair = [&](int k, const std::string& suffix) {
    const Choice& P = chosen[k - 1];
    const Choice& Q = chosen[k];
    const double cw = 820, chh = cw * grid.lat_count / grid.lon_count;
    Figure fig(1000, static_cast<int>(2 * chh + 210));
    for (int side = 0; side < 2; ++side) {
      const Choice& c = side ? Q : P;
      const Choice& o = side ? P : Q;
      const double s = scales[side ? k : k - 1];
      const auto [lo, hi] = std::minmax_element(c.slice.begin(), c.slice.end());
      const Rect r{80, 45 + side * (chh + 85), cw, chh};
      const Axes a =
          drawLandscape(fig, r, grid, c.slice, *lo, *hi,
                        "opacity " + fmt("%.4g", preset_layer_opacity * s) + " (scale " + fmt("%.3g", s) +
                            "): choice (" + fmt("%.1f", grid.node(c.best).lon * kDeg) + ", " +
                            fmt("%.1f", grid.node(c.best).lat * kDeg) + ") C_key " + fmt("%.4g", c.value) +
                            "; other side's choice here: " + fmt("%.3f", c.slice[o.best] / c.value) + " of it");
      drawColourBar(fig, {r.x + r.w + 22, r.y, 16, r.h}, *lo, *hi, "C_key");
      const LonLat cb = grid.node(c.best), ob = grid.node(o.best);
      marker(fig, a.px(ob.lon * kDeg), a.py(ob.lat * kDeg), 6, 1, 1, 1);
      star(fig, a.px(cb.lon * kDeg), a.py(cb.lat * kDeg), 11, 1.0, 0.2, 0.9);
    }
    fig.writePng(out / ("sweep_" + name + suffix + ".png"));
    if (!figure_dir.empty()) fig.writePng(fs::path(figure_dir) / ("sweep_" + name + suffix + ".png"));
  };
  drawPair(largest, "_jump");
  if (tie_like > 0 && tie_like != largest) drawPair(tie_like, "_tie");
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
