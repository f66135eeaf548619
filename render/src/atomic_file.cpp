#include <keylight/render/atomic_file.h>

#include <atomic>
#include <fstream>
#include <stdexcept>
#include <string>

#include <signal.h>
#include <unistd.h>

#include <cerrno>

namespace keylight {
namespace fs = std::filesystem;

void removeQuietly(const fs::path& file) {
  std::error_code ec;
  fs::remove(file, ec);
}

void writeTextFileAtomically(const fs::path& file, const std::string& text) {
  writeFileAtomically(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw std::runtime_error(file.string() + ": cannot write");
  });
}

int removeStaleTemporaries(const fs::path& folder) {
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    // ".STEM.tmpPID-N.EXT", as writeFileAtomically names them.
    const std::string name = entry.path().filename().string();
    const auto tmp = name.rfind(".tmp");
    if (name.empty() || name.front() != '.' || tmp == std::string::npos || tmp == 0) continue;
    const auto dash = name.find('-', tmp);
    if (dash == std::string::npos) continue;
    const std::string pid_text = name.substr(tmp + 4, dash - tmp - 4);
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(pid_text);
    // kill(pid, 0) fails with ESRCH only when no such process exists.
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code remove_ec;
      if (fs::remove(entry.path(), remove_ec)) ++removed;
    }
  }
  return removed;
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
  // ".STEM.tmpPID-N.EXT" (removeStaleTemporaries reads it back). Appended piece by piece:
  // GCC 12 warns falsely (-Wrestrict) on "." + std::string&&.
  std::string name = ".";
  name.append(file.stem().string()).append(".tmp").append(std::to_string(::getpid())).append("-");
  name.append(std::to_string(counter++)).append(file.extension().string());
  const fs::path temporary = folder / name;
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
