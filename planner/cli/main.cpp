// keylight: the command-line program. Thin glue: it parses arguments, calls the
// libraries, reports progress and errors, and holds no algorithm.

#include <keylight/render/atomic_file.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/image_io.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace keylight;

namespace {

// Checks before any expensive work that an output can be written where asked.
void checkOutputPath(const fs::path& file, const std::vector<std::string>& extensions) {
  const fs::path folder = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw std::runtime_error(file.string() + ": cannot write: folder " + folder.string() + " does not exist");
  if (fs::is_directory(file, ec)) throw std::runtime_error(file.string() + ": cannot write: it is a folder");
  std::string ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  bool known = false;
  for (const auto& e : extensions) known = known || ext == e;
  if (!known) {
    std::string list;
    for (const auto& e : extensions) list += (list.empty() ? "" : ", ") + e;
    throw std::runtime_error(file.string() + ": unsupported output extension (use " + list + ")");
  }
}

struct RenderOptions {
  std::string scene;
  std::string output;
  std::string exr;
  std::string preset;
  std::string rig;
  std::vector<std::string> lights;
  int threads = 0;
  bool quiet = false;
};

int runRender(const RenderOptions& opt) {
  using Clock = std::chrono::steady_clock;
  checkOutputPath(opt.output, {".png"});
  if (!opt.exr.empty()) checkOutputPath(opt.exr, {".exr"});

  const auto t_start = Clock::now();
  Scene scene = loadScene(opt.scene);
  if (!opt.preset.empty()) {
    try {
      scene.lights = lightPreset(opt.preset);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("--preset: ") + e.what());
    }
  }
  if (!opt.rig.empty()) scene.lights = loadRig(opt.rig);
  if (!opt.lights.empty()) {
    scene.lights.clear();
    for (const auto& spec : opt.lights) {
      try {
        scene.lights.push_back(parseLightSpec(spec));
      } catch (const std::invalid_argument& e) {
        throw std::runtime_error(e.what());
      }
    }
  }
  if (scene.lights.empty()) scene.lights = lightPreset("headlight");

  const Volume volume = readVolume(scene.volume_path);
  const auto t_read = Clock::now();
  ClassifiedVolume classified;
  try {
    classified = classifyVolume(volume, scene.transfer_function);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(scene.volume_path.string() + ": " + e.what());
  }
  const ExtinctionGrid extinction = buildExtinctionGrid(classified, scene.lighting.light_volume_resolution);
  const auto t_prep = Clock::now();

  const Camera camera = sceneCamera(scene, volume);
  FrameTimings timings;
  RenderResult image;
  try {
    image = renderFrame(classified, extinction, camera, scene.lights, scene.render, scene.lighting, &timings);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(opt.scene + ": " + e.what());
  }
  // Both outputs or neither: the EXR first, and if the PNG then fails, the EXR goes too.
  if (!opt.exr.empty()) writeExr(opt.exr, image);
  try {
    writePng(opt.output, image, scene.render.background);
  } catch (...) {
    if (!opt.exr.empty()) removeQuietly(opt.exr);
    throw;
  }

  if (!opt.quiet) {
    auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    std::fprintf(stderr,
                 "keylight: %s (%dx%d, %zu lights): read %.0f ms, classify %.0f ms, light volumes %.0f ms, "
                 "ray cast %.0f ms\n",
                 opt.output.c_str(), image.width, image.height, scene.lights.size(), ms(t_start, t_read),
                 ms(t_read, t_prep), timings.light_volumes_s * 1e3, timings.ray_cast_s * 1e3);
  }
  return 0;
}

int runInfo(const std::string& file, int bins) {
  const Volume volume = readVolume(file);
  std::cout << describeVolume(volume, file, bins);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Keylight: automatic lighting design for direct volume rendering (Wang & Kaufman 2013)"};
  app.require_subcommand(1);
  int threads = 0;
  app.add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));

  RenderOptions render;
  auto* render_cmd = app.add_subcommand("render", "render a scene to PNG (and EXR)");
  render_cmd->add_option("scene", render.scene, "scene JSON file")->required();
  render_cmd->add_option("-o,--output", render.output, "output PNG")->required();
  render_cmd->add_option("--exr", render.exr, "also write a float EXR with depth, illuminance, ratio, normal, opacity");
  render_cmd->add_option("--preset", render.preset, "light rig preset: headlight, lightkit, four, butterfly");
  render_cmd->add_option("--rig", render.rig, "light rig JSON file ({\"lights\": [...]})");
  render_cmd->add_option("--light", render.lights, "a light as lon,lat,intensity[,role] (degrees; role key|fill|detail)");
  render_cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));
  render_cmd->add_flag("-q,--quiet", render.quiet, "no timing line");

  std::string info_file;
  int bins = 16;
  auto* info_cmd = app.add_subcommand("info", "print a volume's size, type, spacing, range and histogram");
  info_cmd->add_option("volume", info_file, "NRRD or MetaImage file")->required();
  info_cmd->add_option("--bins", bins, "histogram bins")->check(CLI::Range(1, 256));

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other error; usage errors exit 2.
    std::fprintf(stderr, "keylight: error: %s (see keylight --help)\n", e.what());
    return 2;
  }

  std::optional<tbb::global_control> thread_limit;
  if (threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
  try {
    if (*render_cmd) return runRender(render);
    if (*info_cmd) return runInfo(info_file, bins);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "keylight: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
