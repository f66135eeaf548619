// A ParaView state as a scene: what it sets, what a --scene file replaces, and the errors.

#include <keylight/render/image_io.h>
#include <keylight/render/scene.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "paraview_state_xml.h"
#include "test_data.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;

struct StateScene {
  fs::path dir = test::scratchDir("paraview-scene");
  fs::path volume = dir / "engine.nrrd";
  fs::path state = dir / "scene.pvsm";
  test::StateSpec spec;
  StateScene() {
    std::ofstream(volume) << "NRRD0004\n";
    spec.keyframes = {test::StateKeyframe{0.0, {0, -600, 50}, {127, 127, 55}, {0, 0, 1}, 30},
                      test::StateKeyframe{1.0, {600, 0, 50}, {127, 127, 55}, {0, 0, 1}, 30}};
    spec.number_of_frames = 9;
    spec.volume_file = volume.string();
    test::writeState(state, spec);
  }
};

std::string loadError(const fs::path& file, const SceneLoadOptions& options = {}) {
  try {
    loadScene(file, options);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

TEST(ParaViewScene, TheStateSetsVolumeTransferFunctionViewAndAnimation) {
  StateScene s;
  const Scene scene = loadScene(s.state, SceneLoadOptions{.overrides = {}, .fps = 24.0});
  EXPECT_EQ(scene.file, s.state);
  EXPECT_EQ(scene.volume_path, fs::absolute(s.volume));
  const TransferFunction& tf = scene.transfer_function;
  EXPECT_EQ(tf.color_space, TransferFunction::ColorSpace::Lab);
  ASSERT_EQ(tf.color.size(), 2u);
  EXPECT_EQ(tf.color[1].x, 255.0);
  EXPECT_EQ(tf.color[1].rgb, glm::dvec3(1.0, 0.9, 0.8));
  ASSERT_EQ(tf.opacity.size(), 2u);
  EXPECT_EQ(tf.opacity[1].opacity, 0.8);
  EXPECT_EQ(tf.opacity_unit_distance, 2.5);
  EXPECT_EQ(scene.render.width, 96);
  EXPECT_EQ(scene.render.height, 64);
  EXPECT_EQ(scene.render.ambient, 0.1);
  // ParaView's displayed colour, decoded to Keylight's linear background.
  EXPECT_EQ(scene.render.background, glm::dvec3(srgbToLinear(0.1f), srgbToLinear(0.2f), srgbToLinear(0.3f)));
  EXPECT_NEAR(linearToSrgb(static_cast<float>(scene.render.background.z)), 0.3f, 1e-6f);
  ASSERT_TRUE(scene.camera);  // render and plan see the view as it was saved
  EXPECT_EQ(scene.camera->position, glm::dvec3(0, -500, 0));
  ASSERT_TRUE(scene.camera_path);
  EXPECT_EQ(scene.camera_path->frameTimes(24.0).size(), 9u);  // ParaView's 9 frames
  EXPECT_EQ(scene.camera_path->interpolation(), KeyframeInterpolation::Spline);
}

TEST(ParaViewScene, EachFieldOfTheOverridesReplacesTheStatesWhole) {
  StateScene s;
  fs::create_directories(s.dir / "mine");
  std::ofstream(s.dir / "mine" / "other.nrrd") << "NRRD0004\n";
  const fs::path overrides = s.dir / "mine" / "overrides.json";
  std::ofstream(overrides) << R"({"volume": "other.nrrd", "image": {"width": 32},
      "camera_path": {"type": "orbit", "FocalPoint": [0, 0, 0], "Distance": 10, "Duration": 2}})";
  const Scene scene = loadScene(s.state, SceneLoadOptions{.overrides = overrides, .fps = 10.0});
  EXPECT_EQ(scene.volume_path, s.dir / "mine" / "other.nrrd");  // relative to the overrides
  EXPECT_EQ(scene.render.width, 32);
  EXPECT_EQ(scene.render.height, RayCastSettings{}.height);  // "image" replaced whole
  ASSERT_TRUE(scene.camera_path);
  EXPECT_TRUE(scene.camera_path->isOrbit());
  EXPECT_EQ(scene.transfer_function.opacity_unit_distance, 2.5);  // kept from the state
  bool listed = false;
  for (const Scene::SourceFile& f : scene.files) listed |= f.file == overrides;
  EXPECT_TRUE(listed) << "a command must never write over the overrides file";
}

TEST(ParaViewScene, AStateWithoutAVolumeNeedsOneFromTheOverrides) {
  StateScene s;
  s.spec.volume_file.clear();
  test::writeState(s.state, s.spec);
  const std::string e = loadError(s.state);
  EXPECT_EQ(e.rfind(s.state.string() + ": the state shows no volume", 0), 0u) << e;
  EXPECT_NE(e.find("--scene"), std::string::npos) << e;

  const fs::path overrides = s.dir / "volume.json";
  std::ofstream(overrides) << R"({"volume": "engine.nrrd", "transfer_function":
      {"RGBPoints": [0, 1, 1, 1, 255, 1, 1, 1], "Points": [0, 0, 0.5, 0, 255, 1, 0.5, 0]}})";
  EXPECT_EQ(loadScene(s.state, SceneLoadOptions{.overrides = overrides}).volume_path, s.volume);
}

TEST(ParaViewScene, OverridesOfAPlainSceneFileAreRefused) {
  StateScene s;
  const fs::path scene = s.dir / "scene.json";
  std::ofstream(scene) << R"({"volume": "engine.nrrd", "transfer_function":
      {"RGBPoints": [0, 1, 1, 1, 255, 1, 1, 1], "Points": [0, 0, 0.5, 0, 255, 1, 0.5, 0]}})";
  const std::string e = loadError(scene, SceneLoadOptions{.overrides = scene});
  EXPECT_NE(e.find("scene overrides apply to a ParaView state"), std::string::npos) << e;
}

}  // namespace
}  // namespace keylight
