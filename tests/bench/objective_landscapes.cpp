// Key-light objective landscapes (docs/objectives.md "Measured landscapes"): for each
// shared volume, the key-light slice under the literal and the default readings
// (KeyObjectiveOptions::literal() and ::defaults()), one landscape PNG per term with the
// term's own argmax marked, a contact sheet of them, renders of the headlight and the two
// optima, and one JSON line per volume with both optima, every term at each optimum, how
// much each term varies over the slice, and the run time.
//
// --evaluator picks how a node is scored: "simplified" (default) is searchKeyLight in
// SearchMode::Simplified, i.e. the section-5 SimplifiedEvaluator (normal table, depth-
// buffer shadow march, interpolated aerial terms); "interpolated" is evaluateKeyLight
// (key_objective.cpp) on Ill interpolated from the 8 basis directions; "accurate"
// (also --accurate) is evaluateKeyLight on one light volume per node, as searchKeyLight's
// Accurate branch does. For the last two, Ill is computed once per node for both readings
// and search_s is their common time.
//
// Contact sheet landscapes_NAME.png: 2 rows x 4 columns of writeLandscapePng pictures,
// row 0 = literal, row 1 = default; columns C_local, C_shadow, C_aerial, C_key; 6 px grey
// gaps. renders_NAME.png: headlight | key at the literal optimum | key at the default
// optimum, 256x256 each, 6 px grey gaps (no text).
//
// JSON line per volume, under readings.{literal,default}: optimum (argmax of C_key, lon
// and lat in degrees), at_optimum / at_headlight / at_other_optimum (every term of that
// reading there), terms.T.{min, max, range = max - min, range_share = range / max(|min|,
// |max|), quantiles over the distinct directions, argmax}, shadow_pairs {min, max} over
// the slice, search_s; render_proxies (relief, relief_relative, dark_share; see
// proxies()) per render; time_s.
// NAME_slices.json beside the pictures holds every term's whole slice per reading.

#include <keylight/planner/key_search.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/planner/view_context.h>
#include <keylight/plot/landscape_image.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/image_io.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace keylight;
using keylight::bench::Picture;
using keylight::bench::readPicture;
using keylight::bench::writeSheet;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
const std::array<const char*, 4> kTerms = {"local", "shadow", "aerial", "key"};

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double termOf(const KeyLightTerms& t, int k) {
  switch (k) {
    case 0:
      return t.local;
    case 1:
      return t.shadow;
    case 2:
      return t.aerial;
    default:
      return t.key;
  }
}

std::vector<float> termSlice(const KeySlice& slice, int k) {
  std::vector<float> v(slice.terms.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(termOf(slice.terms[i], k));
  return v;
}

nlohmann::json direction(const SphericalGrid& grid, int index) {
  const LonLat d = grid.node(index);
  return {{"index", index}, {"lon_deg", d.lon * kDeg}, {"lat_deg", d.lat * kDeg}};
}

// Quantiles of a slice over its distinct directions: the pole row (latitude 0) holds
// lon_count copies of the headlight, counted once here.
nlohmann::json quantiles(const SphericalGrid& grid, const std::vector<float>& v) {
  std::vector<float> d;
  for (int i = 0; i < grid.size(); ++i)
    if (!(grid.lat_min == 0.0 && grid.latIndex(i) == 0 && grid.lonIndex(i) > 0)) d.push_back(v[i]);
  std::sort(d.begin(), d.end());
  auto q = [&](double f) { return d[static_cast<std::size_t>(std::lround(f * (d.size() - 1)))]; };
  return {{"p05", q(0.05)}, {"p25", q(0.25)}, {"p50", q(0.5)},
          {"p75", q(0.75)}, {"p95", q(0.95)}, {"directions", d.size()}};
}

nlohmann::json termsJson(const KeyLightTerms& t) {
  return {{"local", t.local},
          {"shadow", t.shadow},
          {"aerial", t.aerial},
          {"key", t.key},
          {"shadow_pairs", t.shadow_pairs},
          {"aerial_pixels", t.aerial_pixels}};
}

// Two proxies of docs/objectives.md, "Objective-free proxies" that do not use the objective, on a rendered frame:
// relief = mean image-space gradient of the displayed luminance (Rec. 709 Y of the linear
// colour over black) over foreground pixels (opacity >= 0.5) whose dominant normal has
// |n . v| >= 0.3; dark = share of foreground pixels whose lighting Ill * ratio (the
// visibility-weighted means the renderer reports) is below 0.1 of full key illumination;
// relief_relative = relief / mean displayed luminance over the same pixels (a Weber-like
// contrast, so that a darker image does not score lower only for being darker).
nlohmann::json proxies(const RenderResult& r, const Camera& camera) {
  const int W = r.width, H = r.height;
  auto fg = [&](int x, int y) { return x >= 0 && y >= 0 && x < W && y < H && r.opacity[y * W + x] >= 0.5f; };
  auto lum = [&](int x, int y) {
    const glm::vec4& c = r.rgba[y * W + x];
    return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
  };
  double grad_sum = 0.0, lum_sum = 0.0;
  long relief_n = 0, fg_n = 0, dark_n = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (!fg(x, y)) continue;
      const std::size_t p = static_cast<std::size_t>(y) * W + x;
      ++fg_n;
      if (static_cast<double>(r.illuminance[p]) * r.ratio[p] < 0.1) ++dark_n;
      const glm::dvec3 n(r.normal[p]);
      if (glm::dot(n, n) <= 0.0) continue;
      const Ray ray = pixelRay(camera, W, H, x + 0.5, y + 0.5);
      if (std::abs(glm::dot(glm::normalize(n), ray.direction)) < 0.3) continue;
      if (!fg(x - 1, y) || !fg(x + 1, y) || !fg(x, y - 1) || !fg(x, y + 1)) continue;
      grad_sum += std::hypot(0.5 * (lum(x + 1, y) - lum(x - 1, y)), 0.5 * (lum(x, y + 1) - lum(x, y - 1)));
      lum_sum += lum(x, y);
      ++relief_n;
    }
  return {{"relief", relief_n ? grad_sum / relief_n : 0.0},
          {"relief_relative", lum_sum > 0.0 ? grad_sum / lum_sum : 0.0},
          {"dark_share", fg_n ? double(dark_n) / fg_n : 0.0},
          {"foreground_pixels", fg_n}};
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Key-light objective landscapes, literal vs default readings"};
  std::string data_dir = bench::dataDir();
  std::vector<std::string> names = {"neghip",   "engine",        "cthead",  "boston_teapot",
                                    "aneurism", "chest_ct_lidc", "mrbrain", "mri_head_ch2"};
  int n = 5, threads = 2, view_size = 128, render_size = 256, cell = 6;
  bool accurate = false;
  std::string evaluator = "simplified";
  std::string out_dir = "bench-out/landscapes";
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volumes", names, "volume names (comma-separated)")->delimiter(',');
  app.add_option("--n", n, "key grid step pi/2^n");
  app.add_option("--evaluator", evaluator,
                 "simplified: searchKeyLight(SearchMode::Simplified), the section-5 SimplifiedEvaluator; "
                 "interpolated: evaluateKeyLight on Ill interpolated from the 8 basis directions; "
                 "accurate: evaluateKeyLight on one light volume per candidate")
      ->check(CLI::IsMember({"simplified", "interpolated", "accurate"}));
  app.add_flag("--accurate", accurate, "same as --evaluator accurate");
  std::string basis_layout = basisLayoutName(kDefaultBasisLayout);
  app.add_option("--basis", basis_layout, "basis layout of the simplified and interpolated evaluators")
      ->check(CLI::IsMember({"paper-mean", "two-rings"}));
  app.add_option("--threads", threads);
  app.add_option("--view", view_size, "planner view size (pixels, square)");
  app.add_option("--render", render_size, "render size (pixels, square)");
  app.add_option("--cell", cell, "landscape cell size (pixels)");
  app.add_option("--out", out_dir, "output folder");
  CLI11_PARSE(app, argc, argv);
  if (accurate) evaluator = "accurate";
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  fs::create_directories(out_dir);
  const fs::path out(out_dir);

  for (const auto& name : names) {
    const fs::path volume_file = bench::findSharedVolume(data_dir, name);
    if (volume_file.empty()) {
      std::cerr << "no volume " << name << " in " << data_dir << "\n";
      return 1;
    }
    const auto t0 = Clock::now();
    const Volume volume = readVolume(volume_file);
    const TransferFunction tf = loadTransferFunction(fs::path(data_dir) / "tf" / (name + ".json"));
    const ClassifiedVolume cv = classifyVolume(volume, tf);
    const ExtinctionGrid extinction = buildExtinctionGrid(cv, 128);
    const Camera camera = frameVolume(volume, 30.0, 30.0, 20.0);
    const auto t1 = Clock::now();
    const ViewContext view = makeViewContext(cv, camera, ViewContextSettings{view_size, view_size, 0.5, 1.5});
    const LightingModel model{&extinction, kDefaultConeAperture, kDefaultLookupOffsetCells};
    const SphericalGrid grid = keyLightGrid(n);
    const auto t2 = Clock::now();

    struct Reading {
      const char* name;
      KeyObjectiveOptions options;
      KeySlice slice;
    };
    std::array<Reading, 2> readings = {Reading{"literal", KeyObjectiveOptions::literal(), {}},
                                       Reading{"default", KeyObjectiveOptions::defaults(), {}}};
    if (evaluator == "simplified") {
      // The library's search as the planner runs it; one basis (13 light volumes) for both.
      const BasisIlluminance basis = basisIlluminance(view, model, basisLayoutFromName(basis_layout));
      for (auto& r : readings)
        r.slice = searchKeyLight(view, model, grid, r.options, SearchMode::Simplified, {}, &basis);
    } else {
      // evaluateKeyLight per node (key_objective.cpp), with Ill interpolated from the basis
      // or from one light volume per node (searchKeyLight's Accurate branch), computed once
      // per node for both readings.
      const auto start = Clock::now();
      BasisIlluminance basis;
      if (evaluator == "interpolated") basis = basisIlluminance(view, model, basisLayoutFromName(basis_layout));
      for (auto& r : readings) {
        r.slice.grid = grid;
        r.slice.value.assign(grid.size(), 0.0f);
        r.slice.terms.assign(grid.size(), KeyLightTerms{});
      }
      tbb::parallel_for(0, grid.size(), [&](int i) {
        const glm::dvec3 to_light = grid.worldVector(i, view.frame);
        const std::vector<float> ill = evaluator == "accurate" ? accurateIlluminance(view, model, to_light)
                                                               : interpolatedIlluminance(basis, grid.node(i));
        for (auto& r : readings) {
          r.slice.terms[i] = evaluateKeyLight(view, ill, to_light, r.options);
          r.slice.value[i] = static_cast<float>(r.slice.terms[i].key);
        }
      });
      for (auto& r : readings) {
        r.slice.best = argmax(r.slice.value).index;
        r.slice.seconds = seconds(start, Clock::now());  // both readings together
      }
    }
    nlohmann::json jr = nlohmann::json::object();
    nlohmann::json slices = {{"volume", name},
                             {"mode", evaluator},
                             {"lon_count", grid.lon_count},
                             {"lat_count", grid.lat_count},
                             {"step_deg", grid.step * kDeg},
                             {"layout", "value[lat_index * lon_count + lon_index]"}};
    std::vector<Picture> landscape_cells;
    for (auto& r : readings) {
      for (int k = 0; k < 4; ++k) slices[r.name][kTerms[k]] = termSlice(r.slice, k);
      std::vector<int> pairs;
      for (const auto& t : r.slice.terms) pairs.push_back(t.shadow_pairs);
      slices[r.name]["shadow_pairs"] = pairs;
      nlohmann::json terms = nlohmann::json::object();
      for (int k = 0; k < 4; ++k) {
        const std::vector<float> v = termSlice(r.slice, k);
        const GridArgmax am = argmax(v);
        const fs::path png = out / (name + "_" + r.name + "_" + kTerms[k] + ".png");
        writeLandscapePng(png, grid, v, am.index, cell);
        landscape_cells.push_back(readPicture(png));
        const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
        const double scale = std::max(std::abs(*lo), std::abs(*hi));
        terms[kTerms[k]] = {{"min", *lo},
                            {"max", *hi},
                            {"range", *hi - *lo},
                            {"range_share", scale > 0.0 ? (*hi - *lo) / scale : 0.0},
                            {"quantiles", quantiles(grid, v)},
                            {"argmax", direction(grid, am.index)}};
      }
      int pairs_min = r.slice.terms[0].shadow_pairs, pairs_max = pairs_min;
      for (const auto& t : r.slice.terms)
        pairs_min = std::min(pairs_min, t.shadow_pairs), pairs_max = std::max(pairs_max, t.shadow_pairs);
      jr[r.name] = {{"optimum", direction(grid, r.slice.best)},
                    {"shadow_pairs", {{"min", pairs_min}, {"max", pairs_max}}},
                    {"at_optimum", termsJson(r.slice.terms[r.slice.best])},
                    {"at_headlight", termsJson(r.slice.terms[0])},
                    {"terms", terms},
                    {"search_s", r.slice.seconds}};
    }
    // Each reading scored at the other's optimum.
    jr["literal"]["at_other_optimum"] = termsJson(readings[0].slice.terms[readings[1].slice.best]);
    jr["default"]["at_other_optimum"] = termsJson(readings[1].slice.terms[readings[0].slice.best]);
    writeSheet(out / ("landscapes_" + name + ".png"), landscape_cells, 2, 4, 6);
    {
      std::ofstream f(out / (name + "_slices.json"));
      f << slices.dump() << "\n";
    }
    const auto t3 = Clock::now();

    // Renders: headlight, key at the literal optimum, key at the default optimum.
    RayCastSettings rs;
    rs.width = rs.height = render_size;
    rs.sample_step = 0.5;
    const LightingSettings lighting;
    const std::array<std::pair<const char*, LonLat>, 3> lights = {
        std::pair<const char*, LonLat>{"headlight", LonLat{0.0, 0.0}},
        {"literal", grid.node(readings[0].slice.best)},
        {"default", grid.node(readings[1].slice.best)}};
    std::vector<Picture> render_cells;
    nlohmann::json jp = nlohmann::json::object();
    for (const auto& [label, dir] : lights) {
      const RenderResult image = renderFrame(cv, extinction, camera, {Light{dir, 1.0, LightRole::Key}}, rs, lighting);
      const fs::path png = out / (name + "_render_" + label + ".png");
      writePng(png, image, rs.background);
      render_cells.push_back(readPicture(png));
      jp[label] = proxies(image, camera);
    }
    writeSheet(out / ("renders_" + name + ".png"), render_cells, 1, 3, 6);
    const auto t4 = Clock::now();

    const nlohmann::json line = {
        {"volume", name},
        {"grid",
         {{"n", n}, {"lon_count", grid.lon_count}, {"lat_count", grid.lat_count}, {"step_deg", grid.step * kDeg}}},
        {"mode", evaluator},
        {"view", view_size},
        {"camera", {{"view_angle_deg", 30}, {"azimuth_deg", 30}, {"elevation_deg", 20}}},
        {"readings", jr},
        {"render_proxies", jp},
        {"time_s",
         {{"prepare", seconds(t0, t1)},
          {"view_context", seconds(t1, t2)},
          {"searches", seconds(t2, t3)},
          {"renders", seconds(t3, t4)},
          {"total", seconds(t0, t4)}}},
        {"threads", threads}};
    std::cout << line.dump() << std::endl;
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
