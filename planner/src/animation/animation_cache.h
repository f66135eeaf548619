#pragma once
// The animation's on-disk cache (docs/animation.md, "Cache"), shared by its stages: the
// fingerprints that key each entry, and the entries themselves (a frame's key-light
// slice, its accessory fit). Every entry is written atomically, data before header, so
// a killed process leaves each entry whole or absent; an entry that cannot be read, or
// whose key or camera differ, is a miss and the work is redone.

#include <keylight/planner/animation.h>

#include <tbb/parallel_for.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace keylight::animation_cache {

// FNV-1a, 64 bit: a stable fingerprint of the inputs of a cached result (not a security
// hash; a collision would need adversarial inputs).
class Fingerprint {
 public:
  Fingerprint& bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      h_ ^= p[i];
      h_ *= 1099511628211ull;
    }
    return *this;
  }
  template <class T>
  Fingerprint& add(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    return bytes(&value, sizeof(T));
  }
  Fingerprint& add(const std::string& s) {
    add(s.size());
    return bytes(s.data(), s.size());
  }
  // A large buffer (a volume's samples): FNV-1a over 8-byte words in blocks of 1 MiB,
  // in parallel, the blocks' hashes then added in order (the same value for any thread
  // count; 8 bytes a step instead of one).
  Fingerprint& largeBytes(const void* data, std::size_t size) {
    constexpr std::size_t kBlock = std::size_t{1} << 20;
    const auto* p = static_cast<const unsigned char*>(data);
    const std::size_t blocks = (size + kBlock - 1) / kBlock;
    std::vector<std::uint64_t> hashes(blocks);
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
      const std::size_t begin = b * kBlock, end = std::min(size, begin + kBlock);
      std::uint64_t h = 1469598103934665603ull;
      std::size_t i = begin;
      for (; i + 8 <= end; i += 8) {
        std::uint64_t word;
        std::memcpy(&word, p + i, 8);
        h = (h ^ word) * 1099511628211ull;
      }
      for (; i < end; ++i) h = (h ^ p[i]) * 1099511628211ull;
      hashes[b] = h;
    });
    add(size);
    return bytes(hashes.data(), hashes.size() * sizeof(std::uint64_t));
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

std::string hex(std::uint64_t v);
// The four-digit frame name of every per-frame file (0007.png, 0007.json).
std::string frameName(int frame);
// A cache entry that cannot be read is a miss, never an error: the work is redone.
std::optional<nlohmann::json> readJsonQuietly(const std::filesystem::path& file);

// Every plan setting that changes a view's key landscape or its accessory lights.
void addPlanSettings(Fingerprint& f, const PlanSettings& p);
// The key of every slice of one scene and plan (the camera is checked apart).
std::string sliceKey(const SceneData& data, const AnimationSettings& s);
// The key of one frame's accessory fit: the scene, the plan and the key light.
std::string accessoryKey(const SceneData& data, const AnimationSettings& s, const Light& key);

std::optional<std::vector<float>> loadCachedSlice(const std::filesystem::path& dir, int frame, const std::string& key,
                                                  const Camera& camera, std::size_t nodes);
void storeCachedSlice(const std::filesystem::path& dir, int frame, const std::string& key, const Camera& camera,
                      const std::vector<float>& values);

// One frame's accessory fit, when the file's key and camera match (file empty: none).
std::optional<AccessoryResult> loadCachedAccessories(const std::filesystem::path& file, const std::string& key,
                                                     const Camera& camera);
void storeCachedAccessories(const std::filesystem::path& file, const std::string& key, const Camera& camera,
                            const AccessoryResult& result);

PlannedLight planned(const AccessoryStep& s);
std::string continuityName(Continuity c);

}  // namespace keylight::animation_cache
