#include "commands.h"

#include <keylight/planner/slice_engine.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <iterator>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

extern char** environ;

namespace keylight::cli {
namespace {

// `--device auto` without loading OpenCL here: `keylight info --devices` in a child
// process applies the same rule (firstOpenClGpu) and prints "--device auto: cpu" or
// "... opencl:N". Loading the OpenCL runtime only to find no GPU would keep its
// libraries resident for the whole run (PoCL's: about 60 MB, a third of an animation of
// a 256-class volume); only a GPU found is then opened in this process. The child sees
// no MPI launcher (it is not a rank). Anything unexpected falls back to asking here.
SliceDevice resolveAutoDevice() {
  if (!builtWithOpenCl()) return {SliceDevice::Kind::Cpu, -1};
  const auto askHere = [] {
    const int gpu = firstOpenClGpu(openClDevices());
    return gpu >= 0 ? SliceDevice{SliceDevice::Kind::OpenCl, gpu} : SliceDevice{SliceDevice::Kind::Cpu, -1};
  };
  int out[2];  // close-on-exec: only the child's stdout (dup2 clears it) outlives the spawn
  if (::pipe2(out, O_CLOEXEC) != 0) return askHere();
  std::vector<std::string> env_text;
  for (char** e = environ; *e; ++e) {
    const std::string_view v(*e);
    if (v.starts_with("OMPI_") || v.starts_with("PMI_") || v.starts_with("PMIX_")) continue;
    env_text.emplace_back(v);
  }
  std::vector<char*> env;
  for (std::string& v : env_text) env.push_back(v.data());
  env.push_back(nullptr);
  char arg0[] = "keylight", arg1[] = "info", arg2[] = "--devices";
  char* argv[] = {arg0, arg1, arg2, nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], 1);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t child = -1;
  const int spawned = posix_spawn(&child, "/proc/self/exe", &actions, nullptr, argv, env.data());
  posix_spawn_file_actions_destroy(&actions);
  ::close(out[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t n; spawned == 0 && (n = ::read(out[0], buffer, sizeof buffer)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(out[0]);
  int status = 0;
  pid_t waited = -1;
  while (spawned == 0 && (waited = ::waitpid(child, &status, 0)) < 0 && errno == EINTR) {
  }
  if (spawned != 0 || waited != child || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return askHere();
  const std::string key = "--device auto: ";
  const auto at = text.find(key);
  if (at == std::string::npos) return askHere();
  const std::string answer = text.substr(at + key.size(), text.find('\n', at) - at - key.size());
  try {
    const SliceDevice d = parseSliceDevice(answer);
    return d.kind == SliceDevice::Kind::Auto ? askHere() : d;
  } catch (const std::invalid_argument&) {
    return askHere();
  }
}

}  // namespace

PlanSettings PlanFlags::toSettings() const {
  PlanSettings s = settings;
  s.mode = accurate ? SearchMode::Accurate : SearchMode::Simplified;
  s.basis_layout = basisLayoutFromName(basis);
  s.basis_aperture = basis_aperture_deg * std::numbers::pi / 180.0;
  s.check_separation = check_separation_deg < 0.0 ? -1.0 : check_separation_deg * std::numbers::pi / 180.0;
  // The accurate planner renders every candidate and has no key slice to hand over.
  if (s.mode == SearchMode::Simplified) {
    SliceDevice d = parseSliceDevice(device);
    if (d.kind == SliceDevice::Kind::Auto) d = resolveAutoDevice();
    s.slice_engine = makeSliceEngine(d);
  }
  return s;
}

CLI::Validator finiteRange(double min, double max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v) || v < min || v > max)
          return "must be a number in [" + CLI::detail::to_string(min) + ", " + CLI::detail::to_string(max) +
                 "], got " + text;
        return {};
      },
      "FINITE in [" + CLI::detail::to_string(min) + ", " + CLI::detail::to_string(max) + "]");
}

CLI::Validator finitePositive(double max) {
  return CLI::Validator(
      [max](std::string& text) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v) || !(v > 0.0) || v > max)
          return "must be a positive number (at most " + CLI::detail::to_string(max) + "), got " + text;
        return {};
      },
      "POSITIVE");
}

void validatePlanFlags(const PlanSettings& settings) {
  // The settings that have a flag: --name with dashes for underscores.
  static const char* const kFlagged[] = {"key_n",          "accessory_n",    "coarse_n",
                                         "basis_aperture", "accurate_check", "check_separation",
                                         "view_size",      "phases",         "light_volume"};
  try {
    validatePlanSettings(settings);
  } catch (const std::invalid_argument& e) {
    std::string message = e.what();
    const std::string prefix = "plan settings: ";
    if (message.rfind(prefix, 0) == 0) message = message.substr(prefix.size());
    const std::string name = message.substr(0, message.find(' '));
    if (name.size() < message.size() &&
        std::find(std::begin(kFlagged), std::end(kFlagged), name) != std::end(kFlagged)) {
      std::string flag = "--" + name;
      std::replace(flag.begin(), flag.end(), '_', '-');
      throw std::runtime_error(flag + ": " + message.substr(name.size() + 1));
    }
    throw std::runtime_error(message);
  }
}

void addPlanFlags(CLI::App& cmd, PlanFlags& f) {
  PlanSettings& s = f.settings;
  cmd.add_flag("--accurate", f.accurate,
               "render a light volume per candidate instead of interpolating the basis directions");
  cmd.add_flag("--literal", s.literal, "the paper's objective read literally (docs/objectives.md), for comparison");
  cmd.add_option("--key-n", s.key_n, "key grid step pi/2^n")->check(CLI::Range(1, 9));
  cmd.add_option("--coarse-n", s.coarse_n,
                 "coarse-to-fine key search from the grid pi/2^n, refined around its best maxima (default 5, "
                 "with --accurate 4; 0: every node; plan --landscape and --slice always search every node)")
      ->check(CLI::Range(0, 8));
  cmd.add_option("--accessory-n", s.accessory_n, "accessory grid step pi/2^n")->check(CLI::Range(1, 8));
  cmd.add_option("--basis", f.basis,
                 "simplified planner's basis: paper-mean (the paper's 8 directions) or two-rings (13)")
      ->check(CLI::IsMember({"paper-mean", "two-rings"}));
  cmd.add_option("--basis-aperture", f.basis_aperture_deg,
                 "cone aperture of the simplified planner's basis light volumes, deg (the renderer keeps the "
                 "scene's; docs/speed-accuracy.md)")
      ->check(finiteRange(1.0, 150.0));
  cmd.add_option("--accurate-check", s.accurate_check,
                 "simplified planner: re-rank its best K key maxima by the accurate objective, a light volume "
                 "each (0: off, section 5's search alone)")
      ->check(CLI::Range(0, 64));
  cmd.add_option("--check-separation", f.check_separation_deg,
                 "simplified planner: the maxima it checks at least this far apart, deg (default 11.25 with "
                 "--phases above 1, else 0: its best ones wherever they lie; docs/accuracy.md)")
      ->check(finiteRange(0.0, 90.0));
  cmd.add_option("--check-rounds", s.check_rounds,
                 "simplified planner: corrected rounds after the check, 3 more maxima each, ranked with the "
                 "simplified landscape's lean fitted on the checked ones (default 4 when every key node is "
                 "evaluated, else 0; docs/accuracy.md)")
      ->check(CLI::Range(0, 16));
  cmd.add_flag("--accurate-climb,!--no-accurate-climb", s.accurate_climb,
               "after the check, climb the accurate objective on the key grid (default on)");
  cmd.add_option("--view-size", s.view_size, "planner image size (pixels per side)")->check(CLI::Range(16, 1024));
  cmd.add_option("--phases", s.phases,
                 "plan the key on the objective averaged over M x M sub-pixel camera offsets (the objective "
                 "aliases on the planner's pixels; docs/stability.md section 4); about M^2 times the key's cost")
      ->check(CLI::Range(1, 8));
  cmd.add_option("--device", f.device,
                 "where the key slices and the planner's light volumes are computed: cpu, opencl[:N] (N from keylight "
                 "info --devices) or auto (an OpenCL GPU when there is one, else cpu); the results are the same to "
                 "rounding")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            try {
              parseSliceDevice(text);
              return {};
            } catch (const std::invalid_argument& e) {
              return e.what();
            }
          },
          "DEVICE"));
  cmd.add_option("--light-volume", s.light_volume,
                 "basis light-volume resolution of the simplified planner (default: from the scene's footprint "
                 "in the planner image, at most 64 and the scene's; the accurate check and --accurate use the "
                 "scene's)")
      ->check(CLI::Range(0, 1024));
}

}  // namespace keylight::cli
