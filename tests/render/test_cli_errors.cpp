// The keylight program on bad input: every failure must exit non-zero with exactly one
// line "keylight: error: ..." on stderr that names the offending file (or option value),
// and must leave no output (nor a hidden temporary file) behind. Plus one success run
// of `render` and `info` on a small analytic volume.

#include <keylight/render/image_io.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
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

void writeText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

// Inputs live in dir/in, outputs in dir/out (which the checks expect to stay clean).
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Named by test and process: scratchDir's unseeded rand() alone repeats across the
    // one-process-per-test runs of ctest -j.
    dir = test::scratchDir(std::string("cli-") + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "-" +
                           std::to_string(::getpid()));
    in = dir / "in";
    out = dir / "out";
    fs::create_directories(in);
    fs::create_directories(out);
    png = out / "image.png";
    exr = out / "image.exr";
    // A 16^3 ball of value 1 in air (0); the step transfer function makes it opaque.
    const Volume ball = test::makeVolume({16, 16, 16}, glm::dvec3(1.0), [](const glm::dvec3& p) {
      return glm::length(p - glm::dvec3(7.5)) < 5.0 ? 1.0f : 0.0f;
    });
    writeNrrd(in / "ball.nrrd", ball, ScalarType::UInt8, NrrdEncoding::Raw);
    writeText(in / "tf.json", R"({"Name": "step", "RGBPoints": [0, 1, 1, 1, 1, 0.9, 0.8, 0.7],
                                  "Points": [0, 0, 0.5, 0, 1, 0.9, 0.5, 0]})");
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }

  CliResult run(const std::vector<std::string>& args) const { return test::runCli(args, dir); }

  // A scene file in `in` with the given volume/TF names and extra JSON members.
  fs::path scene(const std::string& volume = "ball.nrrd", const std::string& tf = "tf.json",
                 const std::string& extra = R"("image": {"width": 40, "height": 30})") const {
    const fs::path file = in / "scene.json";
    writeText(file, "{\"volume\": \"" + volume + "\", \"transfer_function\": \"" + tf +
                        "\", \"light_volume\": {\"resolution\": 16}" + (extra.empty() ? "" : ", " + extra) + "}\n");
    return file;
  }

  // render SCENE -o out/image.png --exr out/image.exr -q [extra...]
  CliResult render(const fs::path& scene_file, std::vector<std::string> extra = {}) const {
    std::vector<std::string> args = {"render", scene_file.string(), "-o", png.string(), "--exr", exr.string(), "-q"};
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args);
  }

  // The error contract; `names` must appear in the message.
  void expectCleanFailure(const CliResult& r, const std::string& names) const {
    EXPECT_NE(r.status, 0) << "stderr: " << r.err;
    EXPECT_EQ(r.err.rfind("keylight: error: ", 0), 0u) << "stderr: " << r.err;
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.back(), '\n') << "stderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << "does not name \"" << names << "\": " << r.err;
    EXPECT_FALSE(fs::exists(png)) << "PNG left behind";
    EXPECT_FALSE(fs::exists(exr)) << "EXR left behind";
    for (const auto& e : fs::directory_iterator(out)) {
      EXPECT_NE(e.path().filename().string().front(), '.') << "temporary left: " << e.path();
    }
  }

  // The ball NRRD's header with one line replaced, and `data` bytes after it.
  void writeNrrdText(const fs::path& file, const std::string& from, const std::string& to,
                     std::size_t data_bytes = 16 * 16 * 16) const {
    std::string header = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\nendian: little\nencoding: raw\n";
    header.replace(header.find(from), from.size(), to);
    writeText(file, header + "\n" + std::string(data_bytes, '\0'));
  }

  fs::path dir, in, out, png, exr;
};

TEST_F(CliTest, MissingSceneFile) { expectCleanFailure(render(in / "nope.json"), "nope.json"); }

TEST_F(CliTest, MalformedSceneJson) {
  const fs::path file = in / "broken.json";
  writeText(file, "{\"volume\": \"ball.nrrd\",\n \"image\": {\"width\": 40,,}\n");
  expectCleanFailure(render(file), "broken.json");
}

TEST_F(CliTest, SceneVolumeFileMissing) { expectCleanFailure(render(scene("gone.nrrd")), "gone.nrrd"); }

TEST_F(CliTest, TruncatedVolume) {
  const fs::path file = in / "cut.nrrd";
  fs::copy_file(in / "ball.nrrd", file);
  fs::resize_file(file, fs::file_size(file) - 100);
  expectCleanFailure(render(scene("cut.nrrd")), "cut.nrrd");
}

TEST_F(CliTest, NrrdSizesDoNotMatchData) {
  // Header says 16x16x15, data holds 16x16x16 bytes.
  writeNrrdText(in / "sizes.nrrd", "sizes: 16 16 16", "sizes: 16 16 15");
  expectCleanFailure(render(scene("sizes.nrrd")), "sizes.nrrd");
}

TEST_F(CliTest, NrrdUnknownType) {
  writeNrrdText(in / "type.nrrd", "type: uint8", "type: complex128");
  expectCleanFailure(render(scene("type.nrrd")), "type.nrrd");
}

TEST_F(CliTest, NrrdUnknownEncoding) {
  writeNrrdText(in / "enc.nrrd", "encoding: raw", "encoding: base64");
  expectCleanFailure(render(scene("enc.nrrd")), "enc.nrrd");
}

TEST_F(CliTest, VolumeWithZeroSize) {
  writeNrrdText(in / "zero.nrrd", "sizes: 16 16 16", "sizes: 16 0 16", 0);
  expectCleanFailure(render(scene("zero.nrrd")), "zero.nrrd");
}

TEST_F(CliTest, OneVoxelThickVolumeCannotBeInterpolated) {
  const Volume flat = test::makeVolume({8, 8, 1}, glm::dvec3(1.0), [](const glm::dvec3&) { return 1.0f; });
  writeNrrd(in / "flat.nrrd", flat, ScalarType::UInt8, NrrdEncoding::Raw);
  expectCleanFailure(render(scene("flat.nrrd")), "flat.nrrd");
}

TEST_F(CliTest, TransferFunctionWithUnsortedPoints) {
  writeText(in / "unsorted.json", R"({"RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1],
                                      "Points": [0.6, 0, 0.5, 0, 0.2, 0.9, 0.5, 0]})");
  expectCleanFailure(render(scene("ball.nrrd", "unsorted.json")), "unsorted.json");
}

TEST_F(CliTest, TransferFunctionWithNaN) {
  // JSON has no NaN: as a string it is not a number, as a bare literal the file is malformed.
  writeText(in / "nan_string.json", R"({"RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1],
                                        "Points": [0, 0, 0.5, 0, 1, "nan", 0.5, 0]})");
  expectCleanFailure(render(scene("ball.nrrd", "nan_string.json")), "nan_string.json");
  writeText(in / "nan_literal.json", R"({"RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1],
                                         "Points": [0, 0, 0.5, 0, 1, NaN, 0.5, 0]})");
  expectCleanFailure(render(scene("ball.nrrd", "nan_literal.json")), "nan_literal.json");
}

TEST_F(CliTest, ImageWidthZeroOrNegative) {
  expectCleanFailure(render(scene("ball.nrrd", "tf.json", R"("image": {"width": 0, "height": 30})")), "scene.json");
  expectCleanFailure(render(scene("ball.nrrd", "tf.json", R"("image": {"width": -8, "height": 30})")), "scene.json");
}

TEST_F(CliTest, OutputFolderDoesNotExist) {
  const fs::path missing = out / "no_such_folder" / "image.png";
  const CliResult r = run({"render", scene().string(), "-o", missing.string(), "-q"});
  expectCleanFailure(r, "no_such_folder");
  EXPECT_FALSE(fs::exists(missing.parent_path()));
}

TEST_F(CliTest, OutputWithUnsupportedExtension) {
  const fs::path jpg = out / "image.jpg";
  expectCleanFailure(run({"render", scene().string(), "-o", jpg.string(), "-q"}), "image.jpg");
  EXPECT_FALSE(fs::exists(jpg));
  // The EXR option is held to its own extension.
  expectCleanFailure(run({"render", scene().string(), "-o", png.string(), "--exr", (out / "x.tif").string()}), "x.tif");
}

TEST_F(CliTest, UnknownPreset) { expectCleanFailure(render(scene(), {"--preset", "studio"}), "studio"); }

TEST_F(CliTest, MalformedLight) {
  expectCleanFailure(render(scene(), {"--light", "45,abc,1"}), "45,abc,1");
  expectCleanFailure(render(scene(), {"--light", "45,30"}), "45,30");
}

// Option values CLI11 rejects go through the same one-line error contract.
TEST_F(CliTest, BadThreadsValue) { expectCleanFailure(render(scene(), {"--threads", "abc"}), "abc"); }

TEST_F(CliTest, ExrTargetIsAFolderLeavesNoPng) {
  // The EXR can only fail when written, after the PNG: the PNG must not stay behind
  // without its EXR.
  std::error_code ec;
  fs::create_directories(exr);
  const CliResult r = render(scene());
  fs::remove(exr, ec);  // the folder this test made; expectCleanFailure checks nothing is there
  expectCleanFailure(r, "image.exr");
}

// Success: a small analytic scene renders to a PNG of the requested size, and `info`
// describes the volume.
TEST_F(CliTest, RendersSmallSceneAndDescribesVolume) {
  const CliResult r = render(scene());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");  // -q: no timing line
  const ImageData image = readImage(png);
  EXPECT_EQ(image.width, 40);
  EXPECT_EQ(image.height, 30);
  EXPECT_TRUE(fs::exists(exr));
  // The ball in the middle is lit; the corner shows the black background.
  const std::size_t channels = image.channels.size();
  ASSERT_EQ(image.pixels.size(), std::size_t(40 * 30) * channels);
  EXPECT_GT(image.pixels[(15 * 40 + 20) * channels], image.pixels[0] + 0.2f) << "the ball should be visible";
  for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().filename().string().front(), '.');

  const CliResult info = run({"info", (in / "ball.nrrd").string()});
  ASSERT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("16 x 16 x 16"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("uint8"), std::string::npos) << info.out;
}

TEST_F(CliTest, InfoOnMissingVolume) {
  const CliResult r = run({"info", (in / "absent.nrrd").string()});
  expectCleanFailure(r, "absent.nrrd");
}

TEST_F(CliTest, PlanWritesRigSliceAndLandscape) {
  const fs::path rig = out / "rig.json", landscape = out / "key.png";
  const std::string slice = (out / "key").string();
  const CliResult r = run({"plan", scene().string(), "-o", rig.string(), "--landscape", landscape.string(), "--slice",
                           slice, "--key-n", "2", "--accessory-n", "2", "--view-size", "24", "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("key light: longitude"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("time (simplified): key"), std::string::npos) << r.out;
  // The rig is the scene's light schema with one key light first.
  const std::string rig_text = readText(rig);
  EXPECT_NE(rig_text.find("\"lights\""), std::string::npos);
  EXPECT_NE(rig_text.find("\"key\""), std::string::npos);
  // The slice: 5 x 2 nodes at n = 2 (longitude 0..pi and latitude 0, pi/4 at step pi/4).
  EXPECT_EQ(fs::file_size(slice + ".raw"), 5u * 2u * sizeof(float));
  EXPECT_NE(readText(slice + ".json").find("\"lon_count\": 5"), std::string::npos);
  EXPECT_TRUE(fs::exists(landscape));
  // The planned rig renders.
  const CliResult r2 = run({"render", scene().string(), "--rig", rig.string(), "-o", png.string(), "-q"});
  EXPECT_EQ(r2.status, 0) << r2.err;
}

TEST_F(CliTest, PlanTakesEitherBasisLayoutAndRejectsOthers) {
  const fs::path rig = out / "rig.json";
  for (const char* basis : {"paper-mean", "two-rings"}) {
    const CliResult r = run({"plan", scene().string(), "-o", rig.string(), "--basis", basis, "--key-n", "2",
                             "--accessory-n", "2", "--view-size", "24", "-q"});
    EXPECT_EQ(r.status, 0) << basis << ": " << r.err;
    EXPECT_TRUE(fs::exists(rig)) << basis;
    fs::remove(rig);
  }
  const CliResult r = run({"plan", scene().string(), "-o", rig.string(), "--basis", "mean", "--key-n", "2", "-q"});
  expectCleanFailure(r, "mean");
  EXPECT_FALSE(fs::exists(rig));
}

TEST_F(CliTest, PlanRunsTheAccurateCheckByDefaultAndNotWithZero) {
  const fs::path rig = out / "rig.json";
  const std::vector<std::string> base = {"plan", scene().string(), "-o", rig.string(), "--key-n", "3", "--accessory-n",
                                         "2",    "--view-size",    "24", "-q"};
  const CliResult checked = run(base);
  ASSERT_EQ(checked.status, 0) << checked.err;
  EXPECT_NE(checked.out.find("accurate check"), std::string::npos) << checked.out;
  EXPECT_NE(checked.out.find("accurate objective"), std::string::npos) << checked.out;
  std::vector<std::string> off = base;
  off.insert(off.end(), {"--accurate-check", "0"});
  const CliResult plain = run(off);
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(plain.out.find("accurate check"), std::string::npos) << plain.out;
  fs::remove(rig);
}

// --phases M plans the key on the mean objective over M x M sub-pixel phases (both
// planners), says so, and refuses M outside [1, 8] before writing anything.
TEST_F(CliTest, PlanAveragesTheKeyObjectiveOverSubpixelPhasesWhenAsked) {
  const fs::path rig = out / "rig.json";
  for (const bool accurate : {false, true}) {
    std::vector<std::string> args = {"plan", scene().string(), "-o", rig.string(), "--key-n", "2", "--accessory-n",
                                     "2",    "--view-size",    "24", "--phases",   "2",       "-q"};
    if (accurate) args.push_back("--accurate");
    const CliResult r = run(args);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("mean objective over 4 sub-pixel phases"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(rig));
    fs::remove(rig);
  }
  const CliResult one = run(
      {"plan", scene().string(), "-o", rig.string(), "--key-n", "2", "--accessory-n", "2", "--view-size", "24", "-q"});
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(one.out.find("sub-pixel phases"), std::string::npos) << one.out;
  fs::remove(rig);
  for (const char* bad : {"0", "9"}) {
    const CliResult r = run({"plan", scene().string(), "-o", rig.string(), "--phases", bad, "-q"});
    expectCleanFailure(r, "phases");
    EXPECT_FALSE(fs::exists(rig)) << bad;
  }
  // The separation of the checked maxima (KeySearchSettings::check_separation): with
  // --phases its default is kPhaseCheckSeparationDeg, the same plan as given explicitly.
  const std::vector<std::string> phased = {
      "plan", scene().string(), "-o", rig.string(), "--key-n", "3", "--accessory-n",
      "2",    "--view-size",    "24", "--phases",   "2",       "-q"};
  std::vector<std::string> explicit_separation = phased;
  explicit_separation.insert(explicit_separation.end(), {"--check-separation", "11.25"});
  const CliResult apart = run(explicit_separation);
  ASSERT_EQ(apart.status, 0) << apart.err;
  EXPECT_NE(apart.out.find("accurate check"), std::string::npos) << apart.out;
  const std::string apart_rig = readText(rig);
  fs::remove(rig);
  const CliResult by_default = run(phased);
  ASSERT_EQ(by_default.status, 0) << by_default.err;
  EXPECT_EQ(readText(rig), apart_rig);
  fs::remove(rig);
  const CliResult negative = run({"plan", scene().string(), "-o", rig.string(), "--check-separation", "-1", "-q"});
  expectCleanFailure(negative, "check-separation");
  EXPECT_FALSE(fs::exists(rig));
}

// The planner's light volumes (plannerLightVolumeResolution): the simplified planner's no
// finer than the 16^3 volume even though the scene asks for 64; the accurate planner's the
// scene's own; --light-volume fixes them.
TEST_F(CliTest, PlanSizesItsLightVolumesByTheSceneUnlessTold) {
  const fs::path scene_file = in / "scene64.json";
  writeText(scene_file, R"({"volume": "ball.nrrd", "transfer_function": "tf.json", "light_volume": {"resolution": 64},
                            "image": {"width": 40, "height": 30}})");
  const fs::path rig = out / "rig.json";
  auto resolution = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"plan", scene_file.string(), "-o", rig.string(), "--key-n", "2", "--accessory-n",
                                     "2",    "--view-size",       "24", "-q"};
    args.insert(args.end(), extra.begin(), extra.end());
    const CliResult r = run(args);
    EXPECT_EQ(r.status, 0) << r.err;
    int n = -1, scene_n = -1;
    const std::size_t at = r.out.find("light volumes: ");
    EXPECT_NE(at, std::string::npos) << r.out;
    if (at != std::string::npos) std::sscanf(r.out.c_str() + at, "light volumes: %d per axis (scene %d)", &n, &scene_n);
    EXPECT_EQ(scene_n, 64) << r.out;
    return n;
  };
  const int simplified = resolution({});
  EXPECT_GE(simplified, 2);
  EXPECT_LE(simplified, 16);
  EXPECT_EQ(resolution({"--accurate"}), 64);
  EXPECT_EQ(resolution({"--light-volume", "7"}), 7);
}

TEST_F(CliTest, PlanRejectsABasisApertureOutsideItsRange) {
  const fs::path rig = out / "rig.json";
  for (const char* aperture : {"0", "180", "wide"}) {
    const CliResult r = run({"plan", scene().string(), "-o", rig.string(), "--basis-aperture", aperture, "--key-n", "2",
                             "--view-size", "24", "-q"});
    expectCleanFailure(r, "basis-aperture");
    EXPECT_FALSE(fs::exists(rig)) << aperture;
  }
}

TEST_F(CliTest, PlanIntoMissingFolderFailsCleanly) {
  const CliResult r = run({"plan", scene().string(), "-o", (out / "nope" / "rig.json").string(), "--key-n", "2", "-q"});
  expectCleanFailure(r, "nope");
}

// A command that cannot fit in memory says so before it allocates: one line naming the
// need, the limit that binds and what lowers it; exit 1, no output. The limit here is the
// KEYLIGHT_MEMORY_LIMIT variable (the test sets it for the child only).
TEST_F(CliTest, ACommandThatCannotFitInMemoryIsRefusedBeforeItStarts) {
  const fs::path rig = out / "rig.json";
  ::setenv("KEYLIGHT_MEMORY_LIMIT", "64K", 1);
  const CliResult rendered = render(scene());
  const CliResult planned = run({"plan", scene().string(), "-o", rig.string(), "--key-n", "2", "-q"});
  ::unsetenv("KEYLIGHT_MEMORY_LIMIT");
  for (const CliResult* r : {&rendered, &planned}) {
    expectCleanFailure(*r, "scene.json");
    EXPECT_EQ(r->status, 1);
    EXPECT_NE(r->err.find("needs"), std::string::npos) << r->err;
    EXPECT_NE(r->err.find("KEYLIGHT_MEMORY_LIMIT allows 64 KiB"), std::string::npos) << r->err;
    EXPECT_NE(r->err.find("light_volume.resolution"), std::string::npos) << r->err;
  }
  EXPECT_FALSE(fs::exists(rig));
  // The same commands within a limit that holds them.
  ::setenv("KEYLIGHT_MEMORY_LIMIT", "1G", 1);
  const CliResult fits = render(scene());
  ::unsetenv("KEYLIGHT_MEMORY_LIMIT");
  EXPECT_EQ(fits.status, 0) << fits.err;
  EXPECT_TRUE(fs::exists(png));
}

// The planner reads a level of the volume no finer than twice its view: a 16^3 volume
// planned at a 16-pixel view is planned from itself, at an 8-pixel cap from a level of 8^3,
// and says so; the rig is written either way.
TEST_F(CliTest, PlanReadsALevelOfTheVolumeNoFinerThanItsView) {
  const fs::path rig = out / "rig.json";
  const std::vector<std::string> base = {"plan", scene().string(), "-o", rig.string(),  "--key-n",
                                         "2",    "--accessory-n",  "2",  "--view-size", "16"};
  const CliResult own = run(base);
  ASSERT_EQ(own.status, 0) << own.err;
  EXPECT_EQ(own.out.find("planner volume"), std::string::npos) << own.out;
  std::vector<std::string> capped = base;
  capped.insert(capped.end(), {"--plan-voxels", "8"});
  const CliResult level = run(capped);
  ASSERT_EQ(level.status, 0) << level.err;
  EXPECT_NE(level.out.find("planner volume: level of 8 x 8 x 8 voxels (the volume: 16 x 16 x 16)"), std::string::npos)
      << level.out;
  EXPECT_TRUE(fs::exists(rig));
}

}  // namespace
}  // namespace keylight
