// keylight animate / plot: glue over keylight/planner/animation.h and light_path_plot.h.
// Parses nothing itself (main.cpp does), reports progress, writes the outputs in an
// order that leaves every file either complete or absent. `animate` runs the whole job
// or one batch stage (--stage), as one process or as one rank of a group (launch.h):
// every process sets the job up, rank 0 alone prints and writes the job's outputs.

#include "commands.h"
#include "launch.h"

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
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace keylight::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
constexpr double kDeg = 180.0 / std::numbers::pi;

// "A", "A-B" or "A-" (to the end), inclusive.
void parseFrameRange(const std::string& option, const std::string& text, int& first, int& last) {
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
    throw std::runtime_error(option + " " + text + ": expected A, A-B or A- (frame numbers from 0)");
  }
  if (first < 0 || (last >= 0 && last < first))
    throw std::runtime_error(option + " " + text + ": empty or negative range");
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

namespace {

enum class Stage { All, Slices, Path, Frames };

// Everything one process needs to run its part of the job, checked before OUT is touched.
struct AnimateJob {
  AnimationSettings settings;
  Stage stage = Stage::All;
  FrameRange share;  // --frames: this stage's frames of the job
  fs::path out_dir;
  std::unique_ptr<SceneData> data;  // in place: its planner() refers to it
  std::vector<AnimationFrame> frames;
  std::string device;
};

AnimationSettings settingsOf(const AnimateOptions& opt) {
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
  parseFrameRange("--frame", opt.frames, s.first_frame, s.last_frame);
  return s;
}

Stage stageOf(const AnimateOptions& opt) {
  if (opt.stage.empty() || opt.stage == "all") {
    if (!opt.stage_frames.empty())
      throw std::runtime_error("--frames " + opt.stage_frames +
                               " shares out the frames of a stage: give it with --stage slices or --stage frames "
                               "(--frame sets the job's frames)");
    return Stage::All;
  }
  if (opt.stage == "slices") return Stage::Slices;
  if (opt.stage == "frames") return Stage::Frames;
  if (opt.stage == "path") {
    if (!opt.stage_frames.empty())
      throw std::runtime_error("--stage path solves the whole job's path: it takes no --frames");
    return Stage::Path;
  }
  throw std::runtime_error("--stage " + opt.stage + ": expected slices, path, frames or all");
}

std::unique_ptr<AnimateJob> prepareJob(const AnimateOptions& opt) {
  auto job = std::make_unique<AnimateJob>();
  job->settings = settingsOf(opt);
  AnimationSettings& s = job->settings;
  job->stage = stageOf(opt);
  parseFrameRange("--frames", opt.stage_frames, job->share.first, job->share.last);
  job->device = s.plan.slice_engine ? s.plan.slice_engine->description() : "cpu";

  const fs::path& out_dir = job->out_dir = opt.output;
  std::error_code ec;
  if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
    throw std::runtime_error(out_dir.string() + ": exists and is not a folder");
  const fs::path parent = out_dir.has_parent_path() ? out_dir.parent_path() : fs::path(".");
  if (!fs::is_directory(fs::absolute(out_dir).parent_path(), ec))
    throw std::runtime_error(out_dir.string() + ": cannot write: folder " + parent.string() + " does not exist");

  const bool renders = !opt.no_render && (job->stage == Stage::All || job->stage == Stage::Frames);
  job->data = std::make_unique<SceneData>(loadSceneData(
      opt.scene, s.plan.view_size, renders, SceneLoadOptions{.overrides = opt.scene_overrides, .fps = s.fps}));
  const SceneData& data = *job->data;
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
  try {
    job->frames = animationFrames(camera_path, s.fps, s.first_frame, s.last_frame);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string(opt.frames.empty() ? "--fps: " : "--frame: ") + e.what());
  }
  const std::vector<AnimationFrame>& frames = job->frames;
  if (std::none_of(frames.begin(), frames.end(), [&](const AnimationFrame& f) { return job->share.contains(f.frame); }))
    throw std::runtime_error("--frames " + opt.stage_frames + ": none of the job's frames " +
                             std::to_string(frames.front().frame) + "-" + std::to_string(frames.back().frame) +
                             " is in it");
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
  return job;
}

// Every process sets the job up on its own; they go on only if all did. A problem is
// printed once: by rank 0 if it had one (every process then has the same, as they read
// the same files), else by each process that had one.
//
// The whole job (the last step of a batch run too) starts by removing what processes
// killed mid-write left in OUT, before any process of the group writes there.
void removeLeftovers(const AnimateJob& job) {
  if (job.stage != Stage::All) return;
  for (const char* folder : {"", "frames", "cache/slices", "cache/accessories", "cache/frames"})
    removeStaleTemporaries(job.out_dir / folder);
}

std::unique_ptr<AnimateJob> agreeOnSetup(WorkGroup& group, const AnimateOptions& opt) {
  if (group.size() == 1) {
    auto job = prepareJob(opt);
    removeLeftovers(*job);
    return job;
  }
  std::unique_ptr<AnimateJob> job;
  std::string problem;
  try {
    job = prepareJob(opt);
    if (group.rank() == 0) removeLeftovers(*job);
  } catch (const std::exception& e) {
    problem = e.what();
  }
  std::vector<double> failed(group.size(), 0.0);
  failed[group.rank()] = problem.empty() ? 0.0 : 1.0;
  group.sum(failed);
  if (std::none_of(failed.begin(), failed.end(), [](double f) { return f > 0.0; })) return job;
  if (group.rank() == 0 && !problem.empty()) throw JobSetupError(problem, true);
  if (failed[0] > 0.0 || problem.empty()) throw JobSetupError("", false);
  throw JobSetupError("rank " + std::to_string(group.rank()) + ": " + problem, true);
}

// An infeasible --max-speed, with the options that lift it.
std::runtime_error speedBoundError(const InfeasibleSpeedBound& e) {
  return std::runtime_error(std::string("--max-speed: ") + e.what() +
                            "; raise --max-speed, use --bound-frame eye, or pass --relax");
}

fs::path keyPathFile(const AnimateJob& job) { return job.out_dir / "cache" / "key_path.json"; }

std::string rangeText(const std::vector<AnimationFrame>& frames, FrameRange share) {
  int first = -1, last = -1;
  for (const AnimationFrame& f : frames)
    if (share.contains(f.frame)) {
      if (first < 0) first = f.frame;
      last = f.frame;
    }
  return std::to_string(first) + "-" + std::to_string(last);
}

void printPathSummary(const AnimateJob& job, const LightPath& path) {
  const AnimationSettings& s = job.settings;
  const std::vector<AnimationFrame>& frames = job.frames;
  std::printf("frames %d-%d (%zu at %.6g fps), %s path, bounds in the %s frame (%s): max speed %.3g deg/s",
              frames.front().frame, frames.back().frame, frames.size(), s.fps, path.continuity.c_str(),
              path.bound_frame.c_str(), path.bound_source.c_str(), path.max_speed_deg_s);
  if (s.continuity == Continuity::C2) std::printf(", max accel %.4g deg/s^2", path.max_accel_deg_s2);
  std::printf(" (slowest feasible %.3g deg/s)\n", path.slowest_feasible_speed_deg_s);
  std::printf("key-light objective: path %.4f, per-frame optimum %.4f (%.1f%%); largest step %.3f deg\n",
              path.total_value, path.independent_total_value,
              path.independent_total_value != 0.0 ? 100.0 * path.total_value / path.independent_total_value : 0.0,
              maxStepDeg(path));
}

// How evenly the ranks shared the work: each one's share of the time from its first
// slice to its last frame that it spent working (rank 0's path solve counts as work).
void printBalance(WorkGroup& group, const AnimationRunStats& st, double work_wall_s) {
  const double busy = st.busy_s + (group.rank() == 0 ? st.dp_s : 0.0);
  const std::vector<double> busy_all = group.gather(busy);
  const std::vector<double> wall_all = group.gather(work_wall_s);
  if (group.rank() != 0) return;
  std::printf("ranks: %d, busy", group.size());
  double worst = 0.0;
  for (int r = 0; r < group.size(); ++r) {
    const double share = wall_all[r] > 0.0 ? busy_all[r] / wall_all[r] : 1.0;
    worst = std::max(worst, 1.0 - share);
    std::printf("%s %.0f%%", r == 0 ? "" : ",", 100.0 * share);
  }
  std::printf(" of %.1f s of slices, path, accessory lights and frames; the most idle rank %.0f%%\n", wall_all[0],
              100.0 * worst);
}

int runSliceStage(const AnimateJob& job, WorkGroup& group, const AnimationProgress& progress) {
  AnimationRunStats st;
  fs::create_directories(job.out_dir);
  computeKeySlices(*job.data, job.frames, job.settings, job.out_dir / "cache", group, job.share, progress, &st);
  if (group.rank() == 0)
    std::printf("key-light slices of frames %s: %d computed, %d reused, %.1f s on %s; wrote %s\n",
                rangeText(job.frames, job.share).c_str(), st.slices_computed, st.slices_reused, st.slices_s,
                job.device.c_str(), (job.out_dir / "cache" / "slices").c_str());
  return 0;
}

int runPathStage(const AnimateJob& job, WorkGroup& group, const std::string& command_hint) {
  if (group.rank() != 0) return 0;
  AnimationRunStats st;
  std::vector<bool> slice_exact;
  SearchVolume volume;
  const auto t_read = Clock::now();
  try {
    volume = searchVolumeFromCache(*job.data, job.frames, job.settings, job.out_dir / "cache", slice_exact, &st);
  } catch (const MissingKeySlices& e) {
    throw std::runtime_error(std::string(e.what()) + ": run " + command_hint + " --stage slices for them first");
  }
  const double read_s = std::chrono::duration<double>(Clock::now() - t_read).count();
  LightPath path;
  try {
    path = solveKeyLightPath(*job.data, job.frames, job.settings, volume, slice_exact, &st);
  } catch (const InfeasibleSpeedBound& e) {
    throw speedBoundError(e);
  }
  writeTextFileAtomically(keyPathFile(job), keyPathText(*job.data, job.frames, job.settings, path));
  printPathSummary(job, path);
  std::printf("time: read %d slices %.2f s, path %.2f s; wrote %s\n", st.slices_reused, read_s, st.dp_s,
              keyPathFile(job).c_str());
  return 0;
}

int runFrameStage(const AnimateJob& job, const AnimateOptions& opt, WorkGroup& group,
                  const AnimationProgress& progress) {
  const fs::path file = keyPathFile(job);
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw std::runtime_error(file.string() +
                             ": no key path for the frames: run --stage path first (after --stage "
                             "slices for every frame)");
  std::stringstream text;
  text << in.rdbuf();
  LightPath path;
  try {
    path = keyPathFromText(*job.data, job.frames, job.settings, text.str(), file.string());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string(e.what()) + ": run --stage path again with this run's options");
  }
  AnimationRunStats st;
  const auto t0 = Clock::now();
  if (job.settings.plan.accessories)
    fitPathAccessories(*job.data, job.settings, job.out_dir / "cache", group, job.share, path, progress, &st);
  st.accessories_s = std::chrono::duration<double>(Clock::now() - t0).count();
  job.data->releasePlanner();
  if (!opt.no_render) renderAnimationFrames(*job.data, path, job.out_dir, opt.exr, progress, &st, &group, job.share);
  if (group.rank() == 0)
    std::printf("frames %s: accessory lights %.1f s (%d, %d reused), frames %.1f s (%d rendered, %d reused)\n",
                rangeText(job.frames, job.share).c_str(), st.accessories_s, st.accessories_computed,
                st.accessories_reused, st.frames_s, st.frames_rendered, st.frames_reused);
  return 0;
}

int runWholeJob(const AnimateJob& job, const AnimateOptions& opt, WorkGroup& group, const AnimationProgress& progress,
                Clock::time_point t_start) {
  const fs::path& out_dir = job.out_dir;
  fs::create_directories(out_dir);
  AnimationRunStats stats;
  SearchVolume volume;
  LightPath path;
  const auto t_work = Clock::now();
  try {
    path = planAnimation(*job.data, job.frames, job.settings, out_dir / "cache", progress, &volume, &stats, &group);
  } catch (const InfeasibleSpeedBound& e) {
    throw speedBoundError(e);
  }
  job.data->releasePlanner();
  if (!opt.no_render) renderAnimationFrames(*job.data, path, out_dir, opt.exr, progress, &stats, &group);
  const double work_s = std::chrono::duration<double>(Clock::now() - t_work).count();
  if (group.size() > 1) printBalance(group, stats, work_s);
  if (group.rank() != 0) return 0;

  path.scene = opt.scene;
  path.scene_overrides = opt.scene_overrides;
  writeSearchVolume(out_dir / "search_volume", volume);
  path.search_volume = "search_volume.json";
  writeLightPath(out_dir / "lightpath.json", path);
  writeLightPathPlot(path, &volume, out_dir / "lightpath.png", out_dir / "lightpath.svg");
  bool video = false;
  if (!opt.no_render && !opt.no_video) {
    if (haveFfmpeg())
      video = encodeVideo(out_dir, job.frames.front().frame, job.settings.fps, opt.quiet);
    else if (!opt.quiet)
      std::fprintf(stderr, "keylight: ffmpeg not found: no animation.mp4 (the frames are in %s)\n",
                   (out_dir / "frames").c_str());
  }

  const double total_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  printPathSummary(job, path);
  std::printf(
      "time: slices %.1f s on %s (%d computed, %d reused, %d interpolated), path %.2f s, accessory lights %.1f s (%d, "
      "%d reused), frames %.1f s (%d rendered, %d reused), total %.1f s\n",
      stats.slices_s, job.device.c_str(), stats.slices_computed, stats.slices_reused, stats.slices_interpolated,
      stats.dp_s, stats.accessories_s, stats.accessories_computed, stats.accessories_reused, stats.frames_s,
      stats.frames_rendered, stats.frames_reused, total_s);
  std::printf("wrote %s/lightpath.json, lightpath.png, lightpath.svg, search_volume.json%s%s\n", out_dir.c_str(),
              opt.no_render ? "" : ", frames/", video ? ", animation.mp4" : "");
  return 0;
}

}  // namespace

int runAnimate(const AnimateOptions& opt, WorkGroup& group) {
  const auto t_start = Clock::now();
  const std::unique_ptr<AnimateJob> job = agreeOnSetup(group, opt);
  ProgressPrinter printer(opt.quiet || group.rank() != 0);
  AnimationProgress progress{
      [&](const std::string& stage, int done, int total, int reused) { printer(stage, done, total, reused); }};
  switch (job->stage) {
    case Stage::Slices:
      return runSliceStage(*job, group, progress);
    case Stage::Path:
      return runPathStage(*job, group, "keylight animate");
    case Stage::Frames:
      return runFrameStage(*job, opt, group, progress);
    case Stage::All:
      break;
  }
  return runWholeJob(*job, opt, group, progress, t_start);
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
