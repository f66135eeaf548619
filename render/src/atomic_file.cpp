#include <keylight/render/atomic_file.h>

#include <atomic>
#include <fstream>
#include <stdexcept>
#include <string>

#include <unistd.h>

namespace keylight {
namespace fs = std::filesystem;

void removeQuietly(const fs::path& file) {
  std::error_code ec;
  fs::remove(file, ec);
}

void writeFileAtomically(const fs::path& file, const std::function<void(const fs::path&)>& write) {
  static std::atomic<unsigned> counter{0};
  const fs::path folder = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw std::runtime_error(file.string() + ": cannot write: folder " + folder.string() + " does not exist");
  }
  if (fs::is_directory(file, ec)) {
    throw std::runtime_error(file.string() + ": cannot write: it is a folder");
  }
  const fs::path temporary = folder / ("." + file.stem().string() + ".tmp" + std::to_string(::getpid()) + "-" +
                                       std::to_string(counter++) + file.extension().string());
  {
    // Probe writability first so the error names the destination, not the temp name.
    std::ofstream probe(temporary, std::ios::binary);
    if (!probe) {
      throw std::runtime_error(file.string() + ": cannot write: folder " + folder.string() + " is not writable");
    }
  }
  try {
    write(temporary);
  } catch (...) {
    removeQuietly(temporary);
    throw;
  }
  fs::rename(temporary, file, ec);
  if (ec) {
    removeQuietly(temporary);
    throw std::runtime_error(file.string() + ": cannot write: " + ec.message());
  }
}

}  // namespace keylight
