// The PNG and EXR files Keylight writes (libpng, OpenEXR), read back by Keylight's reader
// and by OpenImageIO, an independent decoder: every pixel and channel must agree with what
// was written.

#include <keylight/render/image_io.h>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace keylight {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("keylight_image_io_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

ImageData readWithOiio(const fs::path& file) {
  // Keylight's RGBA PNGs hold unassociated alpha, as PNG defines; OpenImageIO would
  // premultiply on reading unless told.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(file.string(), &config);
  if (!in) throw std::runtime_error("OpenImageIO cannot open " + file.string() + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  ImageData img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.channelnames;
  img.pixels.resize(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw std::runtime_error("OpenImageIO cannot read " + file.string() + ": " + in->geterror());
  return img;
}

// The value of channel `name` at pixel i, whatever order the reader gives the channels in.
float channel(const ImageData& img, const std::string& name, std::size_t i) {
  for (std::size_t k = 0; k < img.channels.size(); ++k)
    if (img.channels[k] == name) return img.pixels[i * img.channels.size() + k];
  throw std::runtime_error("no channel " + name);
}

std::vector<std::uint8_t> pattern(int w, int h, int channels) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * channels);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>((i * 37 + i / 7) % 256);
  return px;
}

TEST(ImageIo, PngRoundTripsThroughBothReaders) {
  TempDir dir;
  for (int channels : {3, 4}) {
    const int w = 37, h = 21;
    const std::vector<std::uint8_t> px = pattern(w, h, channels);
    const fs::path file = dir.path / (channels == 3 ? "rgb.png" : "rgba.png");
    writeImage8(file, w, h, channels, px);
    for (const ImageData& img : {readImage(file), readWithOiio(file)}) {
      ASSERT_EQ(img.width, w);
      ASSERT_EQ(img.height, h);
      ASSERT_EQ(static_cast<int>(img.channels.size()), channels);
      ASSERT_EQ(img.pixels.size(), px.size());
      for (std::size_t i = 0; i < px.size(); ++i)
        ASSERT_EQ(std::lround(img.pixels[i] * 255.0f), px[i]) << "sample " << i << " of " << file;
    }
  }
}

TEST(ImageIo, ExrKeepsEveryChannelForBothReaders) {
  TempDir dir;
  RenderResult r;
  r.width = 5;
  r.height = 3;
  const std::size_t n = 15;
  for (std::size_t i = 0; i < n; ++i) {
    const float f = static_cast<float>(i);
    r.rgba.push_back({0.01f * f, 0.5f + 0.01f * f, 1e-3f * f, 0.9f});
    r.depth.push_back(i == 4 ? std::numeric_limits<float>::infinity() : 2.0f + f);
    r.illuminance.push_back(0.3f * f);
    r.ratio.push_back(1.0f / (1.0f + f));
    r.normal.push_back({1.0f, -0.5f * f, 0.25f});
    r.opacity.push_back(0.05f * f);
  }
  const fs::path file = dir.path / "x.exr";
  writeExr(file, r);
  for (const ImageData& img : {readImage(file), readWithOiio(file)}) {
    ASSERT_EQ(img.width, 5);
    ASSERT_EQ(img.height, 3);
    ASSERT_EQ(img.channels.size(), 11u);
    for (std::size_t i = 0; i < n; ++i) {
      const std::map<std::string, float> expected = {
          {"R", r.rgba[i].r},     {"G", r.rgba[i].g},       {"B", r.rgba[i].b},
          {"A", r.rgba[i].a},     {"Z", r.depth[i]},        {"illuminance", r.illuminance[i]},
          {"ratio", r.ratio[i]},  {"N.X", r.normal[i].x},   {"N.Y", r.normal[i].y},
          {"N.Z", r.normal[i].z}, {"opacity", r.opacity[i]}};
      for (const auto& [name, value] : expected) EXPECT_EQ(channel(img, name, i), value) << name << " at " << i;
    }
  }
}

TEST(ImageIo, OtherFormatsAreRefusedWithTheFileName) {
  TempDir dir;
  const fs::path jpg = dir.path / "x.jpg";
  try {
    writeImage8(jpg, 2, 2, 3, std::vector<std::uint8_t>(12, 7));
    FAIL() << "a .jpg was written";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.jpg"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(jpg));
  EXPECT_THROW(readImage(dir.path / "missing.png"), std::runtime_error);
}

}  // namespace
}  // namespace keylight
