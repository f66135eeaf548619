#pragma once
// Where tests find the shared data sets and the keylight program.

#include <cstdlib>
#include <filesystem>
#include <string>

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

// A fresh empty folder under the system temp folder, unique per test.
inline std::filesystem::path scratchDir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("keylight-test-" + name + "-" +
                                                       std::to_string(std::rand()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace keylight::test
