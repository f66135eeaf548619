#pragma once
// Memory needed before it is allocated: a command estimates what it will hold at its
// peak and refuses, with one line naming the need, the limit and the option that lowers
// it, what this machine cannot give, instead of being killed half-way (docs/rendering.md,
// "Memory budget").

#include <keylight/render/volume.h>

#include <glm/glm.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace keylight {

// The memory this process may use: the smallest of the system's MemAvailable plus what
// the process already holds (/proc/meminfo, /proc/self/status), the cgroup's limit
// (v2 memory.max, v1 memory.limit_in_bytes), and the environment variable
// KEYLIGHT_MEMORY_LIMIT (bytes, or with a K, M or G suffix), with the name of the one that
// binds. `bytes` is SIZE_MAX when none is known.
struct MemoryLimit {
  std::size_t bytes = static_cast<std::size_t>(-1);
  std::string source;  // "MemAvailable", "cgroup memory.max", "KEYLIGHT_MEMORY_LIMIT"
};
MemoryLimit memoryLimit();

// One item of an estimate: what it is and its bytes.
struct MemoryItem {
  std::string what;
  std::size_t bytes = 0;
};

struct MemoryEstimate {
  std::vector<MemoryItem> items;
  MemoryEstimate& add(std::string what, std::size_t bytes) {
    items.push_back({std::move(what), bytes});
    return *this;
  }
  std::size_t total() const {
    std::size_t sum = 0;
    for (const auto& item : items) sum += item.bytes;
    return sum;
  }
};

// Bytes of the estimate's parts, for the commands.
std::size_t lightVolumeBytes(const glm::ivec3& volume_dims, int resolution);  // one LightVolume
// One ExtinctionGrid with `copies` of tau (ExtinctionGrid::tau_by_axis).
std::size_t extinctionGridBytes(const glm::ivec3& volume_dims, int resolution, int copies = 3);
std::size_t frameBufferBytes(int width, int height);  // RenderResult + 8-bit copy

// "1.23 GiB", "45.6 MiB", "789 KiB".
std::string formatBytes(std::size_t bytes);

// Throws std::runtime_error "SUBJECT: needs N of memory (the largest parts), LIMIT_SOURCE
// allows M; HINT" when estimate.total() exceeds limit.bytes.
void checkMemory(const std::string& subject, const MemoryEstimate& estimate, const std::string& hint,
                 const MemoryLimit& limit = memoryLimit());

}  // namespace keylight
