// libFuzzer target for one JSON loader, chosen at build time by KEYLIGHT_FUZZ_<loader>:
// scene, transfer_function, rig, camera_path, light_path. The input is the file's text;
// paths inside it resolve in an empty scratch folder.

#include <keylight/camera_paths/camera_path.h>
#include <keylight/camera_paths/json_file.h>
#include <keylight/planner/light_path.h>
#include <keylight/render/lights.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>

#include "fuzz_support.h"

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace keylight;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  fuzz::expectContract([&] {
    const nlohmann::json j = parseJsonText(text, "fuzz.json");
#if defined(KEYLIGHT_FUZZ_scene)
    (void)sceneFromJson(j, fuzz::scratch(), "fuzz.json");
#elif defined(KEYLIGHT_FUZZ_transfer_function)
    (void)transferFunctionFromJson(j, "fuzz.json");
#elif defined(KEYLIGHT_FUZZ_rig)
    if (!j.is_object() || !j.contains("lights")) throw std::runtime_error("fuzz.json: no lights");
    (void)lightsFromJson(j.at("lights"), "fuzz.json");
#elif defined(KEYLIGHT_FUZZ_camera_path)
    const CameraPath path = cameraPathFromJson(j, "fuzz.json");
    (void)path.sampleFrames(std::min(30.0, 1000.0 / std::max(path.duration(), 1e-3)));
#elif defined(KEYLIGHT_FUZZ_light_path)
    (void)lightPathFromJson(j, "fuzz.json");
#else
#error "define KEYLIGHT_FUZZ_<loader> for one loader"
#endif
  });
  return 0;
}
