#pragma once
// What every fuzz target shares: the loaders' error contract and a scratch folder.
//
// A loader given any bytes either succeeds or throws std::runtime_error or
// std::invalid_argument (a "FILE: problem" message for the user). Anything else (another
// exception type, a crash, a sanitizer report, an allocation beyond the budget) is a
// finding: the target aborts so that libFuzzer records the input.

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include <unistd.h>

namespace keylight::fuzz {

// A folder of this process's own (libFuzzer may run several processes at once).
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("keylight-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void writeBytes(const std::filesystem::path& file, std::string_view bytes) {
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <class Load>
void expectContract(Load&& load) {
  try {
    load();
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "keylight fuzz: escaped the error contract: %s\n", e.what());
    std::abort();
  }
}

}  // namespace keylight::fuzz
