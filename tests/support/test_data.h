#pragma once
// Where tests find the shared data sets and the keylight program.

#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

namespace keylight::test {

// KEYLIGHT_DATA_DIR if set, else ../shared/data beside the source tree.
inline std::filesystem::path dataDir() {
  if (const char* env = std::getenv("KEYLIGHT_DATA_DIR"); env && *env) return env;
  return KEYLIGHT_DEFAULT_DATA_DIR;
}

inline std::filesystem::path cliPath() {
  if (const char* env = std::getenv("KEYLIGHT_CLI"); env && *env) return env;
  return KEYLIGHT_CLI_PATH;
}

// A fresh empty folder under the system temp folder, unique per process and call (ctest
// runs tests in parallel processes, so the name carries the process id).
inline std::filesystem::path scratchDir(const std::string& name) {
  static int counter = 0;
  auto dir = std::filesystem::temp_directory_path() /
             ("keylight-test-" + name + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace keylight::test
