#include <keylight/render/atomic_file.h>
#include <keylight/render/image_io.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

// PNG through libpng's simplified API and EXR through OpenEXR: the two formats the
// commands write. OpenImageIO would read and write both, but loading it maps its plugins'
// libraries (OpenVDB, GDAL, GDCM, ...), 0.12 GiB of resident memory and about 0.2 s in
// every process, more than a 512^3 uint8 volume's samples (docs/benchmarks.md).

namespace keylight {
namespace {

std::string lowerExtension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Owns a png_image and frees libpng's decoder state on every exit.
struct PngImage {
  png_image image{};
  PngImage() { image.version = PNG_IMAGE_VERSION; }
  ~PngImage() { png_image_free(&image); }
  PngImage(const PngImage&) = delete;
  PngImage& operator=(const PngImage&) = delete;
};

ImageData readPng(const std::filesystem::path& file) {
  PngImage png;
  if (!png_image_begin_read_from_file(&png.image, file.c_str()))
    throw std::runtime_error(file.string() + ": cannot read image: " + png.image.message);
  const bool colour = (png.image.format & PNG_FORMAT_FLAG_COLOR) != 0;
  const bool alpha = (png.image.format & PNG_FORMAT_FLAG_ALPHA) != 0;
  png.image.format = colour ? (alpha ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB) : (alpha ? PNG_FORMAT_GA : PNG_FORMAT_GRAY);
  ImageData img;
  img.width = static_cast<int>(png.image.width);
  img.height = static_cast<int>(png.image.height);
  img.channels = colour ? std::vector<std::string>{"R", "G", "B"} : std::vector<std::string>{"Y"};
  if (alpha) img.channels.push_back("A");
  std::vector<std::uint8_t> bytes(PNG_IMAGE_SIZE(png.image));
  if (!png_image_finish_read(&png.image, nullptr, bytes.data(), 0, nullptr))
    throw std::runtime_error(file.string() + ": cannot read image: " + png.image.message);
  img.pixels.resize(bytes.size());
  std::transform(bytes.begin(), bytes.end(), img.pixels.begin(), [](std::uint8_t v) { return v / 255.0f; });
  return img;
}

ImageData readExr(const std::filesystem::path& file) {
  try {
    Imf::InputFile in(file.c_str());
    const Imath::Box2i window = in.header().dataWindow();
    ImageData img;
    img.width = window.max.x - window.min.x + 1;
    img.height = window.max.y - window.min.y + 1;
    for (auto c = in.header().channels().begin(); c != in.header().channels().end(); ++c)
      img.channels.emplace_back(c.name());
    const std::size_t nc = img.channels.size();
    img.pixels.resize(static_cast<std::size_t>(img.width) * img.height * nc);
    // OpenEXR addresses the frame buffer by absolute pixel coordinates: shift the base so
    // that the data window's corner lands on pixels[0].
    const std::ptrdiff_t x_stride = static_cast<std::ptrdiff_t>(sizeof(float) * nc);
    const std::ptrdiff_t y_stride = x_stride * img.width;
    Imf::FrameBuffer frame;
    for (std::size_t k = 0; k < nc; ++k) {
      char* base = reinterpret_cast<char*>(img.pixels.data() + k) - window.min.x * x_stride - window.min.y * y_stride;
      frame.insert(img.channels[k], Imf::Slice(Imf::FLOAT, base, x_stride, y_stride));
    }
    in.setFrameBuffer(frame);
    in.readPixels(window.min.y, window.max.y);
    return img;
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ": cannot read image: " + e.what());
  }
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
    for (int k = 0; k < 3; ++k) out[3 * i + k] = static_cast<std::uint8_t>(std::lround(255.0f * linearToSrgb(c[k])));
  }
  return out;
}

void writeImage8(const std::filesystem::path& file, int width, int height, int channels,
                 const std::vector<std::uint8_t>& pixels) {
  if (channels != 3 && channels != 4) throw std::invalid_argument("writeImage8: channels must be 3 or 4");
  if (width <= 0 || height <= 0 || pixels.size() != static_cast<std::size_t>(width) * height * channels)
    throw std::invalid_argument("writeImage8: pixel count does not match the size");
  if (lowerExtension(file) != ".png") throw std::runtime_error(file.string() + ": cannot write: not a .png file");
  writeFileAtomically(file, [&](const std::filesystem::path& temporary) {
    PngImage png;
    png.image.width = static_cast<png_uint_32>(width);
    png.image.height = static_cast<png_uint_32>(height);
    // 8-bit RGB(A) without PNG_IMAGE_FLAG_COLORSPACE_NOT_sRGB: libpng marks the file sRGB.
    png.image.format = channels == 4 ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&png.image, temporary.c_str(), 0, pixels.data(), 0, nullptr))
      throw std::runtime_error(file.string() + ": cannot write: " + png.image.message);
  });
}

void writePng(const std::filesystem::path& file, const RenderResult& image, const glm::dvec3& background) {
  writeImage8(file, image.width, image.height, 3, toSrgb8(image, background));
}

void writeExr(const std::filesystem::path& file, const RenderResult& image) {
  const std::vector<std::string> names = {"R",     "G",   "B",   "A",   "Z",      "illuminance",
                                          "ratio", "N.X", "N.Y", "N.Z", "opacity"};
  const std::size_t nc = names.size();
  std::vector<float> data(image.rgba.size() * nc);
  for (std::size_t i = 0; i < image.rgba.size(); ++i) {
    const glm::vec4 c = image.rgba[i];
    const glm::vec3 n = image.normal[i];
    const float values[] = {
        c.r, c.g, c.b, c.a, image.depth[i], image.illuminance[i], image.ratio[i], n.x, n.y, n.z, image.opacity[i]};
    std::copy(std::begin(values), std::end(values), &data[i * nc]);
  }
  writeFileAtomically(file, [&](const std::filesystem::path& temporary) {
    try {
      Imf::Header header(image.width, image.height);
      header.compression() = Imf::ZIP_COMPRESSION;
      const std::ptrdiff_t x_stride = static_cast<std::ptrdiff_t>(sizeof(float) * nc);
      Imf::FrameBuffer frame;
      for (std::size_t k = 0; k < nc; ++k) {
        header.channels().insert(names[k], Imf::Channel(Imf::FLOAT));
        frame.insert(names[k], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(data.data() + k), x_stride,
                                          x_stride * image.width));
      }
      Imf::OutputFile out(temporary.c_str(), header);
      out.setFrameBuffer(frame);
      out.writePixels(image.height);
    } catch (const std::exception& e) {
      throw std::runtime_error(file.string() + ": cannot write: " + e.what());
    }
  });
}

ImageData readImage(const std::filesystem::path& file) {
  const std::string ext = lowerExtension(file);
  if (ext == ".png") return readPng(file);
  if (ext == ".exr") return readExr(file);
  throw std::runtime_error(file.string() + ": cannot read image: not a .png or .exr file");
}

}  // namespace keylight
