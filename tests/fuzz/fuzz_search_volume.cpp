// libFuzzer target: readSearchVolume. The input is the header's JSON text, a NUL byte,
// then the data file's bytes.

#include <keylight/planner/light_path.h>

#include "fuzz_support.h"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace keylight;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const auto split = bytes.find('\0');
  fuzz::writeBytes(fuzz::scratch() / "search_volume.json", bytes.substr(0, split));
  fuzz::writeBytes(fuzz::scratch() / "search_volume.raw",
                   split == std::string_view::npos ? std::string_view() : bytes.substr(split + 1));
  fuzz::expectContract([&] { (void)readSearchVolume(fuzz::scratch() / "search_volume.json"); });
  return 0;
}
