// Per-frame planning time broken down as the paper's Table 1 (docs/benchmarks.md):
// key, fill and detail lights with the simplified planner, and the final 512x512
// rendering with the planned rig, for each shared 256-class volume; medians of --repeats.

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/key_search.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <numbers>

namespace fs = std::filesystem;
using namespace keylight;
using Clock = std::chrono::steady_clock;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Keylight planning speed (Table 1)"};
  std::string data_dir = std::getenv("KEYLIGHT_DATA_DIR") ? std::getenv("KEYLIGHT_DATA_DIR") : "../shared/data";
  std::vector<std::string> names = {"engine", "aneurism", "boston_teapot", "cthead", "chest_ct_lidc", "mrbrain"};
  int repeats = 3, threads = 2, key_n = 7, accessory_n = 5, view_size = 128, image = 512;
  app.add_option("--data", data_dir);
  app.add_option("--volumes", names)->delimiter(',');
  app.add_option("--repeats", repeats);
  app.add_option("--threads", threads);
  app.add_option("--key-n", key_n);
  app.add_option("--accessory-n", accessory_n);
  app.add_option("--view-size", view_size);
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);

  for (const auto& name : names) {
    fs::path file;
    for (const auto& e : fs::directory_iterator(data_dir))
      if (e.path().extension() == ".nrrd" && e.path().filename().string().rfind(name + "_", 0) == 0) file = e.path();
    const Volume volume = readVolume(file);
    const ClassifiedVolume cv = classifyVolume(volume, loadTransferFunction(fs::path(data_dir) / "tf" / (name + ".json")));
    const ExtinctionGrid grid = buildExtinctionGrid(cv, 128);
    const Camera camera = frameVolume(volume, 30.0, 30.0, 20.0);
    const LightingModel model{&grid, std::numbers::pi / 3, 2.0};
    const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
    std::vector<double> view_s, basis_s, key_s, fill_s, detail_s, render_s, total_s;
    std::vector<Light> rig;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      const ViewContext view = makeViewContext(cv, camera, ViewContextSettings{view_size, view_size, 0.5, 1.5});
      view_s.push_back(since(t0));
      auto t = Clock::now();
      const BasisIlluminance basis = basisIlluminance(view, model);
      basis_s.push_back(since(t));
      t = Clock::now();
      const KeySlice slice = searchKeyLight(view, model, keyLightGrid(key_n), options, SearchMode::Simplified, {}, &basis);
      key_s.push_back(since(t));
      const Light key{slice.grid.node(slice.best), 1.0, LightRole::Key};
      AccessoryOptions accessory;
      accessory.local = options.local;
      const AccessoryResult acc = planAccessoryLightsSimplified(view, basis, key, accessoryLightGrid(accessory_n), accessory);
      fill_s.push_back(acc.fill_seconds);
      detail_s.push_back(acc.detail_seconds);
      total_s.push_back(since(t0));
      rig = {key};
      for (const auto& f : acc.fills) rig.push_back(f.light);
      for (const auto& d : acc.details) rig.push_back(d.light);
      RayCastSettings rs;
      rs.width = rs.height = image;
      t = Clock::now();
      renderFrame(cv, grid, camera, rig, rs, LightingSettings{});
      render_s.push_back(since(t));
    }
    const nlohmann::json row = {
        {"volume", name}, {"repeats", repeats}, {"threads", threads}, {"key_n", key_n}, {"accessory_n", accessory_n},
        {"view_size", view_size}, {"view_s", median(view_s)}, {"basis_s", median(basis_s)}, {"key_s", median(key_s)},
        {"fill_s", median(fill_s)}, {"detail_s", median(detail_s)}, {"plan_total_s", median(total_s)},
        {"render_512_s", median(render_s)}, {"lights", rig.size()}};
    std::cout << row.dump() << std::endl;
  }
  return 0;
}
