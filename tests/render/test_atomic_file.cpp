// Atomic writes: a file is whole or absent, and the temporaries a killed writer leaves
// are removed only when their process is gone.

#include <keylight/render/atomic_file.h>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_data.h"

namespace keylight {
namespace {
namespace fs = std::filesystem;

// A pid no process has now: a child that has exited and been reaped.
pid_t deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  return child;
}

TEST(AtomicFile, AFailedWriteLeavesNothingAndStaleTemporariesOfDeadWritersGo) {
  const fs::path dir = test::scratchDir("atomic-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EXPECT_THROW(writeFileAtomically(dir / "a.json",
                                   [](const fs::path& tmp) {
                                     std::ofstream(tmp) << "half";
                                     throw std::runtime_error("disk full");
                                   }),
               std::runtime_error);
  EXPECT_TRUE(fs::is_empty(dir));
  writeFileAtomically(dir / "a.json", [](const fs::path& tmp) { std::ofstream(tmp) << "{}"; });
  EXPECT_TRUE(fs::exists(dir / "a.json"));

  const std::string dead = std::to_string(deadPid()), alive = std::to_string(::getpid());
  for (const std::string& name : std::vector<std::string>{".0007.tmp" + dead + "-3.png", ".0008.tmp" + alive + "-1.png",
                                                          ".hidden", ".x.tmpabc-1.png"})
    std::ofstream(dir / name) << "x";
  EXPECT_EQ(removeStaleTemporaries(dir), 1);
  EXPECT_FALSE(fs::exists(dir / (".0007.tmp" + dead + "-3.png")));
  EXPECT_TRUE(fs::exists(dir / (".0008.tmp" + alive + "-1.png")));  // its writer still runs
  EXPECT_TRUE(fs::exists(dir / ".hidden"));
  EXPECT_TRUE(fs::exists(dir / ".x.tmpabc-1.png"));
  EXPECT_TRUE(fs::exists(dir / "a.json"));
  EXPECT_EQ(removeStaleTemporaries(dir / "missing"), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace keylight
