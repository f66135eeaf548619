#include <keylight/render/volume.h>

#include <algorithm>

namespace keylight {

std::string scalarTypeName(ScalarType type) {
  switch (type) {
    case ScalarType::UInt8: return "uint8";
    case ScalarType::Int8: return "int8";
    case ScalarType::UInt16: return "uint16";
    case ScalarType::Int16: return "int16";
    case ScalarType::Float32: return "float";
  }
  return "unknown";
}

std::size_t scalarTypeSize(ScalarType type) {
  switch (type) {
    case ScalarType::UInt8:
    case ScalarType::Int8: return 1;
    case ScalarType::UInt16:
    case ScalarType::Int16: return 2;
    case ScalarType::Float32: return 4;
  }
  return 0;
}

void updateValueRange(Volume& volume) {
  if (volume.values.empty()) {
    volume.min_value = volume.max_value = 0.0f;
    return;
  }
  // A plain min/max loop vectorises; std::minmax_element (iterators, branches) does not.
  float lo = volume.values.front(), hi = lo;
  for (const float v : volume.values) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  volume.min_value = lo;
  volume.max_value = hi;
}

}  // namespace keylight
