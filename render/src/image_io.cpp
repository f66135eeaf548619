#include <keylight/render/atomic_file.h>
#include <keylight/render/image_io.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace keylight {
namespace {

void writeWithOiio(const std::filesystem::path& file, const OIIO::ImageSpec& spec, const void* data) {
  writeFileAtomically(file, [&](const std::filesystem::path& temporary) {
    auto out = OIIO::ImageOutput::create(temporary.string());
    if (!out) throw std::runtime_error(file.string() + ": cannot write: unsupported image format");
    if (!out->open(temporary.string(), spec))
      throw std::runtime_error(file.string() + ": cannot write: " + out->geterror());
    if (!out->write_image(spec.format, data))
      throw std::runtime_error(file.string() + ": cannot write: " + out->geterror());
    if (!out->close()) throw std::runtime_error(file.string() + ": cannot write: " + out->geterror());
  });
}

}  // namespace

float linearToSrgb(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

float srgbToLinear(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

std::vector<std::uint8_t> toSrgb8(const RenderResult& image, const glm::dvec3& background) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(image.width) * image.height * 3);
  for (std::size_t i = 0; i < image.rgba.size(); ++i) {
    const glm::vec3 c = image.over(i, background);
    for (int k = 0; k < 3; ++k)
      out[3 * i + k] = static_cast<std::uint8_t>(std::lround(255.0f * linearToSrgb(c[k])));
  }
  return out;
}

void writeImage8(const std::filesystem::path& file, int width, int height, int channels,
                 const std::vector<std::uint8_t>& pixels) {
  if (pixels.size() != static_cast<std::size_t>(width) * height * channels)
    throw std::invalid_argument("writeImage8: pixel count does not match the size");
  OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:ColorSpace", "sRGB");
  writeWithOiio(file, spec, pixels.data());
}

void writePng(const std::filesystem::path& file, const RenderResult& image, const glm::dvec3& background) {
  writeImage8(file, image.width, image.height, 3, toSrgb8(image, background));
}

void writeExr(const std::filesystem::path& file, const RenderResult& image) {
  const std::vector<std::string> names = {"R", "G", "B", "A", "Z", "illuminance", "ratio",
                                          "N.X", "N.Y", "N.Z", "opacity"};
  const int nc = static_cast<int>(names.size());
  std::vector<float> data(image.rgba.size() * nc);
  for (std::size_t i = 0; i < image.rgba.size(); ++i) {
    float* p = &data[i * nc];
    const glm::vec4 c = image.rgba[i];
    const glm::vec3 n = image.normal[i];
    const float values[] = {c.r, c.g, c.b, c.a, image.depth[i], image.illuminance[i], image.ratio[i],
                            n.x, n.y, n.z, image.opacity[i]};
    std::copy(std::begin(values), std::end(values), p);
  }
  OIIO::ImageSpec spec(image.width, image.height, nc, OIIO::TypeDesc::FLOAT);
  spec.channelnames = names;
  spec.alpha_channel = 3;
  spec.z_channel = 4;
  spec.attribute("oiio:ColorSpace", "Linear");
  spec.attribute("compression", "zip");
  writeWithOiio(file, spec, data.data());
}

ImageData readImage(const std::filesystem::path& file) {
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) throw std::runtime_error(file.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  ImageData img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.channelnames;
  img.pixels.resize(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw std::runtime_error(file.string() + ": cannot read image: " + in->geterror());
  in->close();
  return img;
}

}  // namespace keylight
