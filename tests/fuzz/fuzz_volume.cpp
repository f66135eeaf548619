// libFuzzer target: the NRRD and MetaImage readers (readVolume), on a file of the input's
// bytes; the first byte picks the extension (.nrrd, .nhdr, .mhd, .mha).

#include <keylight/render/volume_io.h>

#include "fuzz_support.h"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace keylight;
  if (size == 0) return 0;
  static const char* const kExtensions[] = {".nrrd", ".nhdr", ".mhd", ".mha"};
  const auto file = fuzz::scratch() / (std::string("volume") + kExtensions[data[0] % 4]);
  fuzz::writeBytes(file, std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  fuzz::expectContract([&] { (void)readVolume(file); });
  return 0;
}
