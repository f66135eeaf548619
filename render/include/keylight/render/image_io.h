#pragma once
// Image files: PNG (sRGB, 8-bit, through libpng) and EXR (linear float with the
// renderer's extra channels, through OpenEXR). Every writer goes through
// writeFileAtomically.

#include <keylight/render/ray_caster.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace keylight {

// sRGB transfer curve (IEC 61966-2-1) of a linear value in [0, 1].
float linearToSrgb(float linear);
float srgbToLinear(float encoded);

// 8-bit sRGB RGB pixels of the rendering composited over the background.
std::vector<std::uint8_t> toSrgb8(const RenderResult& image, const glm::dvec3& background);

// Writes 8-bit sRGB RGB (channels = 3) or RGBA (4) pixels, row 0 at the top, as PNG; any
// other extension is an error.
void writeImage8(const std::filesystem::path& file, int width, int height, int channels,
                 const std::vector<std::uint8_t>& pixels);

void writePng(const std::filesystem::path& file, const RenderResult& image, const glm::dvec3& background);

// EXR channels (all float, linear): R G B A (premultiplied, no background), Z (eye-space
// depth, +inf where empty), illuminance, ratio (visibility-weighted Ill_after and
// ratio_after), N.X N.Y N.Z (normal of the dominant sample, world), opacity.
void writeExr(const std::filesystem::path& file, const RenderResult& image);

// A decoded image for tests and tools: float pixels (8-bit values / 255), channel names
// (PNG: R G B [A] or Y [A]; EXR: the file's channels in its stored, alphabetical order).
struct ImageData {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<float> pixels;  // interleaved
};
// Reads a .png or .exr file; anything else is an error.
ImageData readImage(const std::filesystem::path& file);

}  // namespace keylight
