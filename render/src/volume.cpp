#include <keylight/render/volume.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cstdlib>
#include <utility>

namespace keylight {

std::string scalarTypeName(ScalarType type) {
  switch (type) {
    case ScalarType::UInt8:
      return "uint8";
    case ScalarType::Int8:
      return "int8";
    case ScalarType::UInt16:
      return "uint16";
    case ScalarType::Int16:
      return "int16";
    case ScalarType::Float32:
      return "float";
  }
  return "unknown";
}

std::size_t scalarTypeSize(ScalarType type) {
  switch (type) {
    case ScalarType::UInt8:
    case ScalarType::Int8:
      return 1;
    case ScalarType::UInt16:
    case ScalarType::Int16:
      return 2;
    case ScalarType::Float32:
      return 4;
  }
  return 0;
}

SampleBuffer SampleBuffer::allocate(std::size_t bytes) {
  SampleBuffer buffer;
  // Not zero-filled: every byte is written by the reader, and a fresh page is then
  // touched once, by that write, instead of twice.
  std::shared_ptr<std::byte[]> storage(new std::byte[std::max<std::size_t>(bytes, 1)]);
  buffer.data_ = storage.get();
  buffer.owner_ = std::move(storage);
  buffer.size_ = bytes;
  buffer.writable_ = true;
  return buffer;
}

SampleBuffer SampleBuffer::view(std::shared_ptr<const void> owner, const std::byte* data, std::size_t bytes) {
  SampleBuffer buffer;
  buffer.owner_ = std::move(owner);
  buffer.data_ = data;
  buffer.size_ = bytes;
  return buffer;
}

std::byte* SampleBuffer::writableData() {
  if (!writable_) throw std::logic_error("volume samples are read-only (a file mapping)");
  return const_cast<std::byte*>(data_);
}

Volume allocateVolume(const glm::ivec3& dims, ScalarType type, const glm::dvec3& spacing, const glm::dvec3& origin) {
  Volume volume;
  volume.dims = dims;
  volume.spacing = spacing;
  volume.origin = origin;
  volume.source_type = type;
  volume.samples = SampleBuffer::allocate(volume.sampleBytes());
  return volume;
}

void updateValueRange(Volume& volume) {
  const std::size_t n = samplesMatchDims(volume) ? volume.voxelCount() : 0;
  if (n == 0) {
    volume.min_value = volume.max_value = 0.0f;
    return;
  }
  dispatchScalarType(volume.source_type, [&](auto tag) {
    using T = decltype(tag);
    const T* v = volume.samplesAs<T>();
    using Range = std::pair<T, T>;
    // Min and max are exact in any order, so the result does not depend on the threads;
    // the plain loop over a block vectorises.
    const Range r = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, n, std::size_t{1} << 20), Range{v[0], v[0]},
        [&](const tbb::blocked_range<std::size_t>& block, Range acc) {
          T lo = acc.first, hi = acc.second;
          for (std::size_t i = block.begin(); i < block.end(); ++i) {
            lo = std::min(lo, v[i]);
            hi = std::max(hi, v[i]);
          }
          return Range{lo, hi};
        },
        [](const Range& a, const Range& b) {
          return Range{std::min(a.first, b.first), std::max(a.second, b.second)};
        });
    volume.min_value = static_cast<float>(r.first);
    volume.max_value = static_cast<float>(r.second);
  });
}

}  // namespace keylight
