// libFuzzer target for the ParaView state reader: the input is the state file's bytes;
// a state that reads is also played as a camera path and sampled.

#include <keylight/camera_paths/paraview_state.h>

#include "fuzz_support.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace keylight;
  const std::filesystem::path file = fuzz::scratch() / "fuzz.pvsm";
  fuzz::writeBytes(file, std::string_view(reinterpret_cast<const char*>(data), size));
  fuzz::expectContract([&] {
    const ParaViewState state = readParaViewState(file);
    if (state.animation) {
      const CameraPath path = state.animation->pathAt(30.0);
      (void)path.sampleFrames(std::min(30.0, 1000.0 / std::max(path.duration(), 1e-3)));
    }
  });
  return 0;
}
