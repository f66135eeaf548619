#pragma once
// A scalar volume on a regular grid with (possibly anisotropic) spacing, its samples held
// in their own type: a uint8 CT costs one byte a voxel in memory, as on disk.

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace keylight {

// Sample type of a volume, on disk and in memory.
enum class ScalarType { UInt8, Int8, UInt16, Int16, Float32 };

std::string scalarTypeName(ScalarType type);  // "uint8", "int16", "float", ...
std::size_t scalarTypeSize(ScalarType type);

template <class T>
constexpr ScalarType scalarTypeOf() {
  if constexpr (std::is_same_v<T, std::uint8_t>)
    return ScalarType::UInt8;
  else if constexpr (std::is_same_v<T, std::int8_t>)
    return ScalarType::Int8;
  else if constexpr (std::is_same_v<T, std::uint16_t>)
    return ScalarType::UInt16;
  else if constexpr (std::is_same_v<T, std::int16_t>)
    return ScalarType::Int16;
  else {
    static_assert(std::is_same_v<T, float>, "unsupported sample type");
    return ScalarType::Float32;
  }
}

// Calls f(T{}) with the C++ type of `type`, so that a loop over samples is compiled once
// per type and dispatched once per volume, not per sample.
template <class F>
decltype(auto) dispatchScalarType(ScalarType type, F&& f) {
  switch (type) {
    case ScalarType::UInt8:
      return f(std::uint8_t{});
    case ScalarType::Int8:
      return f(std::int8_t{});
    case ScalarType::UInt16:
      return f(std::uint16_t{});
    case ScalarType::Int16:
      return f(std::int16_t{});
    case ScalarType::Float32:
      break;
  }
  return f(float{});
}

// The bytes of a volume's samples, in the host's byte order. Copies share the bytes: a
// Volume is a value that is cheap to copy, and the samples are not modified once the
// volume is built (a reader fills them, then hands the volume out). The bytes are either
// an allocation of their own or a read-only mapping of the file they were read from.
class SampleBuffer {
 public:
  SampleBuffer() = default;
  // An allocation of `bytes` bytes, not initialised; writable until shared.
  static SampleBuffer allocate(std::size_t bytes);
  // Bytes owned by `owner` (a file mapping, say), read-only.
  static SampleBuffer view(std::shared_ptr<const void> owner, const std::byte* data, std::size_t bytes);

  const std::byte* data() const { return data_; }
  std::size_t size() const { return size_; }
  bool writable() const { return writable_; }
  // Throws std::logic_error for a read-only buffer.
  std::byte* writableData();

 private:
  std::shared_ptr<const void> owner_;
  const std::byte* data_ = nullptr;
  std::size_t size_ = 0;
  bool writable_ = false;
};

// Voxel (i, j, k) has its centre at origin + (i, j, k) * spacing in world units; the
// sampled domain is the box [origin, origin + (dims - 1) * spacing] (ParaView's bounds).
struct Volume {
  glm::ivec3 dims{0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 origin{0.0};
  ScalarType source_type = ScalarType::Float32;  // the type the samples are held in
  SampleBuffer samples;                          // x fastest, then y, then z
  float min_value = 0.0f;
  float max_value = 0.0f;

  std::size_t voxelCount() const {
    return static_cast<std::size_t>(dims.x) * static_cast<std::size_t>(dims.y) * static_cast<std::size_t>(dims.z);
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims.y) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(dims.x) +
           static_cast<std::size_t>(x);
  }
  // The samples as T, which must be the volume's type (std::logic_error otherwise).
  template <class T>
  const T* samplesAs() const {
    checkType(scalarTypeOf<T>());
    return reinterpret_cast<const T*>(samples.data());
  }
  template <class T>
  std::span<T> writableSamples() {
    checkType(scalarTypeOf<T>());
    return {reinterpret_cast<T*>(samples.writableData()), voxelCount()};
  }
  // One sample as float (exact for every type here); for loops, dispatchScalarType and
  // samplesAs.
  float valueAt(std::size_t i) const {
    return dispatchScalarType(source_type, [&](auto t) {
      return static_cast<float>(reinterpret_cast<const decltype(t)*>(samples.data())[i]);
    });
  }
  float at(int x, int y, int z) const { return valueAt(index(x, y, z)); }
  std::size_t sampleBytes() const { return voxelCount() * scalarTypeSize(source_type); }
  glm::dvec3 boundsMin() const { return origin; }
  glm::dvec3 boundsMax() const { return origin + glm::dvec3(dims - 1) * spacing; }
  glm::dvec3 center() const { return 0.5 * (boundsMin() + boundsMax()); }

 private:
  void checkType(ScalarType type) const {
    if (type != source_type) throw std::logic_error("volume samples read as the wrong type");
  }
};

// A volume of the given size and type with its samples allocated (not initialised); fill
// them through writableSamples, then call updateValueRange.
Volume allocateVolume(const glm::ivec3& dims, ScalarType type, const glm::dvec3& spacing = glm::dvec3(1.0),
                      const glm::dvec3& origin = glm::dvec3(0.0));

// Recomputes min_value / max_value from the samples.
void updateValueRange(Volume& volume);

// True when the samples hold exactly voxelCount() values of the volume's type.
inline bool samplesMatchDims(const Volume& volume) { return volume.samples.size() == volume.sampleBytes(); }

}  // namespace keylight
