// keylight: the command-line program. Thin glue: it parses arguments, calls the
// libraries, reports progress and errors, and holds no algorithm.

#include <keylight/plot/overlay.h>
#include <keylight/render/atomic_file.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/command_files.h>
#include <keylight/render/image_io.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/lights.h>
#include <keylight/render/memory_budget.h>
#include <keylight/render/renderer.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <keylight/planner/accessory_lights.h>
#include <keylight/planner/key_search.h>
#include <keylight/planner/scene_budget.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/planner/view_context.h>
#include <keylight/planner/view_phases.h>
#include <keylight/planner/view_plan.h>
#include <keylight/plot/landscape_image.h>

#include "commands.h"
#include "launch.h"

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace keylight;
using keylight::cli::PlanFlags;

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
  bool overlay = false, overlay_grids = false;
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
  if (!opt.lights.empty()) checkRig(scene.lights, "--light");
  if (scene.lights.empty()) scene.lights = lightPreset("headlight");
  CommandFiles files;
  files.addScene(scene);
  files.addInput(opt.rig, "the rig");
  files.addOutput(opt.output, "-o");
  files.addOutput(opt.exr, "--exr");
  files.check();

  const Volume volume = readVolume(scene.volume_path);
  checkSampling(volume, scene.render, opt.scene);
  const Camera camera = sceneCamera(scene, volume);
  // Only the slice-major copies of tau that this rig's light volumes sweep along.
  std::vector<glm::dvec3> to_lights;
  for (const Light& light : scene.lights) to_lights.push_back(worldLightDirection(camera, light.direction));
  const SweepAxes axes = sweepAxesOf(to_lights);
  checkMemory(opt.scene, frameMemoryEstimate(volume, scene, lightVolumeCount(scene.lights), axes),
              "lower the scene's light_volume.resolution or image size");
  const auto t_read = Clock::now();
  ClassifiedVolume classified;
  try {
    classified = classifyVolume(volume, scene.transfer_function);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(scene.volume_path.string() + ": " + e.what());
  }
  const auto t_classified = Clock::now();
  const ExtinctionGrid extinction = buildExtinctionGrid(classified, scene.lighting.light_volume_resolution, axes);
  const auto t_prep = Clock::now();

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
    std::vector<std::uint8_t> rgb = toSrgb8(image, scene.render.background);
    if (opt.overlay || opt.overlay_grids) {
      OverlayOptions overlay;
      overlay.show_key_grid = overlay.show_accessory_grid = opt.overlay_grids;
      drawLightOverlay(rgb, image.width, image.height, scene.lights, overlay);
    }
    writeImage8(opt.output, image.width, image.height, 3, rgb);
  } catch (...) {
    if (!opt.exr.empty()) removeQuietly(opt.exr);
    throw;
  }

  if (!opt.quiet) {
    auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    std::fprintf(stderr,
                 "keylight: %s (%dx%d, %zu lights): read %.0f ms, classify %.0f ms, extinction grid %.0f ms, "
                 "light volumes %.0f ms, ray cast %.0f ms\n",
                 opt.output.c_str(), image.width, image.height, scene.lights.size(), ms(t_start, t_read),
                 ms(t_read, t_classified), ms(t_classified, t_prep), timings.light_volumes_s * 1e3,
                 timings.ray_cast_s * 1e3);
  }
  return 0;
}

struct PlanOptions {
  std::string scene;
  std::string output;
  std::string landscape;
  std::string slice;
  PlanFlags plan;
  // The planner's volume level: at most this many voxels per axis (0: twice the view).
  int plan_voxels = 0;
  bool quiet = false;
};

// Writes the key-light slice as raw little-endian float32 (latitude-major) plus a JSON
// header beside it (docs/file-formats.md "Objective slice").
void writeSlice(const std::string& prefix, const KeySlice& slice) {
  const fs::path raw = prefix + ".raw", header = prefix + ".json";
  writeFileAtomically(raw, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f || std::fwrite(slice.value.data(), sizeof(float), slice.value.size(), f) != slice.value.size()) {
      if (f) std::fclose(f);
      throw std::runtime_error(raw.string() + ": cannot write");
    }
    if (std::fclose(f) != 0) throw std::runtime_error(raw.string() + ": cannot write");
  });
  const SphericalGrid& g = slice.grid;
  const LonLat best = g.node(slice.best);
  const nlohmann::json j = {{"data_file", raw.filename().string()},
                            {"type", "float32"},
                            {"endian", "little"},
                            {"layout", "value[lat_index * lon_count + lon_index]"},
                            {"lon_count", g.lon_count},
                            {"lat_count", g.lat_count},
                            {"lon_min_deg", g.lon_min * 180.0 / 3.14159265358979323846},
                            {"lat_min_deg", g.lat_min * 180.0 / 3.14159265358979323846},
                            {"step_deg", g.step * 180.0 / 3.14159265358979323846},
                            {"optimum",
                             {{"index", slice.best},
                              {"longitude", best.lon * 180.0 / 3.14159265358979323846},
                              {"latitude", best.lat * 180.0 / 3.14159265358979323846},
                              {"value", slice.value[slice.best]}}}};
  try {
    writeFileAtomically(header, [&](const fs::path& tmp) {
      std::ofstream out(tmp);
      out << j.dump(1) << "\n";
      if (!out) throw std::runtime_error(header.string() + ": cannot write");
    });
  } catch (...) {
    removeQuietly(raw);
    throw;
  }
}

int runPlan(const PlanOptions& opt) {
  using Clock = std::chrono::steady_clock;
  checkOutputPath(opt.output, {".json"});
  if (!opt.landscape.empty()) checkOutputPath(opt.landscape, {".png"});
  if (!opt.slice.empty()) checkOutputPath(opt.slice + ".raw", {".raw"});
  PlanSettings settings = opt.plan.toSettings();
  settings.whole_slice = !opt.landscape.empty() || !opt.slice.empty();
  cli::validatePlanFlags(settings);
  const Scene scene = loadScene(opt.scene);
  CommandFiles files;
  files.addScene(scene);
  files.addOutput(opt.output, "-o");
  files.addOutput(opt.landscape, "--landscape");
  if (!opt.slice.empty()) {
    files.addOutput(opt.slice + ".raw", "--slice's data file");
    files.addOutput(opt.slice + ".json", "--slice's header");
  }
  files.check();
  const Volume volume = readVolume(scene.volume_path);
  checkSampling(volume, scene.render, opt.scene);
  // The planner's level of the volume (scene_budget.h): the plan reads nothing finer.
  const Volume level = plannerVolumeLevel(volume, settings.view_size, opt.plan_voxels);
  checkMemory(
      opt.scene,
      planMemoryEstimate(volume, level, scene.lighting.light_volume_resolution, settings.view_size, settings.phases),
      "lower the scene's light_volume.resolution or --view-size");
  ClassifiedVolume classified;
  try {
    classified = classifyVolume(level, scene.transfer_function);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(scene.volume_path.string() + ": " + e.what());
  }
  const Camera camera = sceneCamera(scene, volume);
  const PlannerScene planner_scene(scene, classified);
  // The extinction grids are the renderer's set-up too; they are built before the clock starts.
  planner_scene.extinction(planLightVolumeResolution(planner_scene, camera, settings));
  if (settings.mode == SearchMode::Simplified && settings.accurate_check > 0)
    planner_scene.extinction(checkLightVolumeResolution(scene.lighting.light_volume_resolution));

  const auto t0 = Clock::now();
  auto last_report = std::make_shared<std::atomic<long long>>(0);
  const ProgressCallback progress = [&, last_report](int done, int total) {
    if (opt.quiet) return;
    const long long now = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count();
    long long last = last_report->load();
    if (done != total && now - last < 1000) return;
    if (!last_report->compare_exchange_strong(last, now)) return;
    const double eta = done > 0 ? (now / 1000.0) * (total - done) / done : 0.0;
    std::fprintf(stderr, "\rkeylight: key light %d/%d candidates, ETA %.0f s   %s", done, total, eta,
                 done == total ? "\n" : "");
  };
  const ViewPlan plan = planView(planner_scene, camera, settings, progress);
  const KeySlice& slice = plan.slice;
  const AccessoryResult& accessories = plan.accessories;
  // All outputs or none: if one fails, the ones this run already wrote go again.
  std::vector<fs::path> written;
  try {
    writeFileAtomically(opt.output, [&](const fs::path& tmp) {
      std::ofstream out(tmp);
      out << rigToJson(plan.rig()).dump(1) << "\n";
      if (!out) throw std::runtime_error(opt.output + ": cannot write");
    });
    written.push_back(opt.output);
    if (!opt.landscape.empty()) {
      writeLandscapePng(opt.landscape, slice.grid, slice.value, slice.best);
      written.push_back(opt.landscape);
    }
    if (!opt.slice.empty()) writeSlice(opt.slice, slice);  // both files or neither
  } catch (...) {
    for (const fs::path& file : written) removeQuietly(file);
    throw;
  }

  const KeyLightTerms& t = plan.key_terms;
  const KeyObjectiveOptions options = settings.objectiveOptions();
  constexpr double deg = 180.0 / std::numbers::pi;
  std::printf(
      "key light: longitude %.1f, latitude %.1f (C_key %.4g = C_local %.4g x (%.2f C_shadow %.3f + %.2f C_aerial "
      "%.3f)%s)\n",
      plan.key.direction.lon * deg, plan.key.direction.lat * deg, t.key, t.local, options.alpha, t.shadow,
      1.0 - options.alpha, t.aerial, plan.key_terms_accurate ? ", accurate objective" : "");
  for (const auto& f : accessories.fills)
    std::printf("fill light: longitude %.1f, latitude %.1f, intensity %.3f (S_fill %.3f, P_fill %.4g)\n",
                f.light.direction.lon * deg, f.light.direction.lat * deg, f.light.intensity, f.terms.strength,
                f.terms.perceptibility);
  for (const auto& d : accessories.details)
    std::printf("detail light: longitude %.1f, latitude %.1f, intensity %.3f (S_detail %.3f, P_detail %.4g)\n",
                d.light.direction.lon * deg, d.light.direction.lat * deg, d.light.intensity, d.terms.strength,
                d.terms.perceptibility);
  char check_note[96] = "";
  if (!slice.accurate_checked.empty())
    std::snprintf(check_note, sizeof check_note, "; accurate check %.3f s, %zu directions",
                  slice.accurate_check_seconds, slice.accurate_checked.size());
  std::printf("light volumes: %d per axis (scene %d)\n", plan.light_volume, scene.lighting.light_volume_resolution);
  if (level.dims != volume.dims)
    std::printf("planner volume: level of %d x %d x %d voxels (the volume: %d x %d x %d)\n", level.dims.x, level.dims.y,
                level.dims.z, volume.dims.x, volume.dims.y, volume.dims.z);
  if (settings.phases > 1)
    std::printf("key: the mean objective over %d sub-pixel phases of the %d^2 planner view\n",
                settings.phases * settings.phases, settings.view_size);
  if (settings.slice_engine) std::printf("key slice: on %s\n", settings.slice_engine->description().c_str());
  std::printf("time (%s): key %.3f s (%d of %d candidates evaluated%s), fill %.3f s, detail %.3f s, total %.3f s\n",
              opt.plan.accurate ? "accurate" : "simplified", plan.key_seconds, slice.evaluations, slice.grid.size(),
              check_note, accessories.fill_seconds, accessories.detail_seconds,
              plan.key_seconds + accessories.fill_seconds + accessories.detail_seconds);
  return 0;
}

// What OpenCL sees, one device per line, and which one --device auto takes.
int printDevices() {
  const std::vector<OpenClDeviceInfo> devices = openClDevices();
  if (!builtWithOpenCl())
    std::printf("OpenCL: not in this build (the key slices run on the CPU)\n");
  else if (devices.empty())
    std::printf("OpenCL: no device (install a driver: pocl-opencl-icd for this CPU, the vendor's for a GPU)\n");
  for (const OpenClDeviceInfo& d : devices)
    std::printf("opencl:%d  %s / %s  (%s, %s, %d compute units, %.1f GiB%s)\n", d.index, d.platform.c_str(),
                d.name.c_str(), d.gpu ? "GPU" : "not a GPU", d.version.c_str(), d.compute_units,
                static_cast<double>(d.global_memory_bytes) / (1024.0 * 1024.0 * 1024.0),
                d.fp64 ? "" : "; no double precision: not usable");
  const int gpu = firstOpenClGpu(devices);
  std::printf("--device auto: %s\n", gpu >= 0 ? ("opencl:" + std::to_string(gpu)).c_str() : "cpu");
  return 0;
}

int runInfo(const std::string& file, int bins, bool devices) {
  if (devices) return printDevices();
  if (file.empty()) throw std::runtime_error("info: give a volume file, or --devices");
  const Volume volume = readVolume(file);
  std::cout << describeVolume(volume, file, bins);
  return 0;
}

// The animate subcommand and its options (the longest list: the planner's flags too).
CLI::App* addAnimateCommand(CLI::App& app, cli::AnimateOptions& animate, int& threads) {
  CLI::App* animate_cmd = app.add_subcommand(
      "animate", "plan a smooth key-light path for a camera animation and render its frames (section 4.4)");
  animate_cmd->add_option("scene", animate.scene, "scene JSON file, or a ParaView state (.pvsm)")->required();
  animate_cmd->add_option("--scene", animate.scene_overrides,
                          "with a ParaView state: a scene JSON whose fields replace the state's");
  animate_cmd->add_option("--path", animate.path, "camera path JSON (default: the scene's camera_path)");
  animate_cmd->add_option("-o,--output", animate.output, "output folder (created; reruns reuse its cache)")->required();
  animate_cmd->add_option("--fps", animate.fps, "frames per second")->check(cli::finiteRange(0.001, 1000.0));
  animate_cmd->add_option("--continuity", animate.continuity, "c1 (speed bound) or c2 (also acceleration)");
  animate_cmd->add_option("--bound-frame", animate.bound_frame, "world (default: shadows stay still) or eye");
  animate_cmd
      ->add_option("--max-speed", animate.max_speed,
                   "key-light angular speed bound, deg/s (default: docs/animation.md)")
      ->check(cli::finitePositive());
  animate_cmd->add_option("--max-accel", animate.max_accel, "C2 angular acceleration bound, deg/s^2")
      ->check(cli::finitePositive());
  animate_cmd->add_flag("--relax", animate.relax, "raise an infeasible --max-speed to the slowest feasible one");
  animate_cmd->add_option("--frame", animate.frames, "the job's frames: A, A-B or A- (from 0)");
  animate_cmd->add_option("--stage", animate.stage,
                          "run one batch stage of the job over OUT's cache: slices, path or frames (default all; "
                          "docs/animation.md)");
  animate_cmd->add_option("--frames", animate.stage_frames,
                          "with --stage slices or frames: this run's share of the job's frames, A-B");
  addPlanFlags(*animate_cmd, animate.plan);
  animate_cmd
      ->add_option("--slice-spacing", animate.slice_spacing_deg,
                   "compute key-light slices only at keyframes this many degrees of camera turn apart and "
                   "interpolate between (default 0: every frame; docs/animation.md)")
      ->check(cli::finiteRange(0.0, 180.0));
  animate_cmd->add_flag("--no-accessories", animate.no_accessories, "key light only: no fill or detail lights");
  animate_cmd->add_flag("--no-render", animate.no_render, "plan only: no frames, no video");
  animate_cmd->add_flag("--no-video", animate.no_video, "no animation.mp4 even when ffmpeg is present");
  animate_cmd->add_flag("--exr", animate.exr, "also write frames/NNNN.exr");
  animate_cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));
  animate_cmd->add_flag("-q,--quiet", animate.quiet, "no progress lines");
  return animate_cmd;
}

// The launch `animate` runs in (MPI's group under an MPI launcher); none for the other
// commands, which refuse a launch of several processes.
std::unique_ptr<cli::Launch> joinLaunchFor(bool animate, int& argc, char**& argv) {
  if (animate) return cli::joinLaunch(argc, argv);
  if (cli::launcherProcessCount() > 1)
    throw std::runtime_error("only `keylight animate` runs across the processes of an MPI launch");
  return nullptr;
}

// Prints a command's failure; in a group of several processes it ends them all, since
// the others would wait for this one.
int failCommand(cli::Launch* launch, const std::string& message) {
  const bool several = launch && launch->group().size() > 1;
  const std::string who =
      several && launch->group().rank() != 0 ? "rank " + std::to_string(launch->group().rank()) + ": " : std::string();
  std::fprintf(stderr, "keylight: error: %s%s\n", who.c_str(), message.c_str());
  if (several) {
    std::fflush(stderr);
    launch->abortJob(1);
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Keylight: automatic lighting design for direct volume rendering (Wang & Kaufman 2013)"};
  app.require_subcommand(1);
  int threads = 0;
  app.add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));

  RenderOptions render;
  auto* render_cmd = app.add_subcommand("render", "render a scene to PNG (and EXR)");
  render_cmd->add_option("scene", render.scene, "scene JSON file, or a ParaView state (.pvsm)")->required();
  render_cmd->add_option("-o,--output", render.output, "output PNG")->required();
  render_cmd->add_option("--exr", render.exr, "also write a float EXR with depth, illuminance, ratio, normal, opacity");
  render_cmd->add_option("--preset", render.preset, "light rig preset: headlight, lightkit, four, butterfly");
  render_cmd->add_option("--rig", render.rig, "light rig JSON file ({\"lights\": [...]})");
  render_cmd->add_option("--light", render.lights,
                         "a light as lon,lat,intensity[,role] (degrees; role key|fill|detail)");
  render_cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));
  render_cmd->add_flag("-q,--quiet", render.quiet, "no timing line");
  render_cmd->add_flag("--overlay", render.overlay,
                       "draw the lights as arrows with their intensities in a corner gizmo");
  render_cmd->add_flag("--overlay-grids", render.overlay_grids,
                       "the overlay with the key (black) and accessory (blue) search grids (implies --overlay)");

  PlanOptions plan;
  auto* plan_cmd = app.add_subcommand("plan", "design the lights for the scene's camera (key light: section 4.1)");
  plan_cmd->add_option("scene", plan.scene, "scene JSON file, or a ParaView state (.pvsm)")->required();
  plan_cmd->add_option("-o,--output", plan.output, "rig JSON to write")->required();
  addPlanFlags(*plan_cmd, plan.plan);
  plan_cmd->add_option("--landscape", plan.landscape, "PNG of the key-light objective over (longitude, latitude)");
  plan_cmd->add_option("--slice", plan.slice, "write the key-light slice as PREFIX.raw + PREFIX.json");
  plan_cmd
      ->add_option("--plan-voxels", plan.plan_voxels,
                   "the planner reads a level of the volume with at most this many voxels per axis (default: "
                   "twice --view-size; the final render always uses the volume itself)")
      ->check(CLI::Range(0, 1 << 20));
  plan_cmd->add_option("--threads", threads, "worker threads (default: all cores)")->check(CLI::Range(0, 1024));
  plan_cmd->add_flag("-q,--quiet", plan.quiet, "no progress line");

  cli::AnimateOptions animate;
  CLI::App* animate_cmd = addAnimateCommand(app, animate, threads);

  cli::PlotOptions plot;
  auto* plot_cmd = app.add_subcommand("plot", "draw an animation's key-light trajectory (PNG and SVG)");
  plot_cmd->add_option("lightpath", plot.lightpath, "lightpath.json written by animate")->required();
  plot_cmd->add_option("-o,--output", plot.output, "output prefix (default: beside the light path, same name)");
  plot_cmd->add_flag("-q,--quiet", plot.quiet, "no messages");

  cli::ExportParaViewOptions export_paraview;
  auto* export_paraview_cmd = app.add_subcommand(
      "export-paraview", "write a pvpython script that renders an animation's planned lights in ParaView");
  export_paraview_cmd->add_option("lightpath", export_paraview.lightpath, "lightpath.json written by animate")
      ->required();
  export_paraview_cmd->add_option("-o,--output", export_paraview.output, "the script to write (.py)")->required();
  export_paraview_cmd->add_option("--scene", export_paraview.scene,
                                  "scene JSON or ParaView state to load instead of the one the light path names");
  export_paraview_cmd->add_option("--frames-dir", export_paraview.frames_dir,
                                  "the script's default folder for its frames (default: paraview_frames/ beside it)");
  export_paraview_cmd->add_flag("-q,--quiet", export_paraview.quiet, "no messages");

  std::string info_file;
  int bins = 16;
  bool info_devices = false;
  auto* info_cmd = app.add_subcommand(
      "info", "print a volume's size, type, spacing, range and histogram, or (--devices) the OpenCL devices");
  info_cmd->add_option("volume", info_file, "NRRD or MetaImage file");
  info_cmd->add_flag("--devices", info_devices, "list the OpenCL devices the key slices can run on (--device)");
  info_cmd->add_option("--bins", bins, "histogram bins")->check(CLI::Range(1, 256));

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other error (from the first rank alone under an MPI launcher,
    // whose every rank parses the same arguments); usage errors exit 2.
    if (cli::launcherRank() == 0) std::fprintf(stderr, "keylight: error: %s (see keylight --help)\n", e.what());
    return 2;
  }

  // Under an MPI launcher `animate` runs as one rank of the job; the ranks on one machine
  // share its cores unless --threads says otherwise.
  std::unique_ptr<cli::Launch> launch;
  try {
    launch = joinLaunchFor(animate_cmd->parsed(), argc, argv);
  } catch (const std::exception& e) {
    // Every process of the launch refuses alike; the first says so.
    if (cli::launcherRank() == 0) std::fprintf(stderr, "keylight: error: %s\n", e.what());
    return 1;
  }
  if (threads == 0 && launch && launch->localSize() > 1) threads = cli::threadsPerLocalRank(launch->localSize());
  std::optional<tbb::global_control> thread_limit;
  if (threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
  const auto fail = [&](const std::string& message) { return failCommand(launch.get(), message); };
  try {
    if (*render_cmd) return runRender(render);
    if (*info_cmd) return runInfo(info_file, bins, info_devices);
    if (*plan_cmd) return runPlan(plan);
    if (*animate_cmd) return cli::runAnimate(animate, launch->group());
    if (*plot_cmd) return cli::runPlot(plot);
    if (*export_paraview_cmd) return cli::runExportParaView(export_paraview);
  } catch (const cli::JobSetupError& e) {
    // Every rank stopped at set-up: no abort, one message.
    if (e.print) std::fprintf(stderr, "keylight: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    // The budget checks (memory_budget.h) should have refused this before the work began.
    return fail("out of memory (the input needs more than this machine has)");
  } catch (const fs::filesystem_error& e) {
    return fail(e.path1().string() + ": " + e.code().message());
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  return 0;
}
