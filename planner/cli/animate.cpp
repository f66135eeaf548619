// keylight animate / plot: glue over keylight/planner/animation.h and light_path_plot.h.
// Parses nothing itself (main.cpp does), reports progress, writes the outputs in an
// order that leaves every file either complete or absent.

#include "commands.h"

#include <keylight/planner/animation.h>
#include <keylight/plot/light_path_plot.h>
#include <keylight/render/atomic_file.h>
#include <keylight/render/command_files.h>
#include <keylight/render/memory_budget.h>

#include <glm/glm.hpp>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>

namespace keylight::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
constexpr double kDeg = 180.0 / std::numbers::pi;

// "A", "A-B" or "A-" (to the end), inclusive.
void parseFrameRange(const std::string& text, int& first, int& last) {
  if (text.empty()) return;
  const auto dash = text.find('-');
  try {
    std::size_t used = 0;
    first = std::stoi(text.substr(0, dash), &used);
    if (used != (dash == std::string::npos ? text.size() : dash)) throw std::invalid_argument("");
    if (dash == std::string::npos) {
      last = first;
    } else if (dash + 1 == text.size()) {
      last = -1;
    } else {
      last = std::stoi(text.substr(dash + 1), &used);
      if (used != text.size() - dash - 1) throw std::invalid_argument("");
    }
  } catch (const std::exception&) {
    throw std::runtime_error("--frame " + text + ": expected A, A-B or A- (frame numbers from 0)");
  }
  if (first < 0 || (last >= 0 && last < first))
    throw std::runtime_error("--frame " + text + ": empty or negative range");
}

// Progress on stderr: a rewritten line on a terminal, a line per 10% otherwise.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : quiet_(quiet), tty_(::isatty(2) != 0) {}
  void operator()(const std::string& stage, int done, int total, int reused) {
    if (quiet_) return;
    const auto now = Clock::now();
    if (stage != stage_) {
      stage_ = stage;
      start_ = now;
      last_ = now - std::chrono::hours(1);
      last_decile_ = -1;
    }
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const int fresh = done - reused;
    const double eta = fresh > 0 ? elapsed / fresh * (total - done) : 0.0;
    const bool end = done == total;
    if (tty_) {
      if (!end && now - last_ < std::chrono::milliseconds(250)) return;
      std::fprintf(stderr, "\rkeylight: %s %d/%d (%d reused), %.0f s, ETA %.0f s   %s", stage.c_str(), done, total,
                   reused, elapsed, eta, end ? "\n" : "");
    } else {
      const int decile = total > 0 ? done * 10 / total : 10;
      if (decile == last_decile_ && !end) return;
      if (end && decile == last_decile_) return;
      last_decile_ = decile;
      std::fprintf(stderr, "keylight: %s %d/%d (%d reused), %.0f s, ETA %.0f s\n", stage.c_str(), done, total, reused,
                   elapsed, eta);
    }
    last_ = now;
    std::fflush(stderr);
  }

 private:
  bool quiet_, tty_;
  std::string stage_;
  Clock::time_point start_, last_;
  int last_decile_ = -1;
};

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

bool haveFfmpeg() { return std::system("command -v ffmpeg >/dev/null 2>&1") == 0; }

// H.264 MP4 of OUT/frames/NNNN.png through Debian's ffmpeg, written to a temporary name
// and renamed, so animation.mp4 is complete or absent.
bool encodeVideo(const fs::path& out_dir, int first_frame, double fps, bool quiet) {
  const fs::path video = out_dir / "animation.mp4";
  bool ok = false;
  writeFileAtomically(video, [&](const fs::path& tmp) {
    char rate[32];
    std::snprintf(rate, sizeof rate, "%.6g", fps);
    // yuv420p for players that reject 4:4:4; even sizes for its chroma planes.
    const std::string cmd = "ffmpeg -nostdin -loglevel error -y -framerate " + std::string(rate) + " -start_number " +
                            std::to_string(first_frame) + " -i " + quoted((out_dir / "frames" / "%04d.png").string()) +
                            " -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' -c:v libx264 -pix_fmt yuv420p -f mp4 " +
                            quoted(tmp.string()) + (quiet ? " 2>/dev/null" : "");
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error(video.string() + ": ffmpeg failed");
    ok = true;
  });
  return ok;
}

double maxStepDeg(const LightPath& path) {
  double m = 0.0;
  for (std::size_t k = 1; k < path.frames.size(); ++k) {
    const glm::dvec3 a = path.frames[k - 1].key_world, b = path.frames[k].key_world;
    m = std::max(m, std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)) * kDeg);
  }
  return m;
}

}  // namespace

int runAnimate(const AnimateOptions& opt) {
  const auto t_start = Clock::now();
  // Everything that can fail on bad input is checked before OUT is touched.
  AnimationSettings s;
  s.fps = opt.fps;
  if (opt.continuity == "c1")
    s.continuity = Continuity::C1;
  else if (opt.continuity == "c2")
    s.continuity = Continuity::C2;
  else
    throw std::runtime_error("--continuity " + opt.continuity + ": expected c1 or c2");
  if (opt.bound_frame == "world")
    s.bound_frame = BoundFrame::World;
  else if (opt.bound_frame == "eye")
    s.bound_frame = BoundFrame::Eye;
  else
    throw std::runtime_error("--bound-frame " + opt.bound_frame + ": expected world or eye");
  s.max_speed_deg_s = opt.max_speed;
  s.max_accel_deg_s2 = opt.max_accel;
  if (opt.max_accel && s.continuity != Continuity::C2)
    throw std::runtime_error("--max-accel bounds the acceleration of a C2 path: add --continuity c2");
  s.relax_infeasible = opt.relax;
  s.plan = opt.plan.toSettings();
  validatePlanFlags(s.plan);
  s.slice_spacing_deg = opt.slice_spacing_deg;
  s.plan.accessories = !opt.no_accessories;
  parseFrameRange(opt.frames, s.first_frame, s.last_frame);

  const fs::path out_dir = opt.output;
  std::error_code ec;
  if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
    throw std::runtime_error(out_dir.string() + ": exists and is not a folder");
  const fs::path parent = out_dir.has_parent_path() ? out_dir.parent_path() : fs::path(".");
  if (!fs::is_directory(fs::absolute(out_dir).parent_path(), ec))
    throw std::runtime_error(out_dir.string() + ": cannot write: folder " + parent.string() + " does not exist");

  const SceneData data = loadSceneData(opt.scene, s.plan.view_size, !opt.no_render,
                                       SceneLoadOptions{.overrides = opt.scene_overrides, .fps = s.fps});
  CameraPath camera_path = [&] {
    if (!opt.path.empty()) return loadCameraPath(opt.path);
    if (data.scene.camera_path) return *data.scene.camera_path;
    if (!data.scene.camera_path_problem.empty()) throw std::runtime_error(data.scene.camera_path_problem);
    if (isParaViewState(opt.scene))
      throw std::runtime_error(opt.scene +
                               ": no camera animation: the state has no enabled camera cue with keyframes (add a "
                               "Camera track in ParaView's Animation View), or give --path PATH.json");
    throw std::runtime_error(opt.scene + ": no camera path: give --path PATH.json or a \"camera_path\" in the scene");
  }();
  std::vector<AnimationFrame> frames;
  try {
    frames = animationFrames(camera_path, s.fps, s.first_frame, s.last_frame);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string(opt.frames.empty() ? "--fps: " : "--frame: ") + e.what());
  }
  // The search volume holds a slice per frame, and the path a record per frame, beside the
  // volume the scene already holds.
  MemoryEstimate need;
  need.add("volume samples", data.volume.sampleBytes())
      .add("search volume", frames.size() * keyLightGrid(s.plan.key_n).size() * sizeof(float))
      .add("light path", frames.size() * kLightPathFrameBytes);
  checkMemory(opt.scene, need, "lower --fps, the camera path's duration (or --frame's range) or --key-n");
  CommandFiles files;
  files.addScene(data.scene);
  files.addInput(opt.path, "the camera path");
  for (const char* name :
       {"lightpath.json", "lightpath.png", "lightpath.svg", "search_volume.json", "search_volume.raw", "animation.mp4"})
    files.addOutput(out_dir / name, "OUT/" + std::string(name));
  files.addOutputFolder(out_dir / "frames", "OUT/frames");
  files.addOutputFolder(out_dir / "cache", "OUT/cache");
  files.check();

  fs::create_directories(out_dir);
  ProgressPrinter printer(opt.quiet);
  AnimationProgress progress{
      [&](const std::string& stage, int done, int total, int reused) { printer(stage, done, total, reused); }};
  AnimationRunStats stats;
  SearchVolume volume;
  LightPath path;
  try {
    path = planAnimation(data, frames, s, out_dir / "cache", progress, &volume, &stats);
  } catch (const InfeasibleSpeedBound& e) {
    throw std::runtime_error(std::string("--max-speed: ") + e.what() +
                             "; raise --max-speed, use --bound-frame eye, or pass --relax");
  }
  path.scene = opt.scene;
  path.scene_overrides = opt.scene_overrides;
  writeSearchVolume(out_dir / "search_volume", volume);
  path.search_volume = "search_volume.json";
  if (!opt.no_render) renderAnimationFrames(data, path, out_dir, opt.exr, progress, &stats);
  writeLightPath(out_dir / "lightpath.json", path);
  writeLightPathPlot(path, &volume, out_dir / "lightpath.png", out_dir / "lightpath.svg");
  bool video = false;
  if (!opt.no_render && !opt.no_video) {
    if (haveFfmpeg())
      video = encodeVideo(out_dir, frames.front().frame, s.fps, opt.quiet);
    else if (!opt.quiet)
      std::fprintf(stderr, "keylight: ffmpeg not found: no animation.mp4 (the frames are in %s)\n",
                   (out_dir / "frames").c_str());
  }

  const double total_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  std::printf("frames %d-%d (%zu at %.6g fps), %s path, bounds in the %s frame (%s): max speed %.3g deg/s",
              frames.front().frame, frames.back().frame, frames.size(), s.fps, path.continuity.c_str(),
              path.bound_frame.c_str(), path.bound_source.c_str(), path.max_speed_deg_s);
  if (s.continuity == Continuity::C2) std::printf(", max accel %.4g deg/s^2", path.max_accel_deg_s2);
  std::printf(" (slowest feasible %.3g deg/s)\n", path.slowest_feasible_speed_deg_s);
  std::printf("key-light objective: path %.4f, per-frame optimum %.4f (%.1f%%); largest step %.3f deg\n",
              path.total_value, path.independent_total_value,
              path.independent_total_value != 0.0 ? 100.0 * path.total_value / path.independent_total_value : 0.0,
              maxStepDeg(path));
  std::printf(
      "time: slices %.1f s on %s (%d computed, %d reused, %d interpolated), path %.2f s, accessory lights %.1f s (%d, "
      "%d reused), frames %.1f s (%d rendered, %d reused), total %.1f s\n",
      stats.slices_s, s.plan.slice_engine ? s.plan.slice_engine->description().c_str() : "cpu", stats.slices_computed,
      stats.slices_reused, stats.slices_interpolated, stats.dp_s, stats.accessories_s, stats.accessories_computed,
      stats.accessories_reused, stats.frames_s, stats.frames_rendered, stats.frames_reused, total_s);
  std::printf("wrote %s/lightpath.json, lightpath.png, lightpath.svg, search_volume.json%s%s\n", out_dir.c_str(),
              opt.no_render ? "" : ", frames/", video ? ", animation.mp4" : "");
  return 0;
}

int runPlot(const PlotOptions& opt) {
  const fs::path file = opt.lightpath;
  const LightPath path = readLightPath(file);
  fs::path prefix = opt.output.empty() ? file.parent_path() / file.stem() : fs::path(opt.output);
  const fs::path png = prefix.string() + ".png", svg = prefix.string() + ".svg";
  std::error_code ec;
  const fs::path folder = fs::absolute(png).parent_path();
  if (!fs::is_directory(folder, ec))
    throw std::runtime_error(png.string() + ": cannot write: folder " + folder.string() + " does not exist");
  CommandFiles files;
  files.addInput(file, "the light path");
  const fs::path header = path.search_volume.empty() ? fs::path() : file.parent_path() / path.search_volume;
  if (!header.empty()) {
    files.addInput(header, "its search volume");
    files.addInput(fs::path(header).replace_extension(".raw"), "its search volume's data");
  }
  files.addOutput(png, "the plot's PNG");
  files.addOutput(svg, "the plot's SVG");
  files.check();
  std::optional<SearchVolume> volume;
  if (!header.empty()) {
    if (fs::exists(header, ec)) {
      volume = readSearchVolume(header);
    } else if (!opt.quiet) {
      std::fprintf(stderr, "keylight: %s not found: plotting without the objective slices\n", header.c_str());
    }
  }
  writeLightPathPlot(path, volume ? &*volume : nullptr, png, svg);
  if (!opt.quiet) std::printf("wrote %s, %s\n", png.c_str(), svg.c_str());
  return 0;
}

}  // namespace keylight::cli
