#pragma once
// Volume readers and writers: NRRD (raw, gzip; uint8, int8, uint16, int16, float;
// `spacings` or `space directions`; attached or detached data) and MetaImage
// (.mhd + .raw/.zraw, .mha). Errors are std::runtime_error with a one-line message
// "FILE: problem". Writers go through writeFileAtomically (no half-written output).

#include <keylight/render/volume.h>

#include <filesystem>
#include <string>
#include <vector>

namespace keylight {

// Dispatches on the extension: .nrrd/.nhdr -> NRRD, .mhd/.mha -> MetaImage.
Volume readVolume(const std::filesystem::path& file);
// The files a volume is read from: the header and, for a detached NRRD or a MetaImage
// with an ElementDataFile, its data file (from the header alone). Throws as readVolume does
// for a header it cannot parse.
std::vector<std::filesystem::path> volumeFiles(const std::filesystem::path& file);
Volume readNrrd(const std::filesystem::path& file);
Volume readMetaImage(const std::filesystem::path& file);

enum class NrrdEncoding { Raw, Gzip };
// Single-file NRRD with the data attached after the header.
void writeNrrd(const std::filesystem::path& file, const Volume& volume, ScalarType type, NrrdEncoding encoding);
// .mha writes one file; .mhd writes the header and a .raw (or .zraw if compressed) beside it.
void writeMetaImage(const std::filesystem::path& file, const Volume& volume, ScalarType type, bool compressed);

// Human-readable summary for `keylight info`: dimensions, type, spacing, extent, value
// range, and a histogram with `bins` bins (counts and percentages, one bar per line).
std::string describeVolume(const Volume& volume, const std::string& source_name, int bins = 16);

}  // namespace keylight
