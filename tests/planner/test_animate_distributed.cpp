// One animation job split over processes gives the one-process output, byte for byte:
// the batch stages of a job queue (`animate --stage slices|path|frames --frames A-B`
// over one cache folder), and `mpirun -np 2 keylight animate` when keylight is built with
// MPI (then these tests run, never skip). A rank killed mid-run leaves a cache from
// which a rerun with another number of processes reuses every finished piece.

#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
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

bool builtWithMpi() { return std::string(KEYLIGHT_MPIEXEC).size() > 0; }

// Two ranks on this machine, whatever its core count, as root too (CI containers).
std::vector<std::string> mpiLauncher(int ranks) {
  std::vector<std::string> l = {KEYLIGHT_MPIEXEC, "-n", std::to_string(ranks)};
  if (std::system((test::shellQuoted(KEYLIGHT_MPIEXEC) + " --version 2>&1 | grep -qiE 'open-?mpi|openrte'").c_str()) ==
      0) {
    l.push_back("--oversubscribe");
    if (::getuid() == 0) l.push_back("--allow-run-as-root");
    // Under the sanitizer run (scripts/sanitize.sh) the ranks keep AddressSanitizer's
    // checks but not LeakSanitizer's: Open MPI holds allocations past MPI_Finalize in
    // plug-ins it has unloaded, which no suppression can name.
    if (const char* asan = std::getenv("ASAN_OPTIONS")) {
      l.push_back("-x");
      l.push_back(std::string("ASAN_OPTIONS=") + asan + ":detect_leaks=0");
    }
  }
  return l;
}

// Every file under folder (relative name -> bytes), the cache's bookkeeping left out.
std::vector<std::pair<std::string, std::string>> outputs(const fs::path& folder) {
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& e : fs::recursive_directory_iterator(folder)) {
    const std::string name = fs::relative(e.path(), folder).string();
    if (e.is_regular_file() && name.rfind("cache", 0) != 0) files.emplace_back(name, readText(e.path()));
  }
  std::sort(files.begin(), files.end());
  return files;
}

class DistributedAnimate : public ::testing::Test {
 protected:
  void SetUp() override {
    dir =
        test::scratchDir(std::string("distributed-") + ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                         "-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    test::writeBallAnimationFiles(dir);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::vector<std::string> animateArgs(const fs::path& out, std::vector<std::string> extra = {},
                                       const std::string& fps = "8") const {
    std::vector<std::string> a = test::ballAnimateArgs(dir, out, fps);
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  CliResult run(const std::vector<std::string>& args, const std::vector<std::string>& launcher = {}) const {
    return test::runCli(args, dir, launcher);
  }
  // The one-process run every split run is held to.
  std::vector<std::pair<std::string, std::string>> reference(const std::string& fps = "8") const {
    const CliResult r = run(animateArgs(dir / "reference", {}, fps));
    EXPECT_EQ(r.status, 0) << r.err;
    return outputs(dir / "reference");
  }
  void expectOneLineFailure(const CliResult& r, const std::string& names) const {
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << "does not name \"" << names << "\": " << r.err;
  }
  fs::path dir;
};

// A job queue's stages, each frame range a separate process, then the plain command,
// which finds every piece done and writes the outputs.
TEST_F(DistributedAnimate, BatchStagesGiveTheOneProcessOutput) {
  const auto expected = reference();
  const fs::path out = dir / "staged";
  for (const std::vector<std::string>& stage : {std::vector<std::string>{"--stage", "slices", "--frames", "0-3"},
                                                {"--stage", "slices", "--frames", "4-"},
                                                {"--stage", "path"},
                                                {"--stage", "frames", "--frames", "0-5"},
                                                {"--stage", "frames", "--frames", "6-8"}}) {
    const CliResult r = run(animateArgs(out, stage));
    ASSERT_EQ(r.status, 0) << stage[1] << ": " << r.err;
    EXPECT_FALSE(fs::exists(out / "lightpath.json")) << "a stage wrote the job's outputs";
  }
  EXPECT_EQ(fs::exists(out / "frames" / "0005.png"), true);
  const CliResult last = run(animateArgs(out));
  ASSERT_EQ(last.status, 0) << last.err;
  EXPECT_NE(last.out.find("0 computed, 9 reused"), std::string::npos) << last.out;
  EXPECT_NE(last.out.find("(0, 9 reused)"), std::string::npos) << last.out;
  EXPECT_NE(last.out.find("0 rendered, 9 reused"), std::string::npos) << last.out;
  EXPECT_EQ(outputs(out), expected);
}

TEST_F(DistributedAnimate, StagesOutOfOrderFailInOneLineAndWriteNothing) {
  const fs::path out = dir / "staged";
  CliResult r = run(animateArgs(out, {"--stage", "path"}));
  expectOneLineFailure(r, "frames 0-8");
  EXPECT_NE(r.err.find("--stage slices"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "cache" / "key_path.json"));
  expectOneLineFailure(run(animateArgs(out, {"--stage", "frames"})), "--stage path");
  EXPECT_FALSE(fs::exists(out / "frames"));

  // Slices of part of the job: the path names exactly the frames still missing.
  ASSERT_EQ(run(animateArgs(out, {"--stage", "slices", "--frames", "0-2"})).status, 0);
  ASSERT_EQ(run(animateArgs(out, {"--stage", "slices", "--frames", "6"})).status, 0);
  r = run(animateArgs(out, {"--stage", "path"}));
  expectOneLineFailure(r, "frames 3-5, 7-8");

  // A key path planned with other settings is not used for these frames.
  ASSERT_EQ(run(animateArgs(out, {"--stage", "slices"})).status, 0);
  ASSERT_EQ(run(animateArgs(out, {"--stage", "path", "--continuity", "c2"})).status, 0);
  expectOneLineFailure(run(animateArgs(out, {"--stage", "frames"})), "another scene, camera path");
  EXPECT_FALSE(fs::exists(out / "frames" / "0000.png"));

  expectOneLineFailure(run(animateArgs(out, {"--frames", "0-3"})), "--stage");
  expectOneLineFailure(run(animateArgs(out, {"--stage", "path", "--frames", "0-3"})), "no --frames");
  expectOneLineFailure(run(animateArgs(out, {"--stage", "render"})), "--stage render");
  expectOneLineFailure(run(animateArgs(out, {"--stage", "slices", "--frames", "20-30"})), "none of the job's frames");
  expectOneLineFailure(run(animateArgs(out, {"--stage", "slices", "--frames", "x"})), "--frames x");
}

// Two ranks: the same bytes as one process, progress from rank 0 alone counting the
// whole job's frames, and the ranks' balance reported.
TEST_F(DistributedAnimate, TwoMpiRanksGiveTheOneProcessOutput) {
  if (!builtWithMpi()) GTEST_SKIP() << "built without MPI";
  const auto expected = reference();
  const fs::path out = dir / "mpi";
  std::vector<std::string> args = animateArgs(out);
  args.erase(std::find(args.begin(), args.end(), "-q"));
  const CliResult r = run(args, mpiLauncher(2));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(outputs(out), expected);
  EXPECT_NE(r.out.find("9 computed, 0 reused"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ranks: 2, busy"), std::string::npos) << r.out;
  // Progress lines end at the job's totals, once each (rank 0 only prints).
  for (const std::string line : {"slices 9/9", "accessories 9/9", "frames 9/9"}) {
    std::size_t count = 0;
    for (std::size_t at = r.err.find(line); at != std::string::npos; at = r.err.find(line, at + 1)) ++count;
    EXPECT_EQ(count, 1u) << line << " in:\n" << r.err;
  }
  // The batch stages run shared by ranks too.
  const fs::path staged = dir / "mpi-staged";
  for (const std::vector<std::string>& stage :
       {std::vector<std::string>{"--stage", "slices"}, {"--stage", "path"}, {"--stage", "frames"}})
    ASSERT_EQ(run(animateArgs(staged, stage), mpiLauncher(2)).status, 0) << stage[1];
  ASSERT_EQ(run(animateArgs(staged)).status, 0);
  EXPECT_EQ(outputs(staged), expected);
}

TEST_F(DistributedAnimate, AProblemEveryRankHasIsPrintedOnce) {
  if (!builtWithMpi()) GTEST_SKIP() << "built without MPI";
  const fs::path out = dir / "mpi";
  const CliResult r = run(animateArgs(out, {"--continuity", "c3"}), mpiLauncher(2));
  EXPECT_NE(r.status, 0);
  std::size_t count = 0;
  for (std::size_t at = r.err.find("keylight: error:"); at != std::string::npos;
       at = r.err.find("keylight: error:", at + 1))
    ++count;
  EXPECT_EQ(count, 1u) << r.err;
  EXPECT_NE(r.err.find("c3"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "lightpath.json"));
}

// The pid of the keylight rank `rank` whose output folder is out, 0 while there is none.
pid_t rankPid(int rank, const fs::path& out) {
  const std::string want_rank = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank);
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string cmdline = readText(e.path() / "cmdline");
    if (cmdline.find(test::cliPath().string()) != 0 || cmdline.find(out.string()) == std::string::npos) continue;
    std::string environ = readText(e.path() / "environ");
    std::replace(environ.begin(), environ.end(), '\0', '\n');
    if (("\n" + environ).find("\n" + want_rank + "\n") != std::string::npos) return std::stoi(name);
  }
  return 0;
}

std::size_t countFiles(const fs::path& folder, const std::string& extension) {
  std::error_code ec;
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.path().extension() == extension && e.path().filename().string().front() != '.') ++n;
  return n;
}

// Rank 1 killed mid-run (once a few slices are done): the job stops without outputs, every
// cache entry is whole, and a rerun in one process reuses each finished slice and frame
// and gives the one-process output.
TEST_F(DistributedAnimate, ARankKilledMidRunLeavesACacheTheRerunReuses) {
  if (!builtWithMpi()) GTEST_SKIP() << "built without MPI";
  const std::string fps = "40";  // 41 frames: long enough to kill a rank among them
  const auto expected = reference(fps);
  const fs::path out = dir / "killed";
  std::string cmd;
  for (const auto& a : mpiLauncher(2)) cmd.append(test::shellQuoted(a)).append(" ");
  cmd.append(test::shellQuoted(test::cliPath().string()));
  for (const auto& a : animateArgs(out, {}, fps)) cmd.append(" ").append(test::shellQuoted(a));
  const fs::path status_file = dir / "status";
  const std::string background = "(" + cmd + " >/dev/null 2>" + test::shellQuoted((dir / "mpi-err").string()) +
                                 "; echo $? > " + test::shellQuoted(status_file.string()) + ") &";
  ASSERT_EQ(std::system(background.c_str()), 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  bool killed = false;
  while (!fs::exists(status_file) && std::chrono::steady_clock::now() < deadline) {
    if (countFiles(out / "cache" / "slices", ".json") >= 4) {
      if (const pid_t pid = rankPid(1, out)) {
        killed = ::kill(pid, SIGKILL) == 0;
        break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(killed) << "the job ended before a rank could be killed";
  while (!fs::exists(status_file) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(readText(status_file), "0\n") << "mpirun did not report the killed rank";
  EXPECT_FALSE(fs::exists(out / "lightpath.json"));

  // Whole entries only: each slice header beside its complete data. (A process killed
  // while writing leaves its temporary, a dot file no reader looks at.)
  std::size_t finished = 0;
  for (const auto& e : fs::directory_iterator(out / "cache" / "slices")) {
    if (e.path().extension() != ".json" || e.path().filename().string().front() == '.') continue;
    fs::path raw = e.path();
    raw.replace_extension(".raw");
    ASSERT_TRUE(fs::exists(raw)) << e.path();
    EXPECT_EQ(fs::file_size(raw) % sizeof(float), 0u);
    ++finished;
  }
  ASSERT_GE(finished, 4u);
  // A frame counts as finished once its stamp is written, after its image.
  const std::size_t frames_done = countFiles(out / "cache" / "frames", ".stamp");
  const CliResult rerun = run(animateArgs(out, {}, fps));
  ASSERT_EQ(rerun.status, 0) << rerun.err;
  EXPECT_NE(rerun.out.find(std::to_string(41 - finished) + " computed, " + std::to_string(finished) + " reused"),
            std::string::npos)
      << rerun.out;
  EXPECT_NE(rerun.out.find(std::to_string(41 - frames_done) + " rendered, " + std::to_string(frames_done) + " reused"),
            std::string::npos)
      << rerun.out;
  EXPECT_EQ(outputs(out), expected);  // the rerun removed the killed rank's temporaries
}

}  // namespace
}  // namespace keylight
