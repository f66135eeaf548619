#pragma once
// Runs the keylight program from a test: its exit status and both streams.

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_data.h"

namespace keylight::test {

// For /bin/sh: in single quotes, a quote written as '\''.
inline std::string shellQuoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

inline std::string readText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct CliResult {
  int status = -1;  // exit status, or -1 when the program did not exit normally
  std::string out, err;
};

// keylight ARGS with stdout and stderr captured in `scratch` (a folder the test owns),
// started through launcher (an MPI launcher and its options) when one is given.
inline CliResult runCli(const std::vector<std::string>& args, const std::filesystem::path& scratch,
                        const std::vector<std::string>& launcher = {}) {
  std::string cmd;
  for (const auto& a : launcher) cmd.append(shellQuoted(a)).append(" ");
  cmd.append(shellQuoted(cliPath().string()));
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on " " + std::string&&.
  for (const auto& a : args) cmd.append(" ").append(shellQuoted(a));
  const std::filesystem::path out = scratch / "cli-stdout.txt", err = scratch / "cli-stderr.txt";
  cmd.append(" >").append(shellQuoted(out.string())).append(" 2>").append(shellQuoted(err.string()));
  const int raw = std::system(cmd.c_str());
  CliResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = readText(out);
  r.err = readText(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

}  // namespace keylight::test
