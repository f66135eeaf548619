// The bad-input corpus (docs/reliability.md): every case runs one keylight command on a
// broken input or option and asserts the contract for failures: a non-zero exit status
// (2 for options the parser refuses, 1 otherwise), exactly one line "keylight: error: ..."
// that names the file or option at fault, no output written (the output folder stays
// empty), and every input unchanged, byte for byte, with no file added beside them.

#include <keylight/render/volume.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "analytic_scenes.h"
#include "cli_run.h"
#include "paraview_state_xml.h"
#include "test_data.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;

void writeText(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
}

// Every file below `root` (links as links) with a hash of its bytes (FNV-1a).
std::map<std::string, std::uint64_t> snapshot(const fs::path& root) {
  std::map<std::string, std::uint64_t> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const fs::path rel = fs::relative(e.path(), root);
    if (e.is_symlink()) {
      files[rel.string()] = std::hash<std::string>{}(fs::read_symlink(e.path()).string());
    } else if (e.is_regular_file()) {
      std::uint64_t h = 1469598103934665603ull;
      for (unsigned char c : test::readText(e.path())) h = (h ^ c) * 1099511628211ull;
      files[rel.string()] = h;
    } else {
      files[rel.string() + "/"] = 0;
    }
  }
  return files;
}

// The ball volume's NRRD header with `extra` header lines and `data` after it.
std::string nrrdText(const std::string& fields, std::size_t data_bytes = 16 * 16 * 16) {
  return "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\nendian: little\nencoding: raw\n" + fields + "\n" +
         std::string(data_bytes, '\x80');
}

struct BadInput {
  std::string name;
  std::function<void(const fs::path& in)> prepare;  // files this case adds to in/
  std::vector<std::string> args;                    // {in} and {out}: the two folders
  std::string names;                                // must appear in the message
  int status = 1;
};

const char* const kScene = R"({"volume": "ball.nrrd", "transfer_function": "tf.json",
  "image": {"width": 40, "height": 30}, "light_volume": {"resolution": 16})";

// A scene in.../NAME.json: the good scene with `members` added (or replacing, since JSON
// objects keep the last of duplicate keys).
std::function<void(const fs::path&)> scene(const std::string& name, const std::string& members,
                                           const std::string& volume = "ball.nrrd") {
  return [=](const fs::path& in) {
    std::string text = std::string(kScene);
    text.replace(text.find("ball.nrrd"), 9, volume);
    writeText(in / (name + ".json"), text + (members.empty() ? "" : ", " + members) + "}\n");
  };
}
// The good scene for a scene file `up` folders below in/.
std::string sceneBelow(const std::string& up) {
  return "{\"volume\": \"" + up + "/ball.nrrd\", \"transfer_function\": \"" + up +
         "/tf.json\", \"image\": {\"width\": 40, \"height\": 30}, \"light_volume\": {\"resolution\": 16}}\n";
}
auto file(const std::string& name, const std::string& text) {
  return [=](const fs::path& in) { writeText(in / name, text); };
}
auto both(std::function<void(const fs::path&)> a, std::function<void(const fs::path&)> b) {
  return [=](const fs::path& in) { a(in), b(in); };
}
auto nothing() {
  return [](const fs::path&) {};
}

const std::vector<std::string> kAnimate = {"--fps", "6",           "--key-n", "4",          "--accessory-n",
                                           "3",     "--view-size", "24",      "--no-video", "-q"};
std::vector<std::string> animate(std::vector<std::string> args) {
  args.insert(args.begin(), "animate");
  args.insert(args.end(), kAnimate.begin(), kAnimate.end());
  return args;
}

const char* const kOrbit = R"({"type": "orbit", "FocalPoint": [7.5, 7.5, 7.5], "Distance": 60,
  "Elevation": 20, "AzimuthSweep": 30, "Duration": 0.5})";

// A prepare step: a tiny `animate --no-render` into in/run, then `edit` applied to the
// text of in/run/FILE (the light path or the search-volume header).
std::function<void(const fs::path&)> editedRun(const std::string& file, std::function<void(std::string&)> edit) {
  return [=](const fs::path& in) {
    test::runCli(animate({(in / "scene.json").string(), "--path", (in / "path.json").string(), "-o",
                          (in / "run").string(), "--no-render"}),
                 in.parent_path());
    std::string text = test::readText(in / "run" / file);
    edit(text);
    writeText(in / "run" / file, text);
  };
}

std::vector<BadInput> corpus() {
  std::vector<BadInput> c;
  auto add = [&](BadInput b) { c.push_back(std::move(b)); };
  // ---- Inputs are never outputs.
  add({"PlanOverItsScene", nothing(), {"plan", "{in}/scene.json", "-o", "{in}/scene.json", "-q"}, "the scene"});
  add({"PlanOverItsTransferFunction",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{in}/tf.json", "-q"},
       "the transfer function"});
  add({"PlanSliceOverTheMetaImageData",
       nothing(),
       {"plan", "{in}/mscene.json", "-o", "{out}/rig.json", "--slice", "{in}/ball", "-q"},
       "the volume's data file"});
  add({"PlanSliceOverADetachedNrrdData",
       both(file("det.nhdr",
                 "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\n"
                 "encoding: raw\ndata file: det.raw\n"),
            both(file("det.raw", std::string(4096, '\x80')), scene("dscene", "", "det.nhdr"))),
       {"plan", "{in}/dscene.json", "-o", "{out}/rig.json", "--slice", "{in}/det", "-q"},
       "the volume's data file"});
  add({"PlanOverASymlinkToItsScene",
       [](const fs::path& in) { fs::create_symlink(in / "scene.json", in / "link.json"); },
       {"plan", "{in}/scene.json", "-o", "{in}/link.json", "-q"},
       "the scene"});
  add({"PlanOverAHardLinkToItsScene",
       [](const fs::path& in) { fs::create_hard_link(in / "scene.json", in / "hard.json"); },
       {"plan", "{in}/scene.json", "-o", "{in}/hard.json", "-q"},
       "the scene"});
  add({"PlanOverItsSceneThroughDots",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{in}/../in/./scene.json", "-q"},
       "the scene"});
  add({"PlanOverItsCameraPath",
       both(file("path.json", kOrbit), scene("pscene", R"("camera_path": "path.json")")),
       {"plan", "{in}/pscene.json", "-o", "{in}/path.json", "-q"},
       "the camera path"});
  add({"PlanRigAndSliceHeaderCollide",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/k.json", "--slice", "{out}/k", "-q"},
       "the same file"});
  add({"PlanVolumeAsItsOwnRigOutput",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{in}/ball.nrrd", "-q"},
       "ball.nrrd"});
  add({"RenderOverItsOwnRigName",
       both(file("rig.png", "not a rig"), nothing()),
       {"render", "{in}/scene.json", "--rig", "{in}/rig.png", "-o", "{in}/rig.png", "-q"},
       "rig.png"});
  add({"AnimateOverItsSceneInOut", file("anim/lightpath.json", sceneBelow("..")),
       animate({"{in}/anim/lightpath.json", "--path", "{in}/path.json", "-o", "{in}/anim"}), "OUT/lightpath.json"});
  add({"AnimateCameraPathInsideFrames", file("anim2/frames/path.json", kOrbit),
       animate({"{in}/scene.json", "--path", "{in}/anim2/frames/path.json", "-o", "{in}/anim2"}), "OUT/frames"});
  add({"AnimateSceneInsideCache", file("anim3/cache/scene.json", sceneBelow("../..")),
       animate({"{in}/anim3/cache/scene.json", "--path", "{in}/path.json", "-o", "{in}/anim3"}), "OUT/cache"});
  // ---- Options: finite and in range, named.
  add({"CheckSeparationNan",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--check-separation", "nan"},
       "--check-separation",
       2});
  add({"BasisApertureNan",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--basis-aperture", "nan"},
       "--basis-aperture",
       2});
  add({"BasisApertureInf",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--basis-aperture", "inf"},
       "--basis-aperture",
       2});
  add({"ViewSizeTooSmall",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--view-size", "8"},
       "--view-size",
       2});
  add({"KeyNZero", nothing(), {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--key-n", "0"}, "--key-n", 2});
  add({"ThreadsNegative",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--threads", "-1"},
       "--threads",
       2});
  add({"SliceSpacingNan", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--slice-spacing", "nan"}),
       "--slice-spacing", 2});
  add({"MaxSpeedNegative", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--max-speed", "-5"}), "--max-speed",
       2});
  add({"MaxSpeedNan", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--max-speed", "nan"}), "--max-speed",
       2});
  add({"MaxSpeedInf", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--max-speed", "inf"}), "--max-speed",
       2});
  add({"MaxAccelNegative", nothing(),
       animate(
           {"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--continuity", "c2", "--max-accel", "-5"}),
       "--max-accel", 2});
  add({"MaxAccelWithoutC2", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--max-accel", "5"}), "--max-accel"});
  add({"FpsZero", nothing(), animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--fps", "0"}),
       "--fps", 2});
  add({"FpsNan", nothing(), animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--fps", "nan"}),
       "--fps", 2});
  add({"FrameRangeBackwards", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--frame", "5-2"}), "--frame"});
  add({"FrameRangePastTheEnd", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--frame", "100-"}), "--frame"});
  add({"ContinuityUnknown", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--continuity", "c3"}),
       "--continuity"});
  add({"BoundFrameUnknown", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/a", "--bound-frame", "sky"}),
       "--bound-frame"});
  add({"LightIntensityOverflow",
       nothing(),
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--light", "0,0,1e39"},
       "--light"});
  add({"LightIntensityNan",
       nothing(),
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--light", "0,0,nan"},
       "--light"});
  add({"LightLatitudeOutOfRange",
       nothing(),
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--light", "0,100,1"},
       "--light"});
  add({"LightsWithoutKey",
       nothing(),
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--light", "0,0,1,fill"},
       "--light"});
  add({"PresetUnknown",
       nothing(),
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--preset", "sunset"},
       "--preset"});
  // ---- Scene and transfer-function values.
  add({"SceneNumberOverflow",
       scene("s", R"("sample_step": 1e400)"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "s.json"});
  add({"SceneSampleStepTiny",
       scene("s", R"("sample_step": 1e-7)"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "sample_step"});
  add({"SceneSampleStepNegative",
       scene("s", R"("sample_step": -1)"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "s.json"});
  add({"SceneImageTooLarge",
       scene("s", R"("image": {"width": 65536, "height": 65536})"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "s.json"});
  add({"SceneImageZeroWidth",
       scene("s", R"("image": {"width": 0, "height": 30})"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "width"});
  add({"SceneLightVolumeTooCoarse",
       scene("s", R"("light_volume": {"resolution": 1})"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "resolution"});
  add({"SceneLookupOffsetTooLarge",
       scene("s", R"("light_volume": {"lookup_offset_cells": 9})"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "lookup_offset_cells"});
  add({"SceneApertureTooWide",
       scene("s", R"("light_volume": {"aperture_deg": 180})"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "aperture_deg"});
  add({"SceneEmptyRig", scene("s", R"("lights": [])"), {"render", "{in}/s.json", "-o", "{out}/i.png"}, "key light"});
  add({"SceneLightIntensityOverflow",
       scene("s", R"("lights": [{"longitude": 0, "latitude": 0, "intensity": 1e39}])"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "s.json"});
  add({"SceneLightRoleUnknown",
       scene("s", R"("lights": [{"longitude": 0, "latitude": 0, "role": "rim"}])"),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "s.json"});
  add({"SceneNotAnObject", file("s.json", "[1, 2, 3]"), {"render", "{in}/s.json", "-o", "{out}/i.png"}, "s.json"});
  add({"SceneMissing", nothing(), {"render", "{in}/none.json", "-o", "{out}/i.png"}, "none.json"});
  add({"SceneIsAFolder",
       [](const fs::path& in) { fs::create_directories(in / "folder.json"); },
       {"render", "{in}/folder.json", "-o", "{out}/i.png"},
       "folder.json"});
  add({"TransferFunctionUnitDistanceTiny",
       both(file("tf2.json", R"({"RGBPoints": [0, 1, 1, 1, 255, 1, 1, 1],
       "Points": [0, 0, 0.5, 0, 255, 0.9, 0.5, 0], "ScalarOpacityUnitDistance": 1e-300})"),
            scene("s", R"("transfer_function": "tf2.json")")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "tf2.json"});
  add({"TransferFunctionIsAFolder",
       both([](const fs::path& in) { fs::create_directories(in / "tfdir"); },
            scene("s", R"("transfer_function": "tfdir")")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "tfdir"});
  add({"TransferFunctionNotJson",
       both(file("tf3.json", "RGBPoints = 0 1 1 1"), scene("s", R"("transfer_function": "tf3.json")")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "tf3.json"});
  // Found by the transfer-function fuzzer: a field of the wrong type let the JSON library's
  // own exception through, a bare message without the file.
  add({"TransferFunctionNameNotAString",
       both(file("tf4.json", R"([{"Name": [0, 1], "RGBPoints": [0, 1, 1, 1],
       "Points": [0, 0, 0.5, 0]}])"),
            scene("s", R"("transfer_function": "tf4.json")")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "tf4.json"});
  add({"RigIsAFolder",
       [](const fs::path& in) { fs::create_directories(in / "rigdir"); },
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--rig", "{in}/rigdir"},
       "rigdir"});
  add({"RigWithoutKeyLight",
       file("fills.json", R"({"lights": [{"longitude": 0, "latitude": 0, "role": "fill"}]})"),
       {"render", "{in}/scene.json", "-o", "{out}/i.png", "--rig", "{in}/fills.json"},
       "fills.json"});
  add({"CameraPathTooManyFrames",
       file("long.json", std::string(kOrbit).replace(std::string(kOrbit).find("0.5}"), 3, "1e7")),
       animate({"{in}/scene.json", "--path", "{in}/long.json", "-o", "{out}/a"}), "frames"});
  add({"CameraPathNotAnObject", file("bad-path.json", "42"),
       animate({"{in}/scene.json", "--path", "{in}/bad-path.json", "-o", "{out}/a"}), "bad-path.json"});
  add({"AnimateWithoutCameraPath", nothing(), animate({"{in}/scene.json", "-o", "{out}/a"}), "camera path"});
  // ---- Volumes.
  add({"NrrdSpacingTinyAlongZ",
       both(file("aniso.nrrd", nrrdText("spacings: 1 1 0.0001\n")), scene("s", "", "aniso.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "sample_step"});
  add({"NrrdAsciiSizesFarAboveItsValues",
       both(file("asc.nrrd",
                 "NRRD0004\ntype: uint8\ndimension: 3\n"
                 "sizes: 4000 4000 4000\nencoding: ascii\n\n1 2 3\n"),
            scene("s", "", "asc.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "asc.nrrd"});
  add({"NrrdGzipSizesFarAboveItsData",
       both(file("gz.nrrd",
                 "NRRD0004\ntype: uint8\ndimension: 3\n"
                 "sizes: 4000 4000 4000\nencoding: gzip\n\n\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03"),
            scene("s", "", "gz.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "gz.nrrd"});
  add({"InfoOnADeclaredTerabyte",
       file("tb.nrrd",
            "NRRD0004\ntype: float\ndimension: 3\nsizes: 10000 10000 10000\n"
            "encoding: raw\n\n1234"),
       {"info", "{in}/tb.nrrd"},
       "tb.nrrd"});
  add({"NrrdTruncated",
       both(file("cut.nrrd", nrrdText("", 4000)), scene("s", "", "cut.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "cut.nrrd"});
  add({"NrrdNanOrigin",
       both(file("org.nrrd", nrrdText("space: left-posterior-superior\nspace directions: (1,0,0) "
                                      "(0,1,0) (0,0,1)\nspace origin: (nan,0,0)\n")),
            scene("s", "", "org.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "org.nrrd"});
  add({"NrrdNegativeSpacing",
       both(file("neg.nrrd", nrrdText("spacings: 1 -1 1\n")), scene("s", "", "neg.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "neg.nrrd"});
  add({"NrrdZeroSize",
       both(file("zero.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 0 16\nencoding: raw\n\n"),
            scene("s", "", "zero.nrrd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "zero.nrrd"});
  add({"NrrdDetachedDataMissing",
       both(file("gone.nhdr",
                 "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\n"
                 "encoding: raw\ndata file: gone.raw\n"),
            scene("s", "", "gone.nhdr")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "gone.raw"});
  add({"MetaImageNanOffset",
       both(file("nan.mhd",
                 "ObjectType = Image\nNDims = 3\nDimSize = 16 16 16\n"
                 "Offset = nan 0 0\nElementType = MET_UCHAR\nElementDataFile = ball.raw\n"),
            scene("s", "", "nan.mhd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "nan.mhd"});
  add({"MetaImageDataFileMissing",
       both(file("nod.mhd",
                 "ObjectType = Image\nNDims = 3\nDimSize = 16 16 16\n"
                 "ElementType = MET_UCHAR\nElementDataFile = nothing.raw\n"),
            scene("s", "", "nod.mhd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "nothing.raw"});
  add({"MetaImageTwoDimensions",
       both(file("two.mhd",
                 "ObjectType = Image\nNDims = 2\nDimSize = 16 16\n"
                 "ElementType = MET_UCHAR\nElementDataFile = ball.raw\n"),
            scene("s", "", "two.mhd")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "two.mhd"});
  add({"VolumeExtensionUnknown",
       both(file("vol.vti", "<VTKFile/>"), scene("s", "", "vol.vti")),
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "vol.vti"});
  add({"FloatVolumeBeyondFloatArithmetic",
       [](const fs::path& in) {
         Volume v = test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [](const glm::dvec3& p) {
           return glm::length(p - glm::dvec3(7.5)) < 5.0 ? 3e38f : -3e38f;
         });
         writeNrrd(in / "huge.nrrd", v, ScalarType::Float32, NrrdEncoding::Raw);
         scene("s", "", "huge.nrrd")(in);
       },
       {"render", "{in}/s.json", "-o", "{out}/i.png"},
       "huge.nrrd"});
  add({"InfoOnAFolder",
       [](const fs::path& in) { fs::create_directories(in / "vol.nrrd"); },
       {"info", "{in}/vol.nrrd"},
       "vol.nrrd"});
  // ---- Light paths and search volumes.
  // A frame count beyond any camera path, and one within that bound but beyond the data.
  auto frameCount = [](const std::string& count) {
    return [count](std::string& header) {
      const auto at = header.find("\"frame_count\": ");
      header.replace(at, header.find(',', at) - at, "\"frame_count\": " + count);
    };
  };
  add({"PlotSearchVolumeFrameCountFarAboveItsData",
       editedRun("search_volume.json", frameCount("700000000")),
       {"plot", "{in}/run/lightpath.json", "-o", "{out}/plot"},
       "search_volume"});
  add({"PlotSearchVolumeFrameCountAboveItsData",
       editedRun("search_volume.json", frameCount("900000")),
       {"plot", "{in}/run/lightpath.json", "-o", "{out}/plot"},
       "search_volume"});
  // Found by the search-volume fuzzer: a grid with lon_count but no lat_count was read
  // through a const operator[] (undefined behaviour).
  add({"PlotSearchVolumeGridWithoutLatCount",
       editedRun("search_volume.json",
                 [](std::string& header) { header.replace(header.find("\"lat_count\""), 11, "\"lat_coupt\""); }),
       {"plot", "{in}/run/lightpath.json", "-o", "{out}/plot"},
       "search_volume.json"});
  add({"PlotLightPathFrameNumberBeyondAnyPath",
       editedRun("lightpath.json",
                 [](std::string& text) { text.replace(text.find("\"frame\": 0"), 10, "\"frame\": 3000000000"); }),
       {"plot", "{in}/run/lightpath.json", "-o", "{out}/plot"},
       "frame"});
  add({"PlotLightPathNotJson",
       file("lp.json", "{\"frames\": [1, 2"),
       {"plot", "{in}/lp.json", "-o", "{out}/p"},
       "lp.json"});
  add({"PlotLightPathIsAFolder",
       [](const fs::path& in) { fs::create_directories(in / "lpdir"); },
       {"plot", "{in}/lpdir", "-o", "{out}/p"},
       "lpdir"});
  // ---- Output places: checked before any work, nothing left behind.
  add({"PlanLandscapeIntoAMissingFolder",
       nothing(),
       {"plan", "{in}/scene.json", "-o", "{out}/r.json", "--landscape", "{out}/none/l.png"},
       "none"});
  add({"PlanOutputExtensionUnknown", nothing(), {"plan", "{in}/scene.json", "-o", "{out}/r.yaml"}, "r.yaml"});
  add({"RenderIntoAMissingFolder", nothing(), {"render", "{in}/scene.json", "-o", "{out}/none/i.png"}, "none"});
  add({"RenderOutputExtensionUnknown", nothing(), {"render", "{in}/scene.json", "-o", "{out}/i.jpg"}, "i.jpg"});
  add({"AnimateOutIsAFile", file("taken", "x"),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{in}/taken"}), "taken"});
  add({"AnimateFramesFolderIsAFile", file("anim4/frames", "x"),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{in}/anim4"}), "OUT/frames"});
  add({"AnimateLightPathIsAFolder", [](const fs::path& in) { fs::create_directories(in / "anim5" / "lightpath.json"); },
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{in}/anim5"}), "OUT/lightpath.json"});
  add({"AnimateOutParentMissing", nothing(),
       animate({"{in}/scene.json", "--path", "{in}/path.json", "-o", "{out}/none/a"}), "none"});

  // ParaView states (tests/support/paraview_state_xml.h writes them as ParaView 5.11 does).
  const auto state = [](const std::string& name, std::function<void(test::StateSpec&)> change) {
    return [=](const fs::path& in) {
      test::StateSpec spec;
      spec.keyframes = {test::StateKeyframe{0.0, {7.5, -60, 7.5}, {7.5, 7.5, 7.5}, {0, 0, 1}, 30},
                        test::StateKeyframe{1.0, {60, 7.5, 7.5}, {7.5, 7.5, 7.5}, {0, 0, 1}, 30}};
      spec.volume_file = (in / "ball.nrrd").string();
      change(spec);
      test::writeState(in / (name + ".pvsm"), spec);
    };
  };
  add({"StateNotXml", file("junk.pvsm", "<GenericParaViewApplication><ServerManagerState>"),
       animate({"{in}/junk.pvsm", "-o", "{out}/a"}), "invalid XML"});
  add({"StateNoCameraCue", state("nocue", [](test::StateSpec& s) { s.keyframes.clear(); }),
       animate({"{in}/nocue.pvsm", "-o", "{out}/a"}), "no camera animation"});
  add({"StateNoVolume", state("novolume", [](test::StateSpec& s) { s.volume_file.clear(); }),
       animate({"{in}/novolume.pvsm", "-o", "{out}/a"}), "shows no volume"});
  add({"StateVolumeFormat", state("vti", [](test::StateSpec& s) { s.volume_file = "/data/ball.vti"; }),
       animate({"{in}/vti.pvsm", "-o", "{out}/a"}), "format Keylight does not read"});
  add({"StatePathBasedCue", state("pathcue", [](test::StateSpec& s) { s.mode = 1; }),
       animate({"{in}/pathcue.pvsm", "-o", "{out}/a"}), "Path-based"});
  add({"StateOneKeyframe", state("onekey", [](test::StateSpec& s) { s.keyframes.resize(1); }),
       animate({"{in}/onekey.pvsm", "-o", "{out}/a"}), "at least two"});
  add({"StateOverridesNotObject", both(state("good", [](test::StateSpec&) {}), file("over.json", "[1, 2]")),
       animate({"{in}/good.pvsm", "--scene", "{in}/over.json", "-o", "{out}/a"}), "over.json"});
  add({"OverridesOfASceneFile", nothing(), animate({"{in}/scene.json", "--scene", "{in}/scene.json", "-o", "{out}/a"}),
       "apply to a ParaView state"});
  return c;
}

// gtest prints a case by its name, not by its bytes.
void PrintTo(const BadInput& c, std::ostream* os) { *os << c.name; }

class BadInputs : public ::testing::TestWithParam<BadInput> {};

std::string expand(std::string s, const fs::path& in, const fs::path& out) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"{in}", in.string()}, {"{out}", out.string()}})
    for (auto at = s.find(key); at != std::string::npos; at = s.find(key, at + value.size()))
      s.replace(at, key.size(), value);
  return s;
}

TEST_P(BadInputs, FailCleanly) {
  const BadInput& c = GetParam();
  const fs::path dir = test::scratchDir("bad-" + c.name), in = dir / "in", out = dir / "out";
  fs::create_directories(in);
  fs::create_directories(out);
  const Volume ball = test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [](const glm::dvec3& p) {
    return glm::length(p - glm::dvec3(7.5)) < 5.0 ? 200.0f : 0.0f;
  });
  writeNrrd(in / "ball.nrrd", ball, ScalarType::UInt8, NrrdEncoding::Raw);
  writeMetaImage(in / "ball.mhd", ball, ScalarType::UInt8, false);
  writeText(in / "tf.json", R"({"Name": "step", "RGBPoints": [0, 1, 1, 1, 200, 0.9, 0.8, 0.7],
                                "Points": [0, 0, 0.5, 0, 200, 0.9, 0.5, 0]})");
  writeText(in / "scene.json", std::string(kScene) + "}\n");
  writeText(in / "mscene.json",
            std::string(kScene).replace(std::string(kScene).find("ball.nrrd"), 9, "ball.mhd") + "}\n");
  writeText(in / "path.json", kOrbit);
  c.prepare(in);
  const auto before = snapshot(in);

  std::vector<std::string> args;
  for (const auto& a : c.args) args.push_back(expand(a, in, out));
  const test::CliResult r = test::runCli(args, dir);
  RecordProperty("message", r.err);  // in --gtest_output=xml, for reading the corpus' messages

  EXPECT_EQ(r.status, c.status) << r.err;
  EXPECT_EQ(r.err.rfind("keylight: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
  const std::string names = expand(c.names, in, out);
  EXPECT_NE(r.err.find(names), std::string::npos) << "does not name \"" << names << "\": " << r.err;
  EXPECT_TRUE(fs::is_empty(out)) << "output left behind in " << out;
  EXPECT_EQ(snapshot(in), before) << "an input changed, or a file appeared beside them";
  std::error_code ec;
  fs::remove_all(dir, ec);
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInputs, ::testing::ValuesIn(corpus()),
                         [](const ::testing::TestParamInfo<BadInput>& info) { return info.param.name; });

TEST(BadInputCorpus, HasAtLeastSixtyCases) { EXPECT_GE(corpus().size(), 60u); }

// Not a bad input, but the edge the fast accessory search once met with empty arrays: a
// scene in which nothing is visible plans the headlight and no accessory light (under the
// sanitizer build, any access through an empty array fails this test).
TEST(BadInputCorpus, NothingVisiblePlansTheHeadlight) {
  const fs::path dir = test::scratchDir("bad-nothing-visible");
  const Volume ball = test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [](const glm::dvec3& p) {
    return glm::length(p - glm::dvec3(7.5)) < 5.0 ? 200.0f : 0.0f;
  });
  writeNrrd(dir / "ball.nrrd", ball, ScalarType::UInt8, NrrdEncoding::Raw);
  writeText(dir / "tf.json", R"({"RGBPoints": [0, 1, 1, 1, 255, 1, 1, 1], "Points": [0, 0, 0.5, 0, 255, 0, 0.5, 0]})");
  writeText(dir / "scene.json", std::string(kScene) + "}\n");
  const test::CliResult r =
      test::runCli({"plan", (dir / "scene.json").string(), "-o", (dir / "rig.json").string(), "-q"}, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string rig = test::readText(dir / "rig.json");
  EXPECT_NE(rig.find("\"latitude\": 0.0"), std::string::npos) << rig;
  EXPECT_EQ(rig.find("\"fill\""), std::string::npos) << rig;
  EXPECT_EQ(rig.find("\"detail\""), std::string::npos) << rig;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace keylight
