// Renderer benchmark (docs/benchmarks.md): for each shared 256-class volume, median
// times of light-volume construction and ray casting at 512x512 for a shadowed oblique
// key light, a shadowed headlight, and a headlight without a light volume. Writes one
// JSON object per volume (and the camera it used, so the VTK peer can use the same).

#include <keylight/render/classified_volume.h>
#include <keylight/render/image_io.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include "bench_support.h"

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>

namespace fs = std::filesystem;
using namespace keylight;
using Clock = std::chrono::steady_clock;

namespace {

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Keylight renderer benchmark"};
  std::string data_dir = keylight::bench::dataDir();
  std::vector<std::string> names = {"engine", "aneurism", "boston_teapot", "cthead", "chest_ct_lidc", "mrbrain"};
  int size = 512, repeats = 7, threads = 2, resolution = 128;
  double step = 1.0, aperture_deg = 60.0;
  std::string out_dir = "bench-out";
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volumes", names, "volume name prefixes")->delimiter(',');
  app.add_option("--size", size);
  app.add_option("--repeats", repeats);
  app.add_option("--threads", threads);
  app.add_option("--step", step, "sample step in voxels");
  app.add_option("--light-volume", resolution);
  app.add_option("--aperture", aperture_deg);
  app.add_option("--out", out_dir, "folder for cameras, images and results");
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  fs::create_directories(out_dir);

  for (const auto& name : names) {
    const fs::path volume_file = bench::findSharedVolume(data_dir, name);
    if (volume_file.empty()) {
      std::cerr << "no volume " << name << " in " << data_dir << "\n";
      return 1;
    }
    const auto t0 = Clock::now();
    const Volume volume = readVolume(volume_file);
    const auto t1 = Clock::now();
    const TransferFunction tf = loadTransferFunction(fs::path(data_dir) / "tf" / (name + ".json"));
    const ClassifiedVolume cv = classifyVolume(volume, tf);
    const auto t2 = Clock::now();
    const ExtinctionGrid grid = buildExtinctionGrid(cv, resolution);
    const auto t3 = Clock::now();

    const Camera camera = frameVolume(volume, 30.0, 0.0, 0.0, 1.0 / 1.1);
    std::ofstream(fs::path(out_dir) / (name + "-camera.json")) << cameraToJson(camera).dump(1);
    RayCastSettings rs;
    rs.width = rs.height = size;
    rs.sample_step = step;
    const double aperture = aperture_deg * std::numbers::pi / 180.0;

    struct Case {
      const char* label;
      Light light;
      bool shadows;
    };
    const std::vector<Case> cases = {
        {"key_shadowed",
         {{135.0 * std::numbers::pi / 180.0, 45.0 * std::numbers::pi / 180.0}, 1.0, LightRole::Key},
         true},
        {"headlight_shadowed", lightPreset("headlight")[0], true},
        {"headlight_unshadowed", lightPreset("headlight")[0], false}};
    nlohmann::json result = {{"volume", name},
                             {"size", size},
                             {"threads", threads},
                             {"step", step},
                             {"light_volume", grid.dims.x},
                             {"aperture_deg", aperture_deg},
                             {"repeats", repeats},
                             {"read_s", seconds(t0, t1)},
                             {"classify_s", seconds(t1, t2)},
                             {"extinction_grid_s", seconds(t2, t3)}};
    for (const auto& c : cases) {
      std::vector<double> lv_times, cast_times;
      RenderResult image;
      for (int r = 0; r < repeats; ++r) {
        const auto a = Clock::now();
        LightVolume lv;
        if (c.shadows) lv = buildLightVolume(grid, worldLightDirection(camera, c.light.direction), aperture);
        const auto b = Clock::now();
        image = renderVolume(cv, camera, {{c.light, c.shadows ? &lv : nullptr}}, rs, LightingSettings{});
        const auto e = Clock::now();
        lv_times.push_back(seconds(a, b));
        cast_times.push_back(seconds(b, e));
      }
      writePng(fs::path(out_dir) / (name + "-" + c.label + ".png"), image, glm::dvec3(0.0));
      result[c.label] = {{"light_volume_median_s", median(lv_times)},
                         {"ray_cast_median_s", median(cast_times)},
                         {"total_median_s", median(lv_times) + median(cast_times)}};
    }
    std::cout << result.dump() << std::endl;
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
