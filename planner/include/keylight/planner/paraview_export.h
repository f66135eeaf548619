#pragma once
// A planned animation as a pvpython script (docs/file-formats.md "ParaView export"): the
// volume with the scene's transfer function and, per frame of the light path, its camera
// and its key, fill and detail lights as ParaView lights, each frame saved as a PNG.
// The script is a fixed Python program plus one JSON data block that holds everything
// planned, so that it reads as a program and tests can check its data.

#include <keylight/planner/light_path.h>
#include <keylight/render/scene.h>

#include <filesystem>
#include <string>
#include <string_view>

namespace keylight {

// VTK's GPU volume ray caster, ParaView's volume mapper, hands at most six lights to its
// shader (its light arrays have six entries); a seventh would not be drawn.
inline constexpr int kParaViewMaxVolumeLights = 6;

struct ParaViewExportOptions {
  // The folder the script saves its frames into unless run with --output; "" for
  // paraview_frames/ beside the script. Written as given (make it absolute first).
  std::filesystem::path frames_dir;
  // The lights a frame may have in ParaView, the ambient light (when the scene's ambient is
  // positive) included; a frame with more keeps its key light and its strongest others.
  int max_lights = kParaViewMaxVolumeLights;
  std::string light_path_file;  // named in the script's header and data ("" when not from a file)
};

// The script. The volume's path is made absolute. Throws std::invalid_argument for a light
// path with no frames or a max_lights that leaves no room for the key light, and
// std::runtime_error for a path that is not valid UTF-8 (JSON cannot hold it).
std::string paraViewScript(const LightPath& path, const Scene& scene, const ParaViewExportOptions& options = {});

// The data block is the JSON text between these two markers, each on its own line (the
// JSON holds no quote character, so the Python raw string cannot end early).
inline constexpr std::string_view kParaViewDataBegin = "KEYLIGHT_DATA = r'''";
inline constexpr std::string_view kParaViewDataEnd = "'''";

}  // namespace keylight
