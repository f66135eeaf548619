// `keylight animate` and `keylight plot` end to end on a small analytic scene: the
// outputs, the error contract (one line, non-zero exit, nothing written), and a killed
// run started again (outputs removed) giving byte-identical outputs from its cache.

#include <keylight/planner/light_path.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/render/image_io.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "analytic_scenes.h"
#include "ball_scene.h"
#include "cli_run.h"
#include "test_data.h"

namespace keylight {
namespace {
namespace fs = std::filesystem;

using test::CliResult;
using test::readText;

class AnimateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::scratchDir(std::string("animate-") + ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                           "-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    test::writeBallAnimationFiles(dir);
    out = dir / "out";
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  CliResult run(const std::vector<std::string>& args) const { return test::runCli(args, dir); }

  std::vector<std::string> animateArgs(std::vector<std::string> extra = {}) const {
    std::vector<std::string> a = test::ballAnimateArgs(dir, out, "6");
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  void expectCleanFailure(const CliResult& r, const std::string& names) const {
    EXPECT_NE(r.status, 0) << r.err;
    EXPECT_EQ(r.err.rfind("keylight: error: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << "does not name \"" << names << "\": " << r.err;
    EXPECT_FALSE(fs::exists(out / "lightpath.json"));
    EXPECT_FALSE(fs::exists(out / "frames"));
  }
  fs::path dir, out;
};

TEST_F(AnimateCli, WritesPathFramesPlotAndReproducesAfterAKill) {
  const CliResult r = run(animateArgs());
  ASSERT_EQ(r.status, 0) << r.err;
  // 1 s at 6 fps: frames 0..6.
  for (int f = 0; f <= 6; ++f) {
    const fs::path png = out / "frames" / ("000" + std::to_string(f) + ".png");
    ASSERT_TRUE(fs::exists(png)) << png;
  }
  EXPECT_FALSE(fs::exists(out / "frames" / "0007.png"));
  const ImageData frame = readImage(out / "frames" / "0003.png");
  EXPECT_EQ(frame.width, 40);
  EXPECT_TRUE(fs::file_size(out / "lightpath.png") > 1000);
  EXPECT_NE(readText(out / "lightpath.svg").find("<svg"), std::string::npos);
  const LightPath path = readLightPath(out / "lightpath.json");
  ASSERT_EQ(path.frames.size(), 7u);
  EXPECT_EQ(path.frames[3].image, "frames/0003.png");
  const SearchVolume volume = readSearchVolume(out / "search_volume.json");
  EXPECT_EQ(volume.frame_count, 7);
  EXPECT_EQ(volume.grid.size(), path.grid.size());

  // A run killed late (outputs and one frame gone) started again: same bytes, from cache.
  const std::string json = readText(out / "lightpath.json");
  const std::string frame_bytes = readText(out / "frames" / "0004.png");
  fs::remove(out / "lightpath.json");
  fs::remove(out / "frames" / "0004.png");
  fs::remove(out / "search_volume.raw");
  const CliResult again = run(animateArgs({"--threads", "1"}));
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(readText(out / "lightpath.json"), json);
  EXPECT_EQ(readText(out / "frames" / "0004.png"), frame_bytes);
  EXPECT_NE(again.out.find("0 computed, 7 reused"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("1 rendered, 6 reused"), std::string::npos) << again.out;

  // plot redraws from the light path alone.
  fs::remove(out / "lightpath.png");
  const CliResult plot = run({"plot", (out / "lightpath.json").string(), "-o", (dir / "replot").string(), "-q"});
  ASSERT_EQ(plot.status, 0) << plot.err;
  EXPECT_TRUE(fs::exists(dir / "replot.png"));
  EXPECT_TRUE(fs::exists(dir / "replot.svg"));
}

// The slice engine's OpenCL backend (PoCL's CPU device in CI) plans the same animation
// as the CPU backend: the same key node per frame, the path's values to rounding, the
// same accessory lights and the same frames. It must run wherever OpenCL is built in.
TEST_F(AnimateCli, OnOpenClThePathLightsAndFramesAreTheCpus) {
  if (!builtWithOpenCl()) GTEST_SKIP() << "built without OpenCL";
  const fs::path cpu_out = dir / "cpu";
  const CliResult cpu = run(animateArgs({"--device", "cpu"}));
  ASSERT_EQ(cpu.status, 0) << cpu.err;
  fs::rename(out, cpu_out);
  const CliResult gpu = run(animateArgs({"--device", "opencl"}));
  ASSERT_EQ(gpu.status, 0) << gpu.err;
  const LightPath a = readLightPath(cpu_out / "lightpath.json"), b = readLightPath(out / "lightpath.json");
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t f = 0; f < a.frames.size(); ++f) {
    EXPECT_EQ(b.frames[f].key_node, a.frames[f].key_node) << "frame " << f;
    EXPECT_NEAR(b.frames[f].key_value, a.frames[f].key_value, 1e-4 * std::abs(a.frames[f].key_value)) << f;
    for (const auto& [fa, fb] :
         {std::pair{&a.frames[f].fills, &b.frames[f].fills}, std::pair{&a.frames[f].details, &b.frames[f].details}}) {
      ASSERT_EQ(fb->size(), fa->size()) << "frame " << f;
      for (std::size_t l = 0; l < fa->size(); ++l) {
        EXPECT_EQ((*fb)[l].light.direction.lon, (*fa)[l].light.direction.lon) << f << ", " << l;
        EXPECT_EQ((*fb)[l].light.direction.lat, (*fa)[l].light.direction.lat) << f << ", " << l;
        EXPECT_EQ((*fb)[l].light.intensity, (*fa)[l].light.intensity) << f << ", " << l;
      }
    }
    const std::string png = "frames/000" + std::to_string(f) + ".png";
    EXPECT_EQ(readText(out / png), readText(cpu_out / png)) << png;
  }
  EXPECT_NE(gpu.out.find("on opencl: "), std::string::npos) << gpu.out;
}

// `keylight plan` with its light volumes and key slices on OpenCL writes the rig the CPU
// writes, byte for byte: the simplified planner (basis, slices, accurate check on the
// device) and the accurate one (a light volume per candidate on the device).
TEST_F(AnimateCli, PlanOnOpenClWritesTheCpusRig) {
  if (!builtWithOpenCl()) GTEST_SKIP() << "built without OpenCL";
  for (const std::vector<std::string>& mode : {std::vector<std::string>{}, std::vector<std::string>{"--accurate"}}) {
    std::vector<std::string> rigs;
    for (const char* device : {"cpu", "opencl"}) {
      const fs::path rig = dir / (std::string("rig-") + device + ".json");
      std::vector<std::string> args = {"plan", (dir / "scene.json").string(), "-o", rig.string(), "--device", device,
                                       "-q"};
      args.insert(args.end(), mode.begin(), mode.end());
      const CliResult r = run(args);
      ASSERT_EQ(r.status, 0) << r.err;
      rigs.push_back(readText(rig));
    }
    EXPECT_EQ(rigs[1], rigs[0]) << (mode.empty() ? "simplified" : "accurate");
    EXPECT_NE(rigs[0].find("\"key\""), std::string::npos) << rigs[0];
  }
}

// The OpenCL program's binary is cached on disk: written by the first run, read by the
// next, and a damaged cache file is rebuilt from source, not an error.
TEST_F(AnimateCli, TheOpenClProgramCacheIsWrittenReusedAndRepaired) {
  if (!builtWithOpenCl()) GTEST_SKIP() << "built without OpenCL";
  const fs::path cache = dir / "cache-home";
  ::setenv("KEYLIGHT_CACHE_DIR", cache.c_str(), 1);
  const std::vector<std::string> plan = {"plan",        (dir / "scene.json").string(),
                                         "-o",          (dir / "rig.json").string(),
                                         "--device",    "opencl",
                                         "--view-size", "24",
                                         "--key-n",     "4",
                                         "-q"};
  const CliResult first = run(plan);
  ASSERT_EQ(first.status, 0) << first.err;
  std::vector<fs::path> binaries;
  for (const auto& e : fs::directory_iterator(cache / "opencl")) binaries.push_back(e.path());
  ASSERT_EQ(binaries.size(), 1u);
  EXPECT_GT(fs::file_size(binaries[0]), 0u);
  const std::string rig = readText(dir / "rig.json");
  const auto written = fs::last_write_time(binaries[0]);
  const CliResult second = run(plan);
  ASSERT_EQ(second.status, 0) << second.err;
  EXPECT_EQ(fs::last_write_time(binaries[0]), written);  // read, not rebuilt
  EXPECT_EQ(readText(dir / "rig.json"), rig);
  std::ofstream(binaries[0], std::ios::binary | std::ios::trunc) << "not a program";
  const CliResult repaired = run(plan);
  ::unsetenv("KEYLIGHT_CACHE_DIR");
  ASSERT_EQ(repaired.status, 0) << repaired.err;
  EXPECT_EQ(readText(dir / "rig.json"), rig);
  EXPECT_NE(readText(binaries[0]), "not a program");
}

TEST_F(AnimateCli, InfoListsTheOpenClDevicesAndWhatAutoTakes) {
  const CliResult r = run({"info", "--devices"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("--device auto: "), std::string::npos) << r.out;
  const std::vector<OpenClDeviceInfo> devices = openClDevices();
  for (const OpenClDeviceInfo& d : devices)
    EXPECT_NE(r.out.find("opencl:" + std::to_string(d.index) + "  " + d.platform + " / " + d.name), std::string::npos)
        << r.out;
  if (devices.empty()) {
    EXPECT_NE(r.out.find("OpenCL: "), std::string::npos) << r.out;
  }
  const CliResult neither = run({"info"});
  EXPECT_EQ(neither.status, 1);
  EXPECT_NE(neither.err.find("--devices"), std::string::npos) << neither.err;
}

// `--device auto` asks a child process (`keylight info --devices`) whether there is a
// GPU, so that a run that takes the CPU never loads an OpenCL driver (PoCL's libraries
// would stay resident for the whole run). The dynamic loader's log of each process
// (LD_DEBUG=files, one file per pid) shows which loaded the driver.
TEST_F(AnimateCli, AutoDeviceThatTakesTheCpuLoadsNoOpenClDriver) {
  if (!builtWithOpenCl()) GTEST_SKIP() << "built without OpenCL";
  const CliResult info = run({"info", "--devices"});
  if (info.out.find("--device auto: cpu") == std::string::npos) GTEST_SKIP() << "auto takes a GPU here";
  const fs::path log = dir / "ld", pid_file = dir / "pid";
  const std::string cmd = "LD_DEBUG=files LD_DEBUG_OUTPUT=" + test::shellQuoted(log.string()) + " sh -c 'echo $$ > " +
                          pid_file.string() + "; exec \"$0\" \"$@\"' " + test::shellQuoted(test::cliPath().string()) +
                          " plan " + test::shellQuoted((dir / "scene.json").string()) + " -o " +
                          test::shellQuoted((dir / "rig.json").string()) +
                          " --key-n 4 --accessory-n 3 --view-size 24 -q > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string pid = readText(pid_file).substr(0, readText(pid_file).find('\n'));
  const std::string own = readText(fs::path(log.string() + "." + pid));
  ASSERT_NE(own.find("libOpenCL"), std::string::npos) << "not the log of keylight plan";
  EXPECT_EQ(own.find("libpocl"), std::string::npos) << "the planning process loaded PoCL";
  // The child did look (when PoCL is installed, its log shows it loaded).
  bool child_looked = false;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind("ld.", 0) == 0 && e.path().filename().string() != "ld." + pid)
      child_looked = child_looked || readText(e.path()).find("libOpenCL") != std::string::npos;
  EXPECT_TRUE(child_looked);
}

TEST_F(AnimateCli, AnUnusableDeviceIsOneLineAndNothingIsWritten) {
  expectCleanFailure(run(animateArgs({"--device", "opencl:99"})), "opencl:99");
  EXPECT_FALSE(fs::exists(out));
  const CliResult bad = run(animateArgs({"--device", "gpu"}));
  EXPECT_EQ(bad.status, 2) << bad.err;  // a usage error
  EXPECT_NE(bad.err.find("gpu"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(out));
}

// Each frame of an animation is planned as `keylight plan` plans its camera: with the
// path left free (a speed bound no frame reaches), every frame's key node is the key
// `plan` picks for that frame's camera, accurate check and coarse-to-fine search included.
TEST_F(AnimateCli, FreePathKeysAreThePlanCommandsKeys) {
  const std::vector<std::string> planner_flags = {"--key-n", "6", "--coarse-n", "3", "--view-size", "24"};
  std::vector<std::string> args = {"animate",
                                   (dir / "scene.json").string(),
                                   "--path",
                                   (dir / "orbit.json").string(),
                                   "-o",
                                   out.string(),
                                   "--fps",
                                   "3",
                                   "--max-speed",
                                   "100000",
                                   "--no-accessories",
                                   "--no-render",
                                   "-q"};
  args.insert(args.end(), planner_flags.begin(), planner_flags.end());
  const CliResult a = run(args);
  ASSERT_EQ(a.status, 0) << a.err;
  const nlohmann::json path = nlohmann::json::parse(readText(out / "lightpath.json"));
  ASSERT_EQ(path.at("frames").size(), 4u);
  int keys_off_the_headlight = 0;
  for (const auto& frame : path.at("frames")) {
    const int k = frame.at("frame").get<int>();
    nlohmann::json scene = nlohmann::json::parse(readText(dir / "scene.json"));
    scene["camera"] = frame.at("camera");
    const fs::path scene_k = dir / ("scene-" + std::to_string(k) + ".json");
    std::ofstream(scene_k) << scene.dump();
    std::vector<std::string> plan = {"plan", scene_k.string(), "-o", (dir / "rig.json").string(), "-q"};
    plan.insert(plan.end(), planner_flags.begin(), planner_flags.end());
    const CliResult p = run(plan);
    ASSERT_EQ(p.status, 0) << p.err;
    const nlohmann::json key = nlohmann::json::parse(readText(dir / "rig.json")).at("lights").at(0);
    const nlohmann::json& node = frame.at("key").at("node_direction");
    EXPECT_NEAR(key.at("longitude").get<double>(), node.at("longitude").get<double>(), 1e-9) << "frame " << k;
    EXPECT_NEAR(key.at("latitude").get<double>(), node.at("latitude").get<double>(), 1e-9) << "frame " << k;
    EXPECT_EQ(frame.at("key").at("node"), frame.at("optimum").at("node")) << "a free path takes each frame's optimum";
    if (key.at("latitude").get<double>() > 1.0) ++keys_off_the_headlight;
  }
  // The property is only worth testing where the keys are not all at the grid's pole.
  EXPECT_GT(keys_off_the_headlight, 0);
}

TEST_F(AnimateCli, FrameRangeAndContinuity) {
  const CliResult r = run(animateArgs({"--frame", "2-4", "--continuity", "c2", "--no-render"}));
  ASSERT_EQ(r.status, 0) << r.err;
  const LightPath path = readLightPath(out / "lightpath.json");
  ASSERT_EQ(path.frames.size(), 3u);
  EXPECT_EQ(path.frames.front().frame, 2);
  EXPECT_EQ(path.continuity, "c2");
  EXPECT_FALSE(fs::exists(out / "frames"));
}

// --phases: the slices on the mean objective over sub-pixel phases, cached apart from the
// one-view slices (a rerun without it computes its own).
TEST_F(AnimateCli, PhaseAveragedSlicesAreCachedApart) {
  const CliResult phased = run(animateArgs({"--frame", "0-2", "--phases", "2", "--no-render", "--no-accessories"}));
  ASSERT_EQ(phased.status, 0) << phased.err;
  EXPECT_NE(phased.out.find("3 computed, 0 reused"), std::string::npos) << phased.out;
  const SearchVolume with_phases = readSearchVolume(out / "search_volume.json");
  const CliResult plain = run(animateArgs({"--frame", "0-2", "--no-render", "--no-accessories"}));
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_NE(plain.out.find("3 computed, 0 reused"), std::string::npos) << plain.out;
  const SearchVolume without = readSearchVolume(out / "search_volume.json");
  ASSERT_EQ(with_phases.value.size(), without.value.size());
  EXPECT_NE(with_phases.value, without.value);
  fs::remove_all(out);
  expectCleanFailure(run(animateArgs({"--phases", "0"})), "--phases");
}

TEST_F(AnimateCli, EncodesAVideoWhenFfmpegIsPresent) {
  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) GTEST_SKIP() << "ffmpeg not installed";
  std::vector<std::string> args = animateArgs({"--frame", "0-2", "--no-accessories"});
  args.erase(std::find(args.begin(), args.end(), "--no-video"));
  const CliResult r = run(args);
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_TRUE(fs::exists(out / "animation.mp4"));
  EXPECT_GT(fs::file_size(out / "animation.mp4"), 100u);
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_NE(e.path().filename().string().front(), '.') << "temporary left: " << e.path();
}

TEST_F(AnimateCli, BadInputFailsCleanly) {
  expectCleanFailure(run(animateArgs({"--frame", "3-99"})), "--frame");
  expectCleanFailure(run(animateArgs({"--continuity", "c3"})), "c3");
  expectCleanFailure(run(animateArgs({"--max-accel", "10"})), "--max-accel");
  expectCleanFailure(run(animateArgs({"--basis", "mean"})), "mean");
  expectCleanFailure(run(animateArgs({"--basis-aperture", "200"})), "--basis-aperture");
  std::ofstream(dir / "bad.json") << R"({"type": "orbit", "Distance": 90})";
  const auto args = std::vector<std::string>{
      "animate", (dir / "scene.json").string(), "--path", (dir / "bad.json").string(), "-o", out.string(), "-q"};
  expectCleanFailure(run(args), "bad.json");
  // The scene has no camera path of its own.
  expectCleanFailure(run({"animate", (dir / "scene.json").string(), "-o", out.string(), "-q"}), "camera path");
  // An orbit of 90 deg in 1 s under a world-frame bound of 1 deg/s: infeasible, and the
  // message names the slowest feasible speed.
  const CliResult slow = run(animateArgs({"--max-speed", "1"}));
  expectCleanFailure(slow, "slowest feasible speed");
  // --relax accepts it at that speed.
  const CliResult relaxed = run(animateArgs({"--max-speed", "1", "--relax", "--no-render"}));
  ASSERT_EQ(relaxed.status, 0) << relaxed.err;
  EXPECT_EQ(readLightPath(out / "lightpath.json").bound_source, "relaxed");
}

}  // namespace
}  // namespace keylight
