#pragma once
// The animation tests' scene files: a 32 x 32 x 24 sphere over a plane (analytic_scenes.h)
// written as ball.nrrd with a two-step transfer function tf.json, which each test's
// scene.json names.

#include <keylight/render/volume_io.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "analytic_scenes.h"

namespace keylight::test {

inline void writeBallVolumeFiles(const std::filesystem::path& dir) {
  const Volume v = sphereAbovePlane({32, 32, 24}, glm::dvec3(15.5, 15.5, 13.0), 6.0, 5.0);
  writeNrrd(dir / "ball.nrrd", v, ScalarType::UInt8, NrrdEncoding::Raw);
  std::ofstream(dir / "tf.json") << R"({"Name": "step", "RGBPoints": [0, 1, 1, 1, 1, 0.9, 0.8, 0.7],
                                        "Points": [0, 0, 0.5, 0, 1, 0.95, 0.5, 0]})";
}

// The CLI tests' animation: the ball as scene.json (40^2 frames, 32^3 light volumes) and
// a 90-degree orbit of 1 s as orbit.json.
inline void writeBallAnimationFiles(const std::filesystem::path& dir) {
  writeBallVolumeFiles(dir);
  std::ofstream(dir / "scene.json") << R"({"volume": "ball.nrrd", "transfer_function": "tf.json",
    "image": {"width": 40, "height": 40}, "light_volume": {"resolution": 32}})";
  std::ofstream(dir / "orbit.json") << R"({"type": "orbit", "FocalPoint": [15.5, 15.5, 10], "Distance": 90,
    "Elevation": 25, "AzimuthSweep": 90, "Duration": 1})";
}

// `keylight animate` of those files into out at fps with a small planner (key grid n = 4,
// accessory grid n = 3, a 24^2 view), no video, quiet.
inline std::vector<std::string> ballAnimateArgs(const std::filesystem::path& dir, const std::filesystem::path& out,
                                                const std::string& fps) {
  return {"animate",
          (dir / "scene.json").string(),
          "--path",
          (dir / "orbit.json").string(),
          "-o",
          out.string(),
          "--fps",
          fps,
          "--key-n",
          "4",
          "--accessory-n",
          "3",
          "--view-size",
          "24",
          "--no-video",
          "-q"};
}

}  // namespace keylight::test
