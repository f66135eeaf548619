#include <keylight/render/volume_io.h>

#include <test_data.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace keylight {
namespace {
namespace fs = std::filesystem;

void writeText(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << file;
}

std::string readText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::size_t fileCount(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

std::string lowerCase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// The reader must fail with a one-line message naming the file and the problem.
void expectReadError(const fs::path& file, const std::string& word) {
  SCOPED_TRACE(file.string() + " / " + word);
  try {
    readVolume(file);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
    EXPECT_NE(lowerCase(message).find(lowerCase(word)), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

// Every sample as float.
std::vector<float> valuesOf(const Volume& volume) {
  std::vector<float> out(volume.voxelCount());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = volume.valueAt(i);
  return out;
}

// A volume of `type` holding `values` (each exactly representable in the type).
Volume volumeOf(glm::ivec3 dims, ScalarType type, const std::vector<float>& values,
                glm::dvec3 spacing = glm::dvec3(1.0), glm::dvec3 origin = glm::dvec3(0.0)) {
  Volume volume = allocateVolume(dims, type, spacing, origin);
  dispatchScalarType(type, [&](auto tag) {
    using T = decltype(tag);
    const std::span<T> out = volume.writableSamples<T>();
    for (std::size_t i = 0; i < values.size(); ++i) out[i] = static_cast<T>(values[i]);
  });
  updateValueRange(volume);
  return volume;
}

std::size_t countValue(const Volume& volume, float value) {
  const std::vector<float> all = valuesOf(volume);
  return static_cast<std::size_t>(std::count(all.begin(), all.end(), value));
}

Volume makeVolume(ScalarType type, glm::dvec3 origin) {
  std::vector<float> v(5 * 4 * 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    v[i] = type == ScalarType::Float32 ? float(i) * 0.1f - 2.0f : float(i % 100);
  // Extremes of each type, where the conversions would overflow or lose the sign.
  switch (type) {
    case ScalarType::UInt8:
      v[0] = 0;
      v[1] = 255;
      v[2] = 128;
      break;
    case ScalarType::Int8:
      v[0] = -128;
      v[1] = 127;
      v[2] = -1;
      break;
    case ScalarType::UInt16:
      v[0] = 0;
      v[1] = 65535;
      v[2] = 32768;
      break;
    case ScalarType::Int16:
      v[0] = -32768;
      v[1] = 32767;
      v[2] = -1;
      break;
    case ScalarType::Float32:
      v[0] = std::numeric_limits<float>::lowest();
      v[1] = std::numeric_limits<float>::max();
      v[2] = std::numeric_limits<float>::denorm_min();
      v[3] = -0.0f;
      break;
  }
  return volumeOf({5, 4, 3}, type, v, {1.0, 1.5, 2.5}, origin);
}

const ScalarType kTypes[] = {ScalarType::UInt8, ScalarType::Int8, ScalarType::UInt16, ScalarType::Int16,
                             ScalarType::Float32};

void roundTrip(const std::string& name, const std::function<void(const fs::path&, const Volume&, ScalarType)>& write) {
  const fs::path dir = test::scratchDir("volume-io-" + name);
  int index = 0;
  for (const ScalarType type : kTypes) {
    SCOPED_TRACE(scalarTypeName(type));
    // Every other type gets an origin, so both NRRD spacing forms are covered.
    const glm::dvec3 origin = index++ % 2 ? glm::dvec3(-12.3, 0.1, 7.0) : glm::dvec3(0.0);
    const Volume in = makeVolume(type, origin);
    const fs::path file = dir / (scalarTypeName(type) + "-" + name);
    write(file, in, type);
    const Volume out = readVolume(file);
    EXPECT_EQ(out.dims, in.dims);
    EXPECT_EQ(out.spacing, in.spacing);
    EXPECT_EQ(out.origin, in.origin);
    EXPECT_EQ(out.source_type, type);
    ASSERT_EQ(out.samples.size(), in.samples.size());
    EXPECT_EQ(0, std::memcmp(out.samples.data(), in.samples.data(), in.samples.size()));
    EXPECT_EQ(out.min_value, in.min_value);
    EXPECT_EQ(out.max_value, in.max_value);
  }
  fs::remove_all(dir);
}

TEST(VolumeIoRoundTrip, NrrdRaw) {
  roundTrip("raw.nrrd", [](auto& f, auto& v, auto t) { writeNrrd(f, v, t, NrrdEncoding::Raw); });
}
TEST(VolumeIoRoundTrip, NrrdGzip) {
  roundTrip("gzip.nrrd", [](auto& f, auto& v, auto t) { writeNrrd(f, v, t, NrrdEncoding::Gzip); });
}
TEST(VolumeIoRoundTrip, Mha) {
  roundTrip("plain.mha", [](auto& f, auto& v, auto t) { writeMetaImage(f, v, t, false); });
}
TEST(VolumeIoRoundTrip, MhaCompressed) {
  roundTrip("zlib.mha", [](auto& f, auto& v, auto t) { writeMetaImage(f, v, t, true); });
}
TEST(VolumeIoRoundTrip, MhdRaw) {
  roundTrip("plain.mhd", [](auto& f, auto& v, auto t) {
    writeMetaImage(f, v, t, false);
    EXPECT_TRUE(fs::exists(fs::path(f).replace_extension(".raw")));
  });
}
TEST(VolumeIoRoundTrip, MhdZraw) {
  roundTrip("zlib.mhd", [](auto& f, auto& v, auto t) {
    writeMetaImage(f, v, t, true);
    EXPECT_TRUE(fs::exists(fs::path(f).replace_extension(".zraw")));
  });
}

TEST(VolumeIoRoundTrip, IntegerTypesRound) {
  const fs::path dir = test::scratchDir("volume-io-round");
  std::vector<float> values(60, 7.0f);
  values[0] = 2.4f;
  values[1] = 2.6f;
  values[2] = 254.9f;
  writeNrrd(dir / "r.nrrd", volumeOf({5, 4, 3}, ScalarType::Float32, values), ScalarType::UInt8, NrrdEncoding::Raw);
  const Volume out = readVolume(dir / "r.nrrd");
  EXPECT_EQ(out.valueAt(0), 2.0f);
  EXPECT_EQ(out.valueAt(1), 3.0f);
  EXPECT_EQ(out.valueAt(2), 255.0f);
  fs::remove_all(dir);
}

// The payload of a gzip NRRD is a gzip stream: handy for hand-made files.
std::string gzipOf(const Volume& volume, ScalarType type, const fs::path& dir) {
  writeNrrd(dir / "tmp.nrrd", volume, type, NrrdEncoding::Gzip);
  const std::string bytes = readText(dir / "tmp.nrrd");
  fs::remove(dir / "tmp.nrrd");
  return bytes.substr(bytes.find("\n\n") + 2);
}

TEST(VolumeIoNrrd, BigEndian) {
  const fs::path dir = test::scratchDir("volume-io-big");
  // int16 -2, 1000, -32768, 258 big endian; then float 1.5, -0.25 big endian.
  const std::string shorts("\xff\xfe\x03\xe8\x80\x00\x01\x02", 8);
  writeText(dir / "s.nrrd",
            "NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 1\nendian: big\n"
            "encoding: raw\n\n" +
                shorts);
  const Volume s = readVolume(dir / "s.nrrd");
  EXPECT_EQ(valuesOf(s), (std::vector<float>{-2, 1000, -32768, 258}));
  EXPECT_EQ(s.min_value, -32768.0f);
  EXPECT_EQ(s.max_value, 1000.0f);
  const std::string floats("\x3f\xc0\x00\x00\xbe\x80\x00\x00", 8);
  writeText(dir / "f.nrrd",
            "NRRD0005\ntype: float\ndimension: 3\nsizes: 1 2 1\nendian: big\n"
            "encoding: raw\n\n" +
                floats);
  EXPECT_EQ(valuesOf(readVolume(dir / "f.nrrd")), (std::vector<float>{1.5f, -0.25f}));
  fs::remove_all(dir);
}

TEST(VolumeIoNrrd, SpaceDirectionsAndOrigin) {
  const fs::path dir = test::scratchDir("volume-io-dirs");
  writeText(dir / "d.nrrd",
            "NRRD0004\r\n# comment\r\ntype: uint8\r\ndimension: 3\r\nspace: left-posterior-superior\r\n"
            "sizes: 2 1 1\r\nspace directions: (0, 1.5, 0) (0.6,0.8,0) (0,0,-3)\r\n"
            "space origin: (1,-2,3.25)\r\nencoding: raw\r\n\r\n\x07\x09");
  const Volume v = readVolume(dir / "d.nrrd");
  // Lengths only; the rotation is dropped.
  EXPECT_EQ(v.spacing.x, 1.5);
  EXPECT_DOUBLE_EQ(v.spacing.y, 1.0);
  EXPECT_EQ(v.spacing.z, 3.0);
  EXPECT_EQ(v.origin, glm::dvec3(1, -2, 3.25));
  EXPECT_EQ(valuesOf(v), (std::vector<float>{7, 9}));
  fs::remove_all(dir);
}

TEST(VolumeIoNrrd, DetachedHeaders) {
  const fs::path dir = test::scratchDir("volume-io-nhdr");
  fs::create_directories(dir / "sub");
  // Raw data after 5 bytes of junk, in a subfolder, named relative to the header.
  writeText(dir / "sub" / "v.raw", std::string("JUNK!") + std::string("\x01\x00\x02\x00", 4));
  writeText(dir / "raw.nhdr",
            "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 1 1 2\nspacings: 1 1 2\n"
            "endian: little\nencoding: raw\nbyte skip: 5\ndata file: sub/v.raw\n");
  Volume v = readVolume(dir / "raw.nhdr");
  EXPECT_EQ(valuesOf(v), (std::vector<float>{1, 2}));
  EXPECT_EQ(v.spacing, glm::dvec3(1, 1, 2));

  // gzip data, Teem's "datafile" spelling, two lines skipped before the stream.
  const Volume in = makeVolume(ScalarType::Int16, glm::dvec3(0.0));
  writeText(dir / "v.gz", "line one\nline two\n" + gzipOf(in, ScalarType::Int16, dir));
  writeText(dir / "gz.nhdr",
            "NRRD0004\ntype: int16\ndimension: 3\nsizes: 5 4 3\nendian: little\n"
            "encoding: gz\nline skip: 2\ndatafile: v.gz\n");
  EXPECT_EQ(valuesOf(readVolume(dir / "gz.nhdr")), valuesOf(in));

  writeText(dir / "list.nhdr",
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n"
            "data file: LIST\nv.raw\n");
  expectReadError(dir / "list.nhdr", "LIST");
  writeText(dir / "pattern.nhdr",
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 2\nencoding: raw\n"
            "data file: slice%03d.raw 1 2 1\n");
  expectReadError(dir / "pattern.nhdr", "pattern");
  writeText(dir / "gone.nhdr",
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n"
            "data file: gone.raw\n");
  expectReadError(dir / "gone.nhdr", "data file");
  fs::remove_all(dir);
}

TEST(VolumeIoNrrd, SpellingsChannelAxisAndText) {
  const fs::path dir = test::scratchDir("volume-io-spell");
  writeText(dir / "a.nrrd",
            "NRRD0004\n# a comment\ntype: unsigned short int\ndimension: 4\n"
            "sizes: 1 2 1 2\nspacings: nan 0.5 1 2\nkinds: scalar domain domain domain\n"
            "note:=anything: goes\nencoding: ascii\n\n1 2\n65535\n0\n");
  const Volume v = readVolume(dir / "a.nrrd");
  EXPECT_EQ(v.dims, glm::ivec3(2, 1, 2));
  EXPECT_EQ(v.spacing, glm::dvec3(0.5, 1, 2));
  EXPECT_EQ(v.source_type, ScalarType::UInt16);
  EXPECT_EQ(valuesOf(v), (std::vector<float>{1, 2, 65535, 0}));

  for (const char* type : {"uchar", "unsigned char", "uint8_t", "signed char", "int8_t", "ushort", "uint16_t",
                           "short int", "signed short", "int16_t", "float"}) {
    writeText(dir / "t.nrrd", std::string("NRRD0004\ntype: ") + type +
                                  "\ndimension: 3\nsizes: 1 1 1\nendian: little\nencoding: text\n\n1\n");
    EXPECT_EQ(valuesOf(readVolume(dir / "t.nrrd")), std::vector<float>{1}) << type;
  }
  writeText(dir / "c.nrrd", "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 3 1 1 1\nencoding: raw\n\nabc");
  expectReadError(dir / "c.nrrd", "scalar");
  fs::remove_all(dir);
}

TEST(VolumeIoMetaImage, HandWrittenHeaders) {
  const fs::path dir = test::scratchDir("volume-io-meta");
  // Big endian, ElementSize fallback, Origin, no spaces around '='.
  writeText(dir / "b.mha",
            "ObjectType=Image\nNDims = 3\nDimSize=2 1 1\nElementSize = 0.5 0.5 4\n"
            "Origin = 1 2 3\nElementByteOrderMSB = True\nElementType = MET_SHORT\n"
            "ElementNumberOfChannels = 1\nElementDataFile = LOCAL\n" +
                std::string("\x80\x00\x01\x00", 4));
  const Volume b = readVolume(dir / "b.mha");
  EXPECT_EQ(valuesOf(b), (std::vector<float>{-32768, 256}));
  EXPECT_EQ(b.spacing, glm::dvec3(0.5, 0.5, 4));
  EXPECT_EQ(b.origin, glm::dvec3(1, 2, 3));

  // CompressedData holding a gzip (not zlib) stream, in a data file with a space in its name.
  const Volume in = makeVolume(ScalarType::UInt8, glm::dvec3(0.0));
  writeText(dir / "my data.zraw", gzipOf(in, ScalarType::UInt8, dir));
  writeText(dir / "g.mhd",
            "ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\n"
            "CompressedData = True\nElementDataFile = my data.zraw\n");
  EXPECT_EQ(valuesOf(readVolume(dir / "g.mhd")), valuesOf(in));

  // HeaderSize -1: the samples are the last bytes of the data file.
  writeText(dir / "tail.raw", "some header\x05\x06");
  writeText(dir / "t.mhd",
            "NDims = 3\nDimSize = 1 2 1\nElementType = MET_CHAR\nHeaderSize = -1\n"
            "ElementDataFile = tail.raw\n");
  EXPECT_EQ(valuesOf(readVolume(dir / "t.mhd")), (std::vector<float>{5, 6}));

  // Text samples, CRLF line ends.
  writeText(dir / "text.mha",
            "NDims = 3\r\nDimSize = 3 1 1\r\nElementType = MET_FLOAT\r\nBinaryData = False\r\n"
            "ElementDataFile = LOCAL\r\n0.5 -2\r\n1e3\r\n");
  EXPECT_EQ(valuesOf(readVolume(dir / "text.mha")), (std::vector<float>{0.5f, -2.0f, 1000.0f}));

  const std::string base = "ObjectType = Image\nNDims = 3\nDimSize = 1 1 1\n";
  writeText(dir / "ch.mha",
            base + "ElementType = MET_UCHAR\nElementNumberOfChannels = 3\nElementDataFile = LOCAL\nabc");
  expectReadError(dir / "ch.mha", "ElementNumberOfChannels");
  writeText(dir / "list.mhd", base + "ElementType = MET_UCHAR\nElementDataFile = LIST\na.raw\n");
  expectReadError(dir / "list.mhd", "LIST");
  writeText(dir / "pat.mhd", base + "ElementType = MET_UCHAR\nElementDataFile = s%03d.raw 1 1 1\n");
  expectReadError(dir / "pat.mhd", "pattern");
  writeText(dir / "noend.mha", base + "ElementType = MET_UCHAR\n");
  expectReadError(dir / "noend.mha", "ElementDataFile");
  writeText(dir / "notype.mha", base + "ElementDataFile = LOCAL\nx");
  expectReadError(dir / "notype.mha", "missing required field 'ElementType'");
  writeText(dir / "dbl.mha", base + "ElementType = MET_DOUBLE\nElementDataFile = LOCAL\n12345678");
  expectReadError(dir / "dbl.mha", "ElementType");
  writeText(dir / "empty.mha",
            "ObjectType = Image\nNDims = 3\nDimSize = 4 0 4\nElementType = MET_UCHAR\n"
            "ElementDataFile = LOCAL\n");
  expectReadError(dir / "empty.mha", "zero");
  writeText(dir / "inf.mha",
            base + "ElementType = MET_FLOAT\nElementDataFile = LOCAL\n" + std::string("\x00\x00\x80\x7f", 4));
  expectReadError(dir / "inf.mha", "non-finite");
  writeText(dir / "mesh.mha", "ObjectType = Mesh\nNDims = 3\nElementDataFile = LOCAL\n");
  expectReadError(dir / "mesh.mha", "Image");

  // A .mhd whose data file went missing or was cut short.
  writeMetaImage(dir / "cut.mhd", in, ScalarType::UInt8, false);
  writeText(dir / "cut.raw", readText(dir / "cut.raw").substr(1));
  expectReadError(dir / "cut.mhd", "truncated");
  fs::remove(dir / "cut.raw");
  expectReadError(dir / "cut.mhd", "data file");
  fs::remove_all(dir);
}

const std::string kHeader = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  return text.replace(text.find(from), from.size(), to);
}

TEST(VolumeIoErrors, BadNrrdFilesAreRefused) {
  const fs::path dir = test::scratchDir("volume-io-bad");
  const std::string eight(8, '\x01');
  const std::map<std::string, std::pair<std::string, std::string>> cases = {
      {"truncated.nrrd", {kHeader + eight.substr(1), "truncated"}},
      {"too-small.nrrd", {replaced(kHeader, "2 2 2", "2 2 1") + eight, "sizes do not match"}},
      {"too-large.nrrd", {replaced(kHeader, "2 2 2", "2 2 3") + eight, "sizes do not match"}},
      {"double.nrrd", {replaced(kHeader, "uint8", "double") + eight, "type 'double'"}},
      {"banana.nrrd", {replaced(kHeader, "uint8", "banana") + eight, "type"}},
      {"bzip2.nrrd", {replaced(kHeader, "raw", "bzip2") + eight, "encoding 'bzip2'"}},
      {"hex.nrrd", {replaced(kHeader, "raw", "hex") + eight, "encoding"}},
      {"zip.nrrd", {replaced(kHeader, "raw", "zip") + eight, "unknown encoding"}},
      {"zero.nrrd", {replaced(kHeader, "2 2 2", "2 0 2") + eight, "zero"}},
      {"negative.nrrd", {replaced(kHeader, "2 2 2", "2 -2 2") + eight, "negative"}},
      {"dimension2.nrrd",
       {replaced(replaced(kHeader, "2 2 2", "4 2"), "dimension: 3", "dimension: 2") + eight, "dimension 2"}},
      {"few-sizes.nrrd", {replaced(kHeader, "2 2 2", "2 2") + eight, "sizes"}},
      {"no-sizes.nrrd", {replaced(kHeader, "sizes: 2 2 2\n", "") + eight, "missing required field 'sizes'"}},
      {"no-type.nrrd", {replaced(kHeader, "type: uint8\n", "") + eight, "missing required field 'type'"}},
      {"no-endian.nrrd", {replaced(kHeader, "uint8", "uint16") + eight + eight, "endian"}},
      {"zero-spacing.nrrd", {replaced(kHeader, "\n\n", "\nspacings: 1 0 1\n\n") + eight, "spacing"}},
      {"neg-spacing.nrrd", {replaced(kHeader, "\n\n", "\nspacings: 1 1 -2\n\n") + eight, "spacing"}},
      {"no-data.nrrd", {replaced(kHeader, "\n\n", "\n"), "no data"}},
      {"neg-skip.nrrd", {replaced(kHeader, "\n\n", "\nbyte skip: -1\n\n") + eight, "byte skip"}},
      {"empty.nrrd", {"", "not a NRRD"}},
      {"garbage.nrrd", {std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR garbage", 25), "not a NRRD"}},
      {"garbage.mha", {std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR garbage", 25), "not a MetaImage"}},
      {"nan.nrrd",
       {"NRRD0004\ntype: float\ndimension: 3\nsizes: 1 1 1\nendian: little\nencoding: raw\n\n" +
            std::string("\x00\x00\xc0\x7f", 4),
        "non-finite"}},
      {"text-range.nrrd", {replaced(kHeader, "raw", "ascii") + "1 2 3 4 5 6 7 256", "uint8"}},
      {"text-short.nrrd", {replaced(kHeader, "raw", "ascii") + "1 2 3 4 5 6 7", "truncated"}},
      {"volume.vtk", {kHeader + eight, "extension"}},
  };
  for (const auto& [name, content] : cases) {
    writeText(dir / name, content.first);
    expectReadError(dir / name, content.second);
  }
  expectReadError(dir / "missing.nrrd", "no such file");
  expectReadError(dir / "missing.mhd", "no such file");
  fs::create_directories(dir / "folder.nrrd");
  expectReadError(dir / "folder.nrrd", "folder");
  fs::remove_all(dir);
}

TEST(VolumeIoErrors, BadGzipStreamsAreRefused) {
  const fs::path dir = test::scratchDir("volume-io-badgz");
  const Volume in = makeVolume(ScalarType::UInt16, glm::dvec3(0.0));  // 5 x 4 x 3
  writeNrrd(dir / "good.nrrd", in, ScalarType::UInt16, NrrdEncoding::Gzip);
  const std::string good = readText(dir / "good.nrrd");
  writeText(dir / "cut.nrrd", good.substr(0, good.size() - 12));
  expectReadError(dir / "cut.nrrd", "truncated");
  writeText(dir / "larger.nrrd", replaced(good, "5 4 3", "5 4 4"));
  expectReadError(dir / "larger.nrrd", "sizes do not match");
  writeText(dir / "smaller.nrrd", replaced(good, "5 4 3", "5 4 2"));
  expectReadError(dir / "smaller.nrrd", "sizes do not match");
  std::string corrupt = good;
  corrupt[corrupt.find("\n\n") + 20] ^= 0x55;
  writeText(dir / "corrupt.nrrd", corrupt);
  expectReadError(dir / "corrupt.nrrd", "corrupt");

  writeMetaImage(dir / "z.mha", in, ScalarType::UInt16, true);
  const std::string mha = readText(dir / "z.mha");
  writeText(dir / "zcut.mha", mha.substr(0, mha.size() - 5));
  expectReadError(dir / "zcut.mha", "truncated");
  fs::remove_all(dir);
}

TEST(VolumeIoWriters, LeaveNoFileWhenTheyFail) {
  const fs::path dir = test::scratchDir("volume-io-fail");
  Volume volume = makeVolume(ScalarType::Float32, glm::dvec3(0.0));
  volume.writableSamples<float>()[7] = 255.6f;  // rounds to 256: out of range for uint8
  EXPECT_THROW(writeNrrd(dir / "a.nrrd", volume, ScalarType::UInt8, NrrdEncoding::Gzip), std::invalid_argument);
  EXPECT_THROW(writeMetaImage(dir / "a.mha", volume, ScalarType::UInt8, false), std::invalid_argument);
  EXPECT_THROW(writeMetaImage(dir / "a.mhd", volume, ScalarType::UInt8, true), std::invalid_argument);
  volume.writableSamples<float>()[7] = -129.0f;
  EXPECT_THROW(writeNrrd(dir / "a.nrrd", volume, ScalarType::Int8, NrrdEncoding::Raw), std::invalid_argument);
  volume.writableSamples<float>()[7] = std::nanf("");
  EXPECT_THROW(writeNrrd(dir / "a.nrrd", volume, ScalarType::Float32, NrrdEncoding::Raw), std::invalid_argument);
  EXPECT_EQ(fileCount(dir), 0u);

  // A failed write leaves an existing file as it was.
  volume.writableSamples<float>()[7] = 3.0f;
  writeNrrd(dir / "keep.nrrd", volume, ScalarType::Float32, NrrdEncoding::Raw);
  const std::string before = readText(dir / "keep.nrrd");
  volume.writableSamples<float>()[7] = 70000.0f;
  EXPECT_THROW(writeNrrd(dir / "keep.nrrd", volume, ScalarType::UInt16, NrrdEncoding::Raw), std::invalid_argument);
  EXPECT_EQ(readText(dir / "keep.nrrd"), before);
  EXPECT_EQ(fileCount(dir), 1u);

  volume = makeVolume(ScalarType::UInt8, glm::dvec3(0.0));
  const fs::path missing = dir / "no-such-folder";
  EXPECT_THROW(writeNrrd(missing / "a.nrrd", volume, ScalarType::UInt8, NrrdEncoding::Raw), std::runtime_error);
  EXPECT_THROW(writeMetaImage(missing / "a.mhd", volume, ScalarType::UInt8, false), std::runtime_error);
  EXPECT_FALSE(fs::exists(missing));
  if (::geteuid() != 0) {  // root writes anywhere, so only an ordinary user can test this
    fs::create_directories(dir / "locked");
    fs::permissions(dir / "locked", fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_THROW(writeMetaImage(dir / "locked" / "a.mhd", volume, ScalarType::UInt8, false), std::runtime_error);
    EXPECT_THROW(writeNrrd(dir / "locked" / "a.nrrd", volume, ScalarType::UInt8, NrrdEncoding::Gzip),
                 std::runtime_error);
    EXPECT_EQ(fileCount(dir / "locked"), 0u);
    fs::permissions(dir / "locked", fs::perms::owner_all);
  }
  EXPECT_THROW(writeMetaImage(dir / "a.nii", volume, ScalarType::UInt8, false), std::runtime_error);
  EXPECT_EQ(fileCount(dir), 1u);
  fs::remove_all(dir);
}

TEST(VolumeIoDescribe, ReportsRangeHistogramAndAir) {
  std::vector<float> values(16, 0.0f);
  values[12] = values[13] = 100;
  values[14] = values[15] = 200;
  const Volume volume = volumeOf({4, 2, 2}, ScalarType::UInt8, values, {1, 1, 2});
  const std::string text = describeVolume(volume, "toy.nrrd", 4);
  EXPECT_NE(text.find("toy.nrrd"), std::string::npos);
  EXPECT_NE(text.find("4 x 2 x 2"), std::string::npos);
  EXPECT_NE(text.find("uint8"), std::string::npos);
  EXPECT_NE(text.find("3 x 1 x 2"), std::string::npos);  // extent: (dims - 1) * spacing
  EXPECT_NE(text.find("0 to 200"), std::string::npos);
  EXPECT_NE(text.find("mean:     37.5"), std::string::npos);
  EXPECT_NE(text.find("75.0 % of voxels equal the minimum 0"), std::string::npos);
  // 4 bins over [0, 200]: 12 zeros, 0, 2 at 100, 2 at 200 (the last bin is closed).
  std::istringstream lines(text.substr(text.find("histogram")));
  std::string line;
  std::getline(lines, line);
  std::vector<std::string> bins;
  while (std::getline(lines, line)) bins.push_back(line);
  ASSERT_EQ(bins.size(), 4u);
  EXPECT_NE(bins[0].find("12  75.00 % " + std::string(40, '#')), std::string::npos) << bins[0];
  EXPECT_NE(bins[1].find(" 0   0.00 % "), std::string::npos) << bins[1];
  EXPECT_EQ(bins[1].find('#'), std::string::npos) << bins[1];
  EXPECT_NE(bins[2].find("2  12.50 % " + std::string(7, '#')), std::string::npos) << bins[2];
  EXPECT_NE(bins[3].find("2  12.50 % "), std::string::npos) << bins[3];
  EXPECT_THROW(describeVolume(volume, "toy", 0), std::invalid_argument);
}

TEST(VolumeIoRealData, ReadsEverySharedNrrd) {
  const fs::path dir = test::dataDir();
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no data folder " << dir;
  // From the data README: maxima, spacings and the share of zeros where it is stated.
  const std::map<std::string, float> maxima = {
      {"aneurism", 255}, {"cthead", 3272}, {"engine", 255}, {"chest_ct_lidc", 255}, {"neghip", 255}};
  const std::map<std::string, glm::dvec3> spacings = {
      {"cthead", {1, 1, 2}}, {"chest_ct_lidc", {1.40625, 1.40625, 2.5}}, {"mrbrain", {1, 1, 1.5}}};
  const std::map<std::string, double> zero_share = {
      {"aneurism", 0.990}, {"chest_ct_lidc", 0.836}, {"neghip", 0.577}, {"boston_teapot", 0.577}};
  const std::regex pattern(R"(^(.*)_(\d+)x(\d+)x(\d+)_(\w+)\.nrrd$)");
  int count = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    std::smatch match;
    if (entry.path().extension() != ".nrrd" || !std::regex_match(name, match, pattern)) continue;
    SCOPED_TRACE(name);
    ++count;
    const auto start = std::chrono::steady_clock::now();
    const Volume v = readVolume(entry.path());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << name << ": read in " << seconds << " s\n";
    EXPECT_EQ(v.dims, glm::ivec3(std::stoi(match[2]), std::stoi(match[3]), std::stoi(match[4])));
    EXPECT_EQ(scalarTypeName(v.source_type), match[5].str());
    EXPECT_EQ(v.samples.size(), v.sampleBytes());
    const std::string key = match[1];
    if (maxima.count(key)) {
      EXPECT_EQ(v.max_value, maxima.at(key));
    }
    if (spacings.count(key)) {
      EXPECT_EQ(v.spacing, spacings.at(key));
    }
    if (key == "cthead") {
      EXPECT_EQ(v.min_value, 0.0f);
      // The README says 2,493 voxels at 3272; Python's gzip + array module count 2,484.
      EXPECT_EQ(countValue(v, 3272.0f), 2484);
    }
    if (key == "mri_head_ch2") {
      EXPECT_LE(v.max_value, 254.0f);
    }
    if (zero_share.count(key)) {
      const double zeros = double(countValue(v, 0.0f)) / double(v.voxelCount());
      EXPECT_NEAR(zeros, zero_share.at(key), 0.0006);
    }
  }
  EXPECT_GT(count, 0) << "no *_XxYxZ_type.nrrd files in " << dir;
}

}  // namespace
}  // namespace keylight
