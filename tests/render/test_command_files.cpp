// CommandFiles: an output may not be an input (through links), two outputs may not be one
// file, and a folder the command fills may not hold an input; volumeFiles finds a
// volume's data file from its header.

#include <keylight/render/command_files.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "test_data.h"

namespace keylight {
namespace {

namespace fs = std::filesystem;

std::string failureOf(const CommandFiles& files) {
  try {
    files.check();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(CommandFiles, SameFileSeesThroughLinksAndDots) {
  const fs::path dir = test::scratchDir("command-files-same");
  std::ofstream(dir / "a.json") << "{}";
  fs::create_symlink(dir / "a.json", dir / "soft.json");
  fs::create_hard_link(dir / "a.json", dir / "hard.json");
  fs::create_directories(dir / "sub");
  EXPECT_TRUE(sameFile(dir / "a.json", dir / "soft.json"));
  EXPECT_TRUE(sameFile(dir / "a.json", dir / "hard.json"));
  EXPECT_TRUE(sameFile(dir / "a.json", dir / "sub" / ".." / "a.json"));
  EXPECT_TRUE(sameFile(dir / "new.json", dir / "sub" / ".." / "new.json"));  // neither exists yet
  EXPECT_FALSE(sameFile(dir / "a.json", dir / "b.json"));
  fs::remove_all(dir);
}

TEST(CommandFiles, RefusesAnOutputThatIsAnInputAndNamesBoth) {
  const fs::path dir = test::scratchDir("command-files-input");
  std::ofstream(dir / "scene.json") << "{}";
  CommandFiles files;
  files.addInput(dir / "scene.json", "the scene");
  files.addOutput(dir / "rig.json", "-o");
  EXPECT_EQ(failureOf(files), "");
  files.addOutput(dir / "scene.json", "--landscape");
  const std::string message = failureOf(files);
  EXPECT_NE(message.find("--landscape"), std::string::npos) << message;
  EXPECT_NE(message.find("the scene"), std::string::npos) << message;
  fs::remove_all(dir);
}

TEST(CommandFiles, RefusesTwoOutputsOnOneFile) {
  const fs::path dir = test::scratchDir("command-files-outputs");
  CommandFiles files;
  files.addOutput(dir / "k.json", "-o");
  files.addOutput(dir / "." / "k.json", "--slice's header");
  EXPECT_NE(failureOf(files).find("are the same file"), std::string::npos);
  fs::remove_all(dir);
}

TEST(CommandFiles, RefusesAnInputInsideAnOutputFolder) {
  const fs::path dir = test::scratchDir("command-files-folder");
  fs::create_directories(dir / "out" / "cache");
  std::ofstream(dir / "out" / "cache" / "scene.json") << "{}";
  std::ofstream(dir / "out-of-cache.json") << "{}";
  CommandFiles files;
  files.addInput(dir / "out-of-cache.json", "the camera path");  // a name that only starts alike
  files.addOutputFolder(dir / "out" / "cache", "OUT/cache");
  EXPECT_EQ(failureOf(files), "");
  files.addInput(dir / "out" / "cache" / "scene.json", "the scene");
  EXPECT_NE(failureOf(files).find("OUT/cache"), std::string::npos);
  fs::remove_all(dir);
}

TEST(VolumeFiles, NameTheDataFileOfDetachedHeaders) {
  const fs::path dir = test::scratchDir("volume-files");
  std::ofstream(dir / "a.nhdr") << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
                                   "data file: a-data.raw\n";
  std::ofstream(dir / "b.mhd") << "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
                                  "ElementDataFile = b.raw\n";
  std::ofstream(dir / "c.mha") << "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
                                  "ElementDataFile = LOCAL\n"
                               << std::string(8, '\0');
  EXPECT_EQ(volumeFiles(dir / "a.nhdr"), (std::vector<fs::path>{dir / "a.nhdr", dir / "a-data.raw"}));
  EXPECT_EQ(volumeFiles(dir / "b.mhd"), (std::vector<fs::path>{dir / "b.mhd", dir / "b.raw"}));
  EXPECT_EQ(volumeFiles(dir / "c.mha"), (std::vector<fs::path>{dir / "c.mha"}));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace keylight
