// `keylight export-paraview` and its library function: the pvpython script's data block
// says what ParaView will be given (lights in camera or scene coordinates, intensities,
// the transfer function, the volume), and the command keeps the error contract.

#include <keylight/planner/light_path.h>
#include <keylight/planner/paraview_export.h>
#include <keylight/planner/spherical_grid.h>
#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <keylight/render/image_io.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "analytic_scenes.h"
#include "cli_run.h"
#include "test_data.h"

namespace keylight {
namespace {
namespace fs = std::filesystem;

using test::CliResult;
using test::readText;

constexpr double kDeg = std::numbers::pi / 180.0;

// The JSON between the script's data markers, parsed.
nlohmann::json scriptData(const std::string& script) {
  const std::string begin = std::string(kParaViewDataBegin) + "\n";
  const std::size_t start = script.find(begin);
  EXPECT_NE(start, std::string::npos) << "no data block";
  if (start == std::string::npos) return {};
  const std::size_t from = start + begin.size();
  const std::size_t end = script.find("\n" + std::string(kParaViewDataEnd), from);
  EXPECT_NE(end, std::string::npos) << "data block not closed";
  return nlohmann::json::parse(script.substr(from, end - from));
}

glm::dvec3 vec3(const nlohmann::json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

PlannedLight planned(double lon_deg, double lat_deg, double intensity, LightRole role) {
  PlannedLight p;
  p.light = Light{LonLat{lon_deg * kDeg, lat_deg * kDeg}, intensity, role};
  return p;
}

class ParaViewExport : public ::testing::Test {
 protected:
  void SetUp() override {
    // A quote in the folder's name: the data block sits in a Python raw string.
    dir = test::scratchDir("paraview-export-it's");
    const Volume v = test::sphereAbovePlane({20, 20, 16}, glm::dvec3(9.5, 9.5, 9.0), 4.0, 3.0);
    writeNrrd(dir / "ball.nrrd", v, ScalarType::UInt8, NrrdEncoding::Raw);
    // Node values that print with many digits: the round trip must be exact.
    std::ofstream(dir / "tf.json") << R"({"Name": "thirds", "ColorSpace": "HSV",
      "RGBPoints": [0, 0.1, 0.2, 0.30000000000000004, 0.3333333333333333, 1, 0.6666666666666666, 0.125],
      "Points": [0, 0, 0.5, 0, 0.7071067811865476, 0.95, 0.4, 0.25, 1, 1, 0.5, 0],
      "ScalarOpacityUnitDistance": 2.5})";
    std::ofstream(dir / "scene.json") << R"({"volume": "ball.nrrd", "transfer_function": "tf.json",
      "image": {"width": 48, "height": 32}, "background": [0.2, 0.5, 0.0], "ambient": 0.2,
      "light_volume": {"resolution": 16}})";
    std::ofstream(dir / "eye.json") << R"({"volume": "ball.nrrd", "transfer_function": "tf.json",
      "image": {"width": 48, "height": 32}, "light_volume": {"resolution": 16}})";
    path = lightPath();
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }

  // A scene read as the CLI reads it, from a path relative to the current folder, so that
  // its volume path is relative too.
  Scene scene(const std::string& name) const { return loadScene(fs::relative(dir / name)); }

  // Three frames: a key and one fill; a key, a fill and two details; and a full rig of
  // seven lights, more than ParaView's volume mapper takes.
  LightPath lightPath() const {
    LightPath p;
    p.scene = (dir / "scene.json").string();
    p.fps = 4.0;
    p.bound_frame = "world";
    p.grid = keyLightGrid(4);  // what the file's reader checks; the export does not read it
    for (int k = 0; k < 3; ++k) {
      LightPathFrame f;
      f.frame = 10 + k;
      f.time_s = f.frame / p.fps;
      f.camera.position = {60.0 - 5.0 * k, -40.0, 30.0};
      f.camera.focal_point = {9.5, 9.5, 7.5};
      f.camera.view_up = {0.0, 0.0, 1.0};
      f.camera.view_angle_deg = 25.0 + k;
      f.key = LonLat{(30.0 + 7.0 * k) * kDeg, (40.0 - 3.0 * k) * kDeg};
      f.key_world = glm::normalize(glm::dvec3(0.3 + 0.1 * k, -0.7, 0.6));
      p.frames.push_back(f);
    }
    p.frames[0].fills = {planned(200.0, 35.0, 0.4, LightRole::Fill)};
    p.frames[1].fills = {planned(-120.0, 50.0, 0.25, LightRole::Fill)};
    p.frames[1].details = {planned(10.0, 12.5, 0.125, LightRole::Detail), planned(95.0, 20.0, 0.3, LightRole::Detail)};
    p.frames[2].fills = {planned(180.0, 30.0, 0.5, LightRole::Fill), planned(240.0, 45.0, 0.05, LightRole::Fill),
                         planned(300.0, 60.0, 0.3, LightRole::Fill)};
    p.frames[2].details = {planned(0.0, 10.0, 0.2, LightRole::Detail), planned(90.0, 15.0, 0.01, LightRole::Detail),
                           planned(45.0, 20.0, 0.6, LightRole::Detail)};
    return p;
  }

  fs::path dir;
  LightPath path;
};

TEST_F(ParaViewExport, FillsAndDetailsAreCameraLightsAtTheirEyeVectors) {
  path.frames.pop_back();  // the full rig is the capping test's
  const nlohmann::json data = scriptData(paraViewScript(path, scene("eye.json")));
  ASSERT_EQ(data.at("frames").size(), path.frames.size());
  for (std::size_t f = 0; f < path.frames.size(); ++f) {
    const LightPathFrame& planned_frame = path.frames[f];
    const nlohmann::json& frame = data["frames"][f];
    EXPECT_EQ(frame.at("frame").get<int>(), planned_frame.frame);
    EXPECT_EQ(frame.at("dropped_lights").size(), 0u);
    const nlohmann::json& lights = frame.at("lights");
    ASSERT_EQ(lights.size(), 1 + planned_frame.fills.size() + planned_frame.details.size()) << "frame " << f;
    std::vector<PlannedLight> accessories = planned_frame.fills;
    accessories.insert(accessories.end(), planned_frame.details.begin(), planned_frame.details.end());
    for (std::size_t k = 0; k < accessories.size(); ++k) {
      const nlohmann::json& light = lights[k + 1];
      const Light& expected = accessories[k].light;
      EXPECT_EQ(light.at("coords"), "Camera");
      EXPECT_EQ(light.at("role"), lightRoleName(expected.role));
      EXPECT_EQ(vec3(light.at("position")), eyeVectorFromLonLat(expected.direction)) << "frame " << f << ", " << k;
      EXPECT_EQ(light.at("planned_intensity").get<double>(), expected.intensity);
    }
    // The camera as planned.
    const nlohmann::json& camera = frame.at("camera");
    EXPECT_EQ(vec3(camera.at("Position")), planned_frame.camera.position);
    EXPECT_EQ(vec3(camera.at("FocalPoint")), planned_frame.camera.focal_point);
    EXPECT_EQ(vec3(camera.at("ViewUp")), planned_frame.camera.view_up);
    EXPECT_EQ(camera.at("ViewAngle").get<double>(), planned_frame.camera.view_angle_deg);
  }
}

TEST_F(ParaViewExport, TheKeyLightFollowsTheBoundFrame) {
  const Scene s = scene("eye.json");
  path.bound_frame = "world";
  const nlohmann::json world = scriptData(paraViewScript(path, s));
  path.bound_frame = "eye";
  const nlohmann::json eye = scriptData(paraViewScript(path, s));
  for (std::size_t f = 0; f < path.frames.size(); ++f) {
    const nlohmann::json& in_scene = world["frames"][f]["lights"][0];
    EXPECT_EQ(in_scene.at("role"), "key");
    EXPECT_EQ(in_scene.at("coords"), "Scene");
    EXPECT_EQ(vec3(in_scene.at("position")), path.frames[f].key_world) << "frame " << f;
    const nlohmann::json& in_camera = eye["frames"][f]["lights"][0];
    EXPECT_EQ(in_camera.at("role"), "key");
    EXPECT_EQ(in_camera.at("coords"), "Camera");
    EXPECT_EQ(vec3(in_camera.at("position")), eyeVectorFromLonLat(path.frames[f].key)) << "frame " << f;
    EXPECT_EQ(in_camera.at("planned_intensity").get<double>(), 1.0);
  }
}

// ParaView sums the lights' diffuse terms: each light gets its share of the planned
// intensities, and the shares add up to the lit part 1 - ambient.
TEST_F(ParaViewExport, IntensitiesAreTheRigsSharesOfTheLitPart) {
  const Scene s = scene("scene.json");
  ASSERT_EQ(s.render.ambient, 0.2);
  path.frames.pop_back();
  const nlohmann::json data = scriptData(paraViewScript(path, s));
  EXPECT_EQ(data.at("ambient").get<double>(), 0.2);
  for (std::size_t f = 0; f < path.frames.size(); ++f) {
    double planned_total = 1.0;  // the key light
    for (const auto& p : path.frames[f].fills) planned_total += p.light.intensity;
    for (const auto& p : path.frames[f].details) planned_total += p.light.intensity;
    double sum = 0.0;
    for (const nlohmann::json& light : data["frames"][f]["lights"]) {
      const double planned_intensity = light.at("planned_intensity").get<double>();
      EXPECT_NEAR(light.at("intensity").get<double>(), 0.8 * planned_intensity / planned_total, 1e-15);
      sum += light.at("intensity").get<double>();
    }
    EXPECT_NEAR(sum, 0.8, 1e-12) << "frame " << f;
  }
}

// Seven planned lights, and with the scene's ambient one slot for the ambient light: the
// key and the four strongest others are kept, the two weakest listed as dropped.
TEST_F(ParaViewExport, AFrameKeepsTheKeyAndItsStrongestLightsWithinParaViewsLimit) {
  const nlohmann::json with_ambient = scriptData(paraViewScript(path, scene("scene.json")));
  const nlohmann::json& frame = with_ambient["frames"][2];
  ASSERT_EQ(frame.at("lights").size(), static_cast<std::size_t>(kParaViewMaxVolumeLights - 1));
  ASSERT_EQ(frame.at("dropped_lights").size(), 2u);
  EXPECT_EQ(frame["lights"][0].at("role"), "key");
  std::vector<double> kept;
  for (const nlohmann::json& light : frame["lights"]) kept.push_back(light.at("planned_intensity").get<double>());
  EXPECT_EQ(kept, (std::vector<double>{1.0, 0.5, 0.3, 0.2, 0.6}));  // in rig order: fills, then details
  EXPECT_EQ(frame["dropped_lights"][0].at("planned_intensity").get<double>(), 0.05);
  EXPECT_EQ(frame["dropped_lights"][1].at("planned_intensity").get<double>(), 0.01);
  // Without ambient, six fit.
  const nlohmann::json no_ambient = scriptData(paraViewScript(path, scene("eye.json")));
  EXPECT_EQ(no_ambient["frames"][2].at("lights").size(), static_cast<std::size_t>(kParaViewMaxVolumeLights));
  EXPECT_EQ(no_ambient["frames"][2].at("dropped_lights").size(), 1u);
}

TEST_F(ParaViewExport, TheSceneRoundTripsAndTheVolumePathIsAbsolute) {
  const Scene s = scene("scene.json");
  ASSERT_TRUE(s.volume_path.is_relative()) << s.volume_path;
  const nlohmann::json data = scriptData(paraViewScript(path, s));
  const fs::path volume = data.at("volume").get<std::string>();
  EXPECT_TRUE(volume.is_absolute()) << volume;
  EXPECT_TRUE(fs::equivalent(volume, dir / "ball.nrrd")) << volume;  // through the quote in its name
  const nlohmann::json& tf = data.at("transfer_function");
  const TransferFunction& expected = s.transfer_function;
  const std::vector<double> rgb = tf.at("RGBPoints"), points = tf.at("Points");
  ASSERT_EQ(rgb.size(), 4 * expected.color.size());
  for (std::size_t k = 0; k < expected.color.size(); ++k) {
    EXPECT_EQ(rgb[4 * k], expected.color[k].x);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb[4 * k + 1 + c], expected.color[k].rgb[c]);
  }
  ASSERT_EQ(points.size(), 4 * expected.opacity.size());
  for (std::size_t k = 0; k < expected.opacity.size(); ++k) {
    EXPECT_EQ(points[4 * k], expected.opacity[k].x);
    EXPECT_EQ(points[4 * k + 1], expected.opacity[k].opacity);
    EXPECT_EQ(points[4 * k + 2], expected.opacity[k].midpoint);
    EXPECT_EQ(points[4 * k + 3], expected.opacity[k].sharpness);
  }
  EXPECT_EQ(points[4], 0.7071067811865476);
  EXPECT_EQ(tf.at("ColorSpace"), "HSV");
  EXPECT_EQ(tf.at("ScalarOpacityUnitDistance").get<double>(), 2.5);
  EXPECT_EQ(data.at("image_size"), nlohmann::json({48, 32}));
  // Encoded as Keylight's PNGs show it: ParaView shows a colour as given.
  EXPECT_EQ(s.render.background, glm::dvec3(0.2, 0.5, 0.0));
  EXPECT_EQ(vec3(data.at("background")), glm::dvec3(linearToSrgb(0.2f), linearToSrgb(0.5f), linearToSrgb(0.0f)));
  EXPECT_TRUE(data.at("frames_dir").is_null());
}

TEST_F(ParaViewExport, RefusesALightPathWithNoFrames) {
  path.frames.clear();
  EXPECT_THROW(paraViewScript(path, scene("scene.json")), std::invalid_argument);
}

// The script is Python whose data block Python reads: `--help` runs without ParaView.
TEST_F(ParaViewExport, TheScriptRunsUnderPythonAsFarAsItsHelp) {
  if (std::system("python3 --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "no python3";
  ParaViewExportOptions options;
  options.frames_dir = dir / "frames ''' here";
  std::ofstream(dir / "lights.py") << paraViewScript(path, scene("scene.json"), options);
  const std::string cmd = "python3 " + test::shellQuoted((dir / "lights.py").string()) + " --help >" +
                          test::shellQuoted((dir / "help.txt").string()) + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << readText(dir / "help.txt");
  const std::string help = readText(dir / "help.txt");
  EXPECT_NE(help.find("--output DIR"), std::string::npos) << help;
  EXPECT_NE(help.find("frames ''' here"), std::string::npos) << help;  // the data's frames_dir, read by Python
}

class ExportParaViewCli : public ParaViewExport {
 protected:
  CliResult run(const std::vector<std::string>& args) const { return test::runCli(args, dir); }
  void expectCleanFailure(const CliResult& r, const std::string& names, const fs::path& output) const {
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(r.err.rfind("keylight: error: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << "does not name \"" << names << "\": " << r.err;
    EXPECT_FALSE(fs::exists(output)) << output;
  }
};

TEST_F(ExportParaViewCli, AMissingLightPathIsOneLineAndNoScript) {
  const fs::path missing = dir / "nowhere" / "lightpath.json", script = dir / "lights.py";
  expectCleanFailure(run({"export-paraview", missing.string(), "-o", script.string()}), missing.string(), script);
}

TEST_F(ExportParaViewCli, WritesTheScriptFindingARelativeSceneBesideTheLightPath) {
  // As animate records it: relative to the folder it ran in, here the light path's own.
  path.scene = "scene.json";
  writeLightPath(dir / "lightpath.json", path);
  const fs::path script = dir / "lights.py";
  const CliResult r = run({"export-paraview", (dir / "lightpath.json").string(), "-o", script.string(), "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json data = scriptData(readText(script));
  EXPECT_EQ(data.at("frames").size(), 3u);
  EXPECT_TRUE(fs::equivalent(data.at("scene").get<std::string>(), dir / "scene.json"));
  EXPECT_TRUE(fs::equivalent(data.at("light_path").get<std::string>(), dir / "lightpath.json"));

  // --scene replaces it; a scene that is nowhere is one line and no script.
  fs::remove(script);
  path.scene = "gone.json";
  writeLightPath(dir / "lightpath.json", path);
  expectCleanFailure(run({"export-paraview", (dir / "lightpath.json").string(), "-o", script.string()}), "gone.json",
                     script);
  const CliResult given = run({"export-paraview", (dir / "lightpath.json").string(), "-o", script.string(), "--scene",
                               (dir / "eye.json").string(), "--frames-dir", (dir / "pv").string(), "-q"});
  ASSERT_EQ(given.status, 0) << given.err;
  const nlohmann::json given_data = scriptData(readText(script));
  EXPECT_EQ(given_data.at("ambient").get<double>(), 0.0);
  EXPECT_EQ(given_data.at("frames_dir").get<std::string>(), (dir / "pv").string());
}

TEST_F(ExportParaViewCli, RefusesNoFramesAndWritingOverAnInput) {
  path.frames.clear();
  writeLightPath(dir / "empty.json", path);
  const fs::path script = dir / "lights.py";
  expectCleanFailure(run({"export-paraview", (dir / "empty.json").string(), "-o", script.string()}), "no frames",
                     script);
  // The frames folder may not be one that holds an input: the scene's folder here.
  writeLightPath(dir / "lightpath.json", lightPath());
  expectCleanFailure(
      run({"export-paraview", (dir / "lightpath.json").string(), "-o", script.string(), "--frames-dir", dir.string()}),
      "refusing", script);
}

}  // namespace
}  // namespace keylight
