#include <keylight/render/memory_budget.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>

namespace keylight {
namespace {

// The value of "Key:   N kB" in a /proc file, in bytes, or 0.
std::size_t procKilobytes(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) != 0) continue;
    return static_cast<std::size_t>(std::strtoull(line.c_str() + key.size() + 1, nullptr, 10)) * 1024;
  }
  return 0;
}

// A number of bytes in a cgroup file ("max" or a missing file: none).
std::size_t cgroupBytes(const char* file) {
  std::ifstream in(file);
  std::string text;
  if (!(in >> text) || text == "max" || text.empty() || !std::isdigit(static_cast<unsigned char>(text[0])))
    return static_cast<std::size_t>(-1);
  const unsigned long long value = std::strtoull(text.c_str(), nullptr, 10);
  // cgroup v1 reports "no limit" as a huge page-rounded number.
  return value >= (1ull << 60) ? static_cast<std::size_t>(-1) : static_cast<std::size_t>(value);
}

std::size_t parseByteCount(const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !(value > 0.0))
    throw std::runtime_error("KEYLIGHT_MEMORY_LIMIT: bad value '" + text + "'");
  double scale = 1.0;
  const std::string suffix(end);
  if (suffix == "K" || suffix == "k" || suffix == "KiB")
    scale = 1024.0;
  else if (suffix == "M" || suffix == "MiB")
    scale = 1024.0 * 1024.0;
  else if (suffix == "G" || suffix == "GiB")
    scale = 1024.0 * 1024.0 * 1024.0;
  else if (!suffix.empty())
    throw std::runtime_error("KEYLIGHT_MEMORY_LIMIT: bad value '" + text + "' (bytes, or K, M, G)");
  return static_cast<std::size_t>(value * scale);
}

}  // namespace

MemoryLimit memoryLimit() {
  MemoryLimit limit;
  auto consider = [&](std::size_t bytes, const char* source) {
    if (bytes < limit.bytes) limit = {bytes, source};
  };
  // What the system can still give, plus what this process already holds (the estimate is
  // of the whole process's peak, which includes what it has now).
  if (const std::size_t available = procKilobytes("/proc/meminfo", "MemAvailable"); available > 0)
    consider(available + procKilobytes("/proc/self/status", "VmRSS"), "MemAvailable");
  consider(cgroupBytes("/sys/fs/cgroup/memory.max"), "cgroup memory.max");
  consider(cgroupBytes("/sys/fs/cgroup/memory/memory.limit_in_bytes"), "cgroup memory.limit_in_bytes");
  if (const char* env = std::getenv("KEYLIGHT_MEMORY_LIMIT"); env && *env)
    consider(parseByteCount(env), "KEYLIGHT_MEMORY_LIMIT");
  return limit;
}

std::size_t lightVolumeBytes(const glm::ivec3& volume_dims, int resolution) {
  const glm::ivec3 d = glm::min(volume_dims, glm::ivec3(std::max(resolution, 2)));
  return static_cast<std::size_t>(d.x) * d.y * d.z * sizeof(float);
}

std::size_t extinctionGridBytes(const glm::ivec3& volume_dims, int resolution, int copies) {
  return static_cast<std::size_t>(copies) * lightVolumeBytes(volume_dims, resolution);
}

std::size_t frameBufferBytes(int width, int height) {
  // RenderResult: rgba (16), depth, illuminance, ratio, opacity (4 each), normal (12);
  // then the 8-bit RGB image and the encoder's copy of it.
  return static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * (16 + 4 * 4 + 12 + 2 * 3);
}

std::string formatBytes(std::size_t bytes) {
  char text[32];
  const double b = static_cast<double>(bytes);
  if (b >= 1024.0 * 1024.0 * 1024.0)
    std::snprintf(text, sizeof text, "%.2f GiB", b / (1024.0 * 1024.0 * 1024.0));
  else if (b >= 1024.0 * 1024.0)
    std::snprintf(text, sizeof text, "%.1f MiB", b / (1024.0 * 1024.0));
  else
    std::snprintf(text, sizeof text, "%.0f KiB", b / 1024.0);
  return text;
}

void checkMemory(const std::string& subject, const MemoryEstimate& estimate, const std::string& hint,
                 const MemoryLimit& limit) {
  const std::size_t need = estimate.total();
  if (need <= limit.bytes) return;
  std::vector<MemoryItem> items = estimate.items;
  std::stable_sort(items.begin(), items.end(), [](const auto& a, const auto& b) { return a.bytes > b.bytes; });
  std::string parts;
  for (std::size_t i = 0; i < std::min<std::size_t>(items.size(), 3); ++i)
    parts += (i ? ", " : "") + items[i].what + " " + formatBytes(items[i].bytes);
  throw std::runtime_error(subject + ": needs " + formatBytes(need) + " of memory (" + parts + "), " + limit.source +
                           " allows " + formatBytes(limit.bytes) + (hint.empty() ? "" : "; " + hint));
}

}  // namespace keylight
