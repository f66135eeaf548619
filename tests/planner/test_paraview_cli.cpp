// keylight animate and render on a ParaView state: the state alone is enough, its frames
// are ParaView's frames, and --scene replaces what it names.

#include <keylight/planner/light_path.h>
#include <keylight/render/image_io.h>
#include <keylight/render/volume_io.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "analytic_scenes.h"
#include "cli_run.h"
#include "paraview_state_xml.h"
#include "test_data.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;

struct StateRun {
  fs::path dir = test::scratchDir("paraview-cli");
  fs::path state = dir / "design.pvsm";
  test::StateSpec spec;
  StateRun() {
    const Volume ball = test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [](const glm::dvec3& p) {
      return glm::length(p - glm::dvec3(7.5)) < 5.0 ? 200.0f : 0.0f;
    });
    writeNrrd(dir / "ball.nrrd", ball, ScalarType::UInt8, NrrdEncoding::Raw);
    spec.keyframes = {test::StateKeyframe{0.0, {7.5, -60, 7.5}, {7.5, 7.5, 7.5}, {0, 0, 1}, 30},
                      test::StateKeyframe{0.5, {60, 7.5, 20}, {7.5, 7.5, 7.5}, {0, 0, 1}, 30},
                      test::StateKeyframe{1.0, {7.5, 60, 7.5}, {7.5, 7.5, 7.5}, {0, 0, 1}, 30}};
    spec.number_of_frames = 4;
    spec.view_width = 40;
    spec.view_height = 30;
    spec.volume_file = (dir / "ball.nrrd").string();
    spec.rgb_points = {0, 1, 1, 1, 200, 0.9, 0.8, 0.7};
    spec.opacity_points = {0, 0, 0.5, 0, 200, 0.9, 0.5, 0};
    test::writeState(state, spec);
  }
};

const std::vector<std::string> kCheapPlan = {"--key-n",     "4",  "--accessory-n", "3",
                                             "--view-size", "24", "--no-video",    "-q"};

std::vector<std::string> withCheapPlan(std::vector<std::string> args) {
  args.insert(args.end(), kCheapPlan.begin(), kCheapPlan.end());
  return args;
}

TEST(ParaViewCli, AnimateRendersTheStatesFramesFromTheStateAlone) {
  StateRun run;
  const fs::path out = run.dir / "out";
  const test::CliResult r =
      test::runCli(withCheapPlan({"animate", run.state.string(), "-o", out.string(), "--fps", "24"}), run.dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const LightPath path = readLightPath(out / "lightpath.json");
  EXPECT_EQ(path.scene, run.state.string());
  EXPECT_EQ(path.scene_overrides, "");
  ASSERT_EQ(path.frames.size(), 4u);  // ParaView's NumberOfFrames, whatever --fps is
  EXPECT_EQ(path.frames[0].camera.position, glm::dvec3(7.5, -60, 7.5));
  EXPECT_EQ(path.frames[3].camera.position, glm::dvec3(7.5, 60, 7.5));
  EXPECT_NEAR(path.frames[3].time_s, 3.0 / 24.0, 1e-12);
  for (const LightPathFrame& f : path.frames) EXPECT_TRUE(fs::exists(out / f.image)) << f.image;
}

TEST(ParaViewCli, SceneOverridesReplaceTheStatesFields) {
  StateRun run;
  const fs::path overrides = run.dir / "mine.json";
  std::ofstream(overrides) << R"({"image": {"width": 20, "height": 16}, "light_volume": {"resolution": 16}})";
  const fs::path out = run.dir / "out";
  const test::CliResult r = test::runCli(
      withCheapPlan({"animate", run.state.string(), "--scene", overrides.string(), "-o", out.string(), "--fps", "6"}),
      run.dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const LightPath path = readLightPath(out / "lightpath.json");
  EXPECT_EQ(path.scene_overrides, overrides.string());
  ASSERT_FALSE(path.frames.empty());
  const ImageData frame = readImage(out / path.frames[0].image);
  EXPECT_EQ(frame.width, 20);
  EXPECT_EQ(frame.height, 16);
}

TEST(ParaViewCli, RenderSeesTheViewAsItWasSaved) {
  StateRun run;
  const fs::path png = run.dir / "view.png";
  const test::CliResult r = test::runCli({"render", run.state.string(), "-o", png.string(), "-q"}, run.dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const ImageData image = readImage(png);
  EXPECT_EQ(image.width, 40);  // the state's ViewSize
  EXPECT_EQ(image.height, 30);
}

}  // namespace
}  // namespace keylight
