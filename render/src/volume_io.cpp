#include <keylight/render/volume_io.h>

#include <keylight/render/atomic_file.h>
#include <keylight/render/memory_budget.h>

#include <libdeflate.h>
#include <zlib.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <vector>

namespace keylight {
namespace {
namespace fs = std::filesystem;
using std::string_view;
constexpr auto npos = std::string::npos;
constexpr bool kHostBigEndian = std::endian::native == std::endian::big;
constexpr std::size_t kZlibChunk = std::size_t{1} << 30;  // avail_in/out are 32-bit

[[noreturn]] void fail(const fs::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}

std::string fmt(const char* pattern, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* pattern, ...) {
  char buffer[256];
  va_list args;
  va_start(args, pattern);
  std::vsnprintf(buffer, sizeof(buffer), pattern, args);
  va_end(args);
  return buffer;
}

// Shortest text that parses back to the same double, so written headers round-trip.
std::string num(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

string_view trim(string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string lower(string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::vector<string_view> words(string_view s) {
  std::vector<string_view> out;
  for (std::size_t i = 0; i < s.size();) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    const std::size_t start = i;
    while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

// A header line as it may appear in an error message: binary junk must not reach a log.
std::string printable(string_view s) {
  std::string out(s.substr(0, 60));
  for (char& c : out) {
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  }
  return s.size() > 60 ? out + "..." : out;
}

template <typename T>
std::optional<T> parseNumber(string_view s) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  T value{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return value;
}

// One "KEY: problem" line per header field, so every reader reports the same way.
template <typename T>
std::vector<T> parseList(const fs::path& file, string_view field, string_view value, std::size_t count) {
  const auto parts = words(value);
  if (parts.size() != count) {
    fail(file, fmt("'%.*s' needs %zu values, found %zu", int(field.size()), field.data(), count, parts.size()));
  }
  std::vector<T> out;
  for (const auto part : parts) {
    const auto parsed = parseNumber<T>(part);
    if (!parsed) {
      fail(file, fmt("'%.*s' has a bad value '%s'", int(field.size()), field.data(), printable(part).c_str()));
    }
    out.push_back(*parsed);
  }
  return out;
}

glm::ivec3 parseSizes(const fs::path& file, string_view field, const std::vector<long long>& sizes) {
  for (const long long size : sizes) {
    if (size <= 0) fail(file, fmt("size %lld in '%.*s' is zero or negative", size, int(field.size()), field.data()));
    if (size > std::numeric_limits<int>::max()) fail(file, fmt("size %lld is too large", size));
  }
  return {int(sizes[0]), int(sizes[1]), int(sizes[2])};
}

double checkSpacing(const fs::path& file, double spacing) {
  if (!std::isfinite(spacing) || spacing <= 0.0) {
    fail(file, "spacing " + num(spacing) + " is not a positive number");
  }
  return spacing;
}

// A file's bytes, memory-mapped read-only: the samples of a raw volume are then used in
// place (no copy), and the page cache holds them once whatever the number of readers.
struct FileBytes {
  std::shared_ptr<const void> owner;  // keeps the mapping alive
  string_view bytes;
};

FileBytes readBytes(const fs::path& path, const fs::path& file, const std::string& label) {
  const std::string what = label.empty() ? std::string("cannot read file") : label;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(file, what + ": no such file");
  if (fs::is_directory(path, ec)) fail(file, what + ": it is a folder");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(file, what + ": " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int error = errno;
    ::close(fd);
    fail(file, what + ": " + std::strerror(error));
  }
  if (!S_ISREG(st.st_mode) || st.st_size == 0) {
    // A pipe or an empty file: read it the ordinary way.
    std::string contents;
    char chunk[1 << 16];
    for (;;) {
      const ssize_t got = ::read(fd, chunk, sizeof chunk);
      if (got < 0) {
        ::close(fd);
        fail(file, what + ": read error");
      }
      if (got == 0) break;
      contents.append(chunk, std::size_t(got));
    }
    ::close(fd);
    auto held = std::make_shared<const std::string>(std::move(contents));
    return {held, string_view(*held)};
  }
  const std::size_t size = std::size_t(st.st_size);
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  const int error = errno;
  ::close(fd);
  if (map == MAP_FAILED) fail(file, what + ": cannot map: " + std::strerror(error));
  // Read front to back once: let the kernel read ahead in large blocks.
  ::madvise(map, size, MADV_SEQUENTIAL);
  std::shared_ptr<const void> owner(map, [size](const void* p) { ::munmap(const_cast<void*>(p), size); });
  return {owner, string_view(static_cast<const char*>(map), size)};
}

// What a header says about the samples, common to NRRD and MetaImage.
struct Layout {
  glm::ivec3 dims{0};
  glm::dvec3 spacing{1.0};
  glm::dvec3 origin{0.0};
  ScalarType type = ScalarType::UInt8;
  bool big_endian = false;

  std::size_t voxels() const { return std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z); }
  std::size_t bytes() const { return voxels() * scalarTypeSize(type); }
};

void checkSize(const fs::path& file, const Layout& layout) {
  // Beyond this the allocation itself would be the error; say why instead.
  if (double(layout.dims.x) * layout.dims.y * layout.dims.z * double(scalarTypeSize(layout.type)) >
      double(std::size_t{1} << 40)) {
    fail(file, "sizes describe more than 1 TiB of data");
  }
}

std::optional<double> typeMin(ScalarType type) {
  switch (type) {
    case ScalarType::UInt8:
      return 0.0;
    case ScalarType::Int8:
      return -128.0;
    case ScalarType::UInt16:
      return 0.0;
    case ScalarType::Int16:
      return -32768.0;
    case ScalarType::Float32:
      break;
  }
  return std::nullopt;
}

std::optional<double> typeMax(ScalarType type) {
  switch (type) {
    case ScalarType::UInt8:
      return 255.0;
    case ScalarType::Int8:
      return 127.0;
    case ScalarType::UInt16:
      return 65535.0;
    case ScalarType::Int16:
      return 32767.0;
    case ScalarType::Float32:
      break;
  }
  return std::nullopt;
}

template <typename U>
U swapBytes(U value) {
  if constexpr (sizeof(U) == 2) return U((value >> 8) | (value << 8));
  if constexpr (sizeof(U) == 4) return __builtin_bswap32(value);
  return value;
}

// Refuses, before the allocation, samples that the memory limit cannot hold.
void checkSampleMemory(const fs::path& file, std::size_t bytes, const char* hint) {
  checkMemory(file.string(), MemoryEstimate().add("decoded samples", bytes), hint);
}

// Byte-swaps `count` samples of `size` bytes in place.
void swapInPlace(std::byte* data, std::size_t count, std::size_t size) {
  for (std::size_t i = 0; i < count; ++i) std::reverse(data + i * size, data + (i + 1) * size);
}

void finish(const fs::path& file, Volume& volume) {
  if (volume.source_type == ScalarType::Float32) {
    const float* v = volume.samplesAs<float>();
    if (!std::all_of(v, v + volume.voxelCount(), [](float x) { return std::isfinite(x); }))
      fail(file, "non-finite values (NaN or infinity) in the data");
  }
  updateValueRange(volume);
}

Volume makeVolume(const Layout& layout) {
  Volume volume;
  volume.dims = layout.dims;
  volume.spacing = layout.spacing;
  volume.origin = layout.origin;
  volume.source_type = layout.type;
  return volume;
}

// `bytes` holds exactly layout.bytes() bytes of samples in the file's byte order, kept
// alive by `owner`. Samples in the host's order and aligned for their type are used in
// place; others are copied (and swapped) into an allocation of their own.
Volume volumeFromBytes(const fs::path& file, const Layout& layout, const char* bytes,
                       const std::shared_ptr<const void>& owner) {
  Volume volume = makeVolume(layout);
  const std::size_t size = scalarTypeSize(layout.type), n = layout.bytes();
  const bool swap = size > 1 && layout.big_endian != kHostBigEndian;
  const bool aligned = reinterpret_cast<std::uintptr_t>(bytes) % size == 0;
  if (!swap && aligned) {
    volume.samples = SampleBuffer::view(owner, reinterpret_cast<const std::byte*>(bytes), n);
  } else {
    checkSampleMemory(file, n, "");
    volume.samples = SampleBuffer::allocate(n);
    std::byte* out = volume.samples.writableData();
    std::memcpy(out, bytes, n);
    if (swap) swapInPlace(out, layout.voxels(), size);
  }
  finish(file, volume);
  return volume;
}

Volume volumeFromText(const fs::path& file, const Layout& layout, string_view text) {
  Volume volume = makeVolume(layout);
  const std::size_t n = layout.voxels();
  // Parsed into doubles first and converted once the count is known to match, so that
  // the sizes of a short or broken file are never allocated.
  std::vector<double> values;
  const auto lo = typeMin(layout.type), hi = typeMax(layout.type);
  for (std::size_t i = 0; i < text.size();) {
    while (i < text.size() && (std::isspace(static_cast<unsigned char>(text[i])) || text[i] == ',')) ++i;
    const std::size_t start = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i])) && text[i] != ',') ++i;
    if (i == start) break;
    const string_view token = text.substr(start, i - start);
    const auto value = parseNumber<double>(token);
    if (!value) fail(file, "bad value '" + printable(token) + "' in the text data");
    if (lo && (*value != std::nearbyint(*value) || *value < *lo || *value > *hi)) {
      fail(file, "text value " + std::string(token) + " is not a valid " + scalarTypeName(layout.type));
    }
    if (values.size() == n) fail(file, fmt("sizes do not match the data: more than %zu values", n));
    values.push_back(*value);
  }
  if (values.size() < n) {
    fail(file, fmt("truncated data or sizes do not match: %zu values expected, found %zu", n, values.size()));
  }
  volume.samples = SampleBuffer::allocate(layout.bytes());
  dispatchScalarType(layout.type, [&](auto tag) {
    using T = decltype(tag);
    const std::span<T> out = volume.writableSamples<T>();
    for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<T>(values[i]);
  });
  finish(file, volume);
  return volume;
}

void checkRawSize(const fs::path& file, std::size_t present, std::size_t expected) {
  if (present < expected) {
    fail(file, fmt("truncated data or sizes do not match: %zu bytes expected, found %zu", expected, present));
  }
  if (present > expected) {
    fail(file, fmt("sizes do not match the data: %zu bytes expected, found %zu (%zu extra)", expected, present,
                   present - expected));
  }
}

// zlib's streaming inflate of a zlib or gzip stream (inflateInit2's +32 detects which)
// into `out` (expected + 1 bytes), which tells every way a stream can fail to hold exactly
// `expected` bytes apart: the diagnosis behind inflateExactly.
void zlibInflateExactly(const fs::path& file, string_view in, std::size_t expected, char* out_bytes) {
  z_stream s{};
  if (inflateInit2(&s, 15 + 32) != Z_OK) fail(file, "cannot start zlib");
  s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  s.next_out = reinterpret_cast<Bytef*>(out_bytes);
  std::size_t in_left = in.size(), out_left = expected + 1;
  int rc = Z_OK;
  while (rc == Z_OK) {
    if (s.avail_in == 0 && in_left > 0) {
      s.avail_in = uInt(std::min(in_left, kZlibChunk));
      in_left -= s.avail_in;
    }
    if (s.avail_out == 0) {
      if (out_left == 0) break;  // the spare byte is used: there is more data than sizes
      s.avail_out = uInt(std::min(out_left, kZlibChunk));
      out_left -= s.avail_out;
    }
    rc = inflate(&s, Z_NO_FLUSH);
  }
  const std::size_t produced = expected + 1 - out_left - s.avail_out;
  const std::string message = s.msg ? s.msg : "corrupt stream";
  inflateEnd(&s);
  if (rc == Z_DATA_ERROR || rc == Z_NEED_DICT || rc == Z_MEM_ERROR || rc == Z_STREAM_ERROR) {
    fail(file, "corrupt compressed data (" + message + ")");
  }
  if (produced > expected) {
    fail(file, fmt("sizes do not match the data: the compressed stream holds more than %zu bytes", expected));
  }
  if (rc != Z_STREAM_END) {
    fail(file, fmt("truncated compressed data: the stream ends after %zu of %zu bytes", produced, expected));
  }
  if (produced < expected) {
    fail(file,
         fmt("sizes do not match the data: the compressed stream holds %zu bytes, %zu expected", produced, expected));
  }
}

// Inflates a gzip member or a zlib stream that must decode to exactly `expected` bytes.
// libdeflate decodes a whole buffer several times faster than zlib's stream (measured in
// docs/benchmarks.md); when it reports anything but exactly `expected` bytes, zlib decodes
// again to say what is wrong. One spare output byte tells "more data than sizes" from
// "exact".
std::shared_ptr<std::byte[]> inflateExactly(const fs::path& file, string_view in, std::size_t expected) {
  // Deflate cannot compress better than about 1032:1, so larger sizes are a lie.
  if (expected / 1100 > in.size() + 64) {
    fail(file, fmt("sizes do not match the data: %zu compressed bytes cannot hold %zu bytes", in.size(), expected));
  }
  checkSampleMemory(file, expected, "a raw (uncompressed) volume file is mapped instead of decoded");
  std::shared_ptr<std::byte[]> out(new std::byte[expected + 1]);
  const bool gzip =
      in.size() >= 2 && static_cast<unsigned char>(in[0]) == 0x1f && static_cast<unsigned char>(in[1]) == 0x8b;
  libdeflate_decompressor* decompressor = libdeflate_alloc_decompressor();
  if (!decompressor) throw std::bad_alloc();
  std::size_t used_in = 0, produced = 0;
  const libdeflate_result result = gzip ? libdeflate_gzip_decompress_ex(decompressor, in.data(), in.size(), out.get(),
                                                                        expected + 1, &used_in, &produced)
                                        : libdeflate_zlib_decompress_ex(decompressor, in.data(), in.size(), out.get(),
                                                                        expected + 1, &used_in, &produced);
  libdeflate_free_decompressor(decompressor);
  if (result == LIBDEFLATE_SUCCESS && produced == expected) return out;
  zlibInflateExactly(file, in, expected, reinterpret_cast<char*>(out.get()));
  return out;
}

// gzip = true writes a gzip member (NRRD), false a zlib stream (MetaImage).
std::string deflateBytes(string_view in, bool gzip) {
  z_stream s{};
  if (deflateInit2(&s, Z_DEFAULT_COMPRESSION, Z_DEFLATED, gzip ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    throw std::runtime_error("zlib: cannot start compression");
  }
  std::string out;
  std::vector<char> chunk(std::size_t{1} << 20);
  std::size_t offset = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (s.avail_in == 0 && offset < in.size()) {
      s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + offset));
      s.avail_in = uInt(std::min(in.size() - offset, kZlibChunk));
      offset += s.avail_in;
    }
    s.next_out = reinterpret_cast<Bytef*>(chunk.data());
    s.avail_out = uInt(chunk.size());
    rc = deflate(&s, offset == in.size() ? Z_FINISH : Z_NO_FLUSH);
    if (rc == Z_STREAM_ERROR) {
      deflateEnd(&s);
      throw std::runtime_error("zlib: compression failed");
    }
    out.append(chunk.data(), chunk.size() - s.avail_out);
  }
  deflateEnd(&s);
  return out;
}

// Converts the float values to the on-disk type, little endian. Throws
// std::invalid_argument before anything is written when a value does not fit.
std::string encodeSamples(const Volume& volume, ScalarType type) {
  if (volume.dims.x <= 0 || volume.dims.y <= 0 || volume.dims.z <= 0) {
    throw std::invalid_argument("cannot write an empty volume");
  }
  if (!samplesMatchDims(volume)) {
    throw std::invalid_argument(
        fmt("volume has %zu bytes of samples for %zu voxels", volume.samples.size(), volume.voxelCount()));
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (!std::isfinite(volume.spacing[axis]) || volume.spacing[axis] <= 0.0 || !std::isfinite(volume.origin[axis])) {
      throw std::invalid_argument("volume spacing must be positive and the origin finite");
    }
  }
  const std::size_t size = scalarTypeSize(type), n = volume.voxelCount();
  std::string out(n * size, '\0');
  const auto lo = typeMin(type), hi = typeMax(type);
  dispatchScalarType(volume.source_type, [&](auto tag) {
    const auto* samples = volume.samplesAs<decltype(tag)>();
    for (std::size_t i = 0; i < n; ++i) {
      double value = static_cast<double>(samples[i]);
      if (lo) value = std::nearbyint(value);
      if (!std::isfinite(value) || (lo && (value < *lo || value > *hi))) {
        const std::size_t x = i % std::size_t(volume.dims.x);
        const std::size_t y = i / std::size_t(volume.dims.x) % std::size_t(volume.dims.y);
        const std::size_t z = i / (std::size_t(volume.dims.x) * std::size_t(volume.dims.y));
        throw std::invalid_argument(fmt("value %g at voxel (%zu, %zu, %zu) cannot be stored as %s", double(samples[i]),
                                        x, y, z, scalarTypeName(type).c_str()));
      }
      char* dst = out.data() + i * size;
      auto store = [&](auto sample, auto bits) {
        std::memcpy(&bits, &sample, sizeof(bits));
        if constexpr (kHostBigEndian) bits = swapBytes(bits);
        std::memcpy(dst, &bits, sizeof(bits));
      };
      switch (type) {
        case ScalarType::UInt8:
          store(std::uint8_t(value), std::uint8_t{});
          break;
        case ScalarType::Int8:
          store(std::int8_t(value), std::uint8_t{});
          break;
        case ScalarType::UInt16:
          store(std::uint16_t(value), std::uint16_t{});
          break;
        case ScalarType::Int16:
          store(std::int16_t(value), std::uint16_t{});
          break;
        case ScalarType::Float32:
          store(float(value), std::uint32_t{});
          break;
      }
    }
  });
  return out;
}

void writeParts(const fs::path& temporary, const fs::path& file, std::initializer_list<string_view> parts) {
  std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
  for (const auto part : parts) out.write(part.data(), static_cast<std::streamsize>(part.size()));
  out.close();
  if (!out) fail(file, "cannot write: " + std::string(std::strerror(errno)));
}

string_view skipLines(const fs::path& file, string_view data, long long lines) {
  for (long long i = 0; i < lines; ++i) {
    const auto end = data.find('\n');
    if (end == npos) fail(file, fmt("truncated data: 'line skip' %lld passes the end of the data", lines));
    data.remove_prefix(end + 1);
  }
  return data;
}

// ---- NRRD ----------------------------------------------------------------------------

std::optional<ScalarType> nrrdType(string_view value) {
  std::string name;
  for (const auto word : words(value)) {
    if (!name.empty()) name += ' ';
    name += lower(word);
  }
  static const std::map<std::string, ScalarType> kNames = {
      {"uchar", ScalarType::UInt8},           {"unsigned char", ScalarType::UInt8},
      {"uint8", ScalarType::UInt8},           {"uint8_t", ScalarType::UInt8},
      {"signed char", ScalarType::Int8},      {"int8", ScalarType::Int8},
      {"int8_t", ScalarType::Int8},           {"ushort", ScalarType::UInt16},
      {"unsigned short", ScalarType::UInt16}, {"unsigned short int", ScalarType::UInt16},
      {"uint16", ScalarType::UInt16},         {"uint16_t", ScalarType::UInt16},
      {"short", ScalarType::Int16},           {"short int", ScalarType::Int16},
      {"signed short", ScalarType::Int16},    {"signed short int", ScalarType::Int16},
      {"int16", ScalarType::Int16},           {"int16_t", ScalarType::Int16},
      {"float", ScalarType::Float32}};
  const auto it = kNames.find(name);
  if (it == kNames.end()) return std::nullopt;
  return it->second;
}

// "(1,0,0) none (0,1.5,0)" -> vectors; `none` gives an empty vector.
std::optional<std::vector<std::vector<double>>> parseVectors(string_view s) {
  std::vector<std::vector<double>> out;
  for (s = trim(s); !s.empty(); s = trim(s)) {
    if (s.starts_with("none")) {
      out.emplace_back();
      s.remove_prefix(4);
      continue;
    }
    const auto close = s.find(')');
    if (s.front() != '(' || close == npos) return std::nullopt;
    std::vector<double> vector;
    string_view inner = s.substr(1, close - 1);
    while (true) {
      const auto comma = inner.find(',');
      const auto value = parseNumber<double>(inner.substr(0, comma));
      if (!value) return std::nullopt;
      vector.push_back(*value);
      if (comma == npos) break;
      inner.remove_prefix(comma + 1);
    }
    out.push_back(std::move(vector));
    s.remove_prefix(close + 1);
  }
  return out;
}

// The NRRD header's fields (names lower-case without spaces, which also accepts Teem's
// spelling variants such as "datafile", "lineskip") and where the data starts after the
// blank line (npos when there is none).
std::map<std::string, std::string> nrrdFields(const fs::path& file, string_view text, std::size_t& data_offset) {
  std::map<std::string, std::string> fields;
  for (std::size_t pos = text.find('\n'); pos != npos && pos + 1 < text.size();) {
    const std::size_t start = pos + 1, end = text.find('\n', start);
    string_view line(text.data() + start, (end == npos ? text.size() : end) - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = end;
    if (line.empty()) {
      data_offset = end == npos ? text.size() : end + 1;
      break;
    }
    if (line.front() == '#') continue;
    const auto colon = line.find(':');
    if (colon == npos) fail(file, "malformed header line '" + printable(line) + "'");
    if (colon + 1 < line.size() && line[colon + 1] == '=') continue;  // key:=value, not a field
    std::string key;
    for (const char c : lower(line.substr(0, colon))) {
      if (c != ' ') key += c;
    }
    if (!fields.emplace(key, std::string(trim(line.substr(colon + 1)))).second) {
      fail(file, "field '" + printable(line.substr(0, colon)) + "' appears twice");
    }
    if (key == "datafile" && fields[key].starts_with("LIST")) break;  // file names follow
  }
  return fields;
}

// The spatial fields of a NRRD header: the voxel spacing from 'space directions' (their
// lengths) or 'spacings', and 'space origin'. `first` is the first spatial axis of `axes`.
void readNrrdGeometry(const fs::path& file, const std::map<std::string, std::string>& fields, std::size_t axes,
                      std::size_t first, Layout& layout) {
  auto field = [&](const char* key) -> std::optional<string_view> {
    const auto it = fields.find(key);
    if (it == fields.end()) return std::nullopt;
    return string_view(it->second);
  };
  if (const auto directions = field("spacedirections")) {
    const auto vectors = parseVectors(*directions);
    if (!vectors || vectors->size() != axes) fail(file, "bad 'space directions' '" + printable(*directions) + "'");
    for (int axis = 0; axis < 3; ++axis) {
      const auto& v = (*vectors)[first + std::size_t(axis)];
      if (v.empty()) fail(file, "'space directions' has 'none' for a spatial axis");
      double squared = 0.0;
      for (const double c : v) squared += c * c;
      // Only the length is kept (rotations are dropped); an axis-aligned vector gives its
      // component exactly.
      const auto nonzero = std::count_if(v.begin(), v.end(), [](double c) { return c != 0.0; });
      layout.spacing[axis] = checkSpacing(
          file, nonzero == 1 ? std::abs(*std::find_if(v.begin(), v.end(), [](double c) { return c != 0.0; }))
                             : std::sqrt(squared));
    }
  } else if (const auto spacings = field("spacings")) {
    const auto values = parseList<double>(file, "spacings", *spacings, axes);
    for (int axis = 0; axis < 3; ++axis) {
      const double spacing = values[first + std::size_t(axis)];
      layout.spacing[axis] = std::isnan(spacing) ? 1.0 : checkSpacing(file, spacing);  // nan: unknown
    }
  }
  if (const auto origin = field("spaceorigin")) {
    const auto vectors = parseVectors(*origin);
    if (!vectors || vectors->size() != 1 || (*vectors)[0].size() != 3 ||
        !std::all_of((*vectors)[0].begin(), (*vectors)[0].end(), [](double c) { return std::isfinite(c); })) {
      fail(file, "bad 'space origin' '" + printable(*origin) + "' (expected (x,y,z))");
    }
    layout.origin = {(*vectors)[0][0], (*vectors)[0][1], (*vectors)[0][2]};
  }
}

}  // namespace

Volume readNrrd(const fs::path& file) {
  const FileBytes file_bytes = readBytes(file, file, "");
  const string_view text = file_bytes.bytes;
  if (text.size() < 8 || text.compare(0, 7, "NRRD000") != 0 || !std::isdigit(static_cast<unsigned char>(text[7]))) {
    fail(file, "not a NRRD file (it does not start with NRRD000x)");
  }

  std::size_t data_offset = npos;
  const std::map<std::string, std::string> fields = nrrdFields(file, text, data_offset);
  auto field = [&](const char* key) -> std::optional<string_view> {
    const auto it = fields.find(key);
    if (it == fields.end()) return std::nullopt;
    return string_view(it->second);
  };
  auto need = [&](const char* key, const char* name) {
    if (!field(key)) fail(file, std::string("missing required field '") + name + "'");
    return *field(key);
  };

  Layout layout;
  const string_view type_name = need("type", "type");
  const auto type = nrrdType(type_name);
  if (!type) {
    fail(file,
         "unknown or unsupported type '" + printable(type_name) + "' (supported: uint8, int8, uint16, int16, float)");
  }
  layout.type = *type;

  const auto dimension = parseNumber<long long>(need("dimension", "dimension"));
  if (!dimension) fail(file, "bad dimension '" + printable(*field("dimension")) + "'");
  if (*dimension != 3 && *dimension != 4) {
    fail(file, fmt("dimension %lld is not supported (only 3-D scalar volumes)", *dimension));
  }
  const std::size_t axes = std::size_t(*dimension);
  const auto sizes = parseList<long long>(file, "sizes", need("sizes", "sizes"), axes);
  // A 4-D file is accepted only as a 3-D volume with a leading channel axis of size 1.
  const std::size_t first = axes - 3;
  if (first == 1 && sizes[0] != 1) {
    fail(file, fmt("dimension 4 with %lld values per voxel is not supported (scalar volumes only)", sizes[0]));
  }
  layout.dims = parseSizes(file, "sizes", {sizes.begin() + first, sizes.end()});
  checkSize(file, layout);

  readNrrdGeometry(file, fields, axes, first, layout);

  const std::string encoding = lower(need("encoding", "encoding"));
  const bool gzip = encoding == "gzip" || encoding == "gz";
  const bool text_data = encoding == "ascii" || encoding == "text" || encoding == "txt";
  if (encoding == "hex" || encoding == "bzip2" || encoding == "bz2" || encoding == "zrl") {
    fail(file, "encoding '" + encoding + "' is not supported (supported: raw, gzip, ascii)");
  }
  if (!gzip && !text_data && encoding != "raw") {
    fail(file, "unknown encoding '" + printable(encoding) + "' (supported: raw, gzip, ascii)");
  }
  if (const auto endian = field("endian")) {
    const std::string value = lower(*endian);
    if (value != "little" && value != "big") fail(file, "bad endian '" + printable(*endian) + "'");
    layout.big_endian = value == "big";
  } else if (!text_data && scalarTypeSize(layout.type) > 1) {
    fail(file, "missing required field 'endian' (needed for " + scalarTypeName(layout.type) + " data)");
  }
  auto skip = [&](const char* key, const char* name) -> long long {
    const auto value = field(key);
    if (!value) return 0;
    const auto parsed = parseNumber<long long>(*value);
    if (!parsed || *parsed < 0) fail(file, std::string("'") + name + "' must be a non-negative integer");
    return *parsed;
  };
  const long long line_skip = skip("lineskip", "line skip");
  const std::size_t byte_skip = std::size_t(skip("byteskip", "byte skip"));

  FileBytes data_bytes = file_bytes;
  string_view data;
  if (const auto name = field("datafile")) {
    const auto parts = words(*name);
    if (!parts.empty() && parts[0] == "LIST") fail(file, "'data file: LIST' (several data files) is not supported");
    if (name->find('%') != npos || (parts.size() >= 4 && parseNumber<long long>(parts[1]))) {
      fail(file, "'data file' with a file name pattern (several data files) is not supported");
    }
    fs::path path = fs::path(std::string(*name));
    if (path.is_relative()) path = file.parent_path() / path;
    data_bytes = readBytes(path, file, "data file " + path.string());
    data = data_bytes.bytes;
  } else {
    if (data_offset == npos) fail(file, "no data: the header has no blank line and no 'data file' field");
    data = text.substr(std::min(data_offset, text.size()));
  }
  data = skipLines(file, data, line_skip);

  if (text_data) return volumeFromText(file, layout, data.substr(std::min(byte_skip, data.size())));
  if (gzip) {
    // Teem applies the byte skip of compressed data after decompression.
    const auto decoded = inflateExactly(file, data, byte_skip + layout.bytes());
    return volumeFromBytes(file, layout, reinterpret_cast<const char*>(decoded.get()) + byte_skip, decoded);
  }
  if (data.size() < byte_skip) checkRawSize(file, 0, layout.bytes());
  data.remove_prefix(byte_skip);
  checkRawSize(file, data.size(), layout.bytes());
  return volumeFromBytes(file, layout, data.data(), data_bytes.owner);
}

void writeNrrd(const fs::path& file, const Volume& volume, ScalarType type, NrrdEncoding encoding) {
  std::string data = encodeSamples(volume, type);
  if (encoding == NrrdEncoding::Gzip) data = deflateBytes(data, true);
  std::string header = "NRRD0004\n# written by keylight\ntype: " + scalarTypeName(type) + "\ndimension: 3\n" +
                       fmt("sizes: %d %d %d\n", volume.dims.x, volume.dims.y, volume.dims.z);
  const glm::dvec3& s = volume.spacing;
  const glm::dvec3& o = volume.origin;
  // `spacings` is the simplest form every reader knows, but an origin needs the space
  // fields (the two are exclusive), so those are written only when there is an origin.
  if (o == glm::dvec3(0.0)) {
    header += "spacings: " + num(s.x) + " " + num(s.y) + " " + num(s.z) + "\n";
  } else {
    header += "space dimension: 3\nspace directions: (" + num(s.x) + ",0,0) (0," + num(s.y) + ",0) (0,0," + num(s.z) +
              ")\nspace origin: (" + num(o.x) + "," + num(o.y) + "," + num(o.z) + ")\n";
  }
  header += std::string("kinds: domain domain domain\nendian: little\nencoding: ") +
            (encoding == NrrdEncoding::Gzip ? "gzip" : "raw") + "\n\n";
  writeFileAtomically(file, [&](const fs::path& temporary) { writeParts(temporary, file, {header, data}); });
}

// ---- MetaImage -----------------------------------------------------------------------

namespace {

// The MetaImage header's keys up to ElementDataFile (always the last header line; data may
// follow): its value in data_name and the offset after its line in data_offset.
std::map<std::string, std::string, std::less<>> metaImageKeys(const fs::path& file, string_view text,
                                                              std::string& data_name, std::size_t& data_offset) {
  std::map<std::string, std::string, std::less<>> keys;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t end = text.find('\n', pos);
    const string_view line = trim(string_view(text.data() + pos, (end == npos ? text.size() : end) - pos));
    const bool first = keys.empty();
    pos = end == npos ? text.size() : end + 1;
    if (line.empty()) continue;
    const auto equals = line.find('=');
    const string_view key = trim(line.substr(0, equals == npos ? 0 : equals));
    const bool plausible = !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
    });
    if (!plausible) {
      if (first) fail(file, "not a MetaImage file (no 'Key = Value' header)");
      fail(file, "malformed header line '" + printable(line) + "'");
    }
    const string_view value = trim(line.substr(equals + 1));
    if (key == "ElementDataFile") {  // always the last header line; data may follow
      data_name = value;
      data_offset = pos;
      break;
    }
    keys[std::string(key)] = value;
  }
  if (data_offset == npos) {
    if (!keys.contains("NDims") && !keys.contains("ObjectType")) fail(file, "not a MetaImage file");
    fail(file, "missing required field 'ElementDataFile'");
  }
  return keys;
}

}  // namespace

Volume readMetaImage(const fs::path& file) {
  const FileBytes file_bytes = readBytes(file, file, "");
  const string_view text = file_bytes.bytes;
  std::string data_name;
  std::size_t data_offset = npos;
  const std::map<std::string, std::string, std::less<>> keys = metaImageKeys(file, text, data_name, data_offset);
  auto key = [&](string_view name) -> std::optional<string_view> {
    const auto it = keys.find(name);
    if (it == keys.end()) return std::nullopt;
    return string_view(it->second);
  };
  auto need = [&](string_view name) {
    if (!key(name)) fail(file, "missing required field '" + std::string(name) + "'");
    return *key(name);
  };
  auto flag = [&](string_view name) {
    const auto value = key(name);
    if (!value) return false;
    const std::string v = lower(*value);
    if (v != "true" && v != "false" && v != "1" && v != "0") {
      fail(file, std::string(name) + " must be True or False, not '" + printable(*value) + "'");
    }
    return v == "true" || v == "1";
  };

  if (const auto object = key("ObjectType"); object && lower(*object) != "image") {
    fail(file, "ObjectType '" + printable(*object) + "' is not an Image");
  }
  const auto ndims = parseNumber<long long>(need("NDims"));
  if (!ndims || *ndims != 3) {
    fail(file, "NDims '" + printable(*key("NDims")) + "' is not supported (only 3-D volumes)");
  }
  if (const auto channels = key("ElementNumberOfChannels"); channels && parseNumber<long long>(*channels) != 1) {
    fail(file, "ElementNumberOfChannels " + printable(*channels) + " is not supported (scalar volumes only)");
  }

  Layout layout;
  layout.dims = parseSizes(file, "DimSize", parseList<long long>(file, "DimSize", need("DimSize"), 3));
  static const std::map<std::string, ScalarType, std::less<>> kTypes = {{"MET_UCHAR", ScalarType::UInt8},
                                                                        {"MET_CHAR", ScalarType::Int8},
                                                                        {"MET_USHORT", ScalarType::UInt16},
                                                                        {"MET_SHORT", ScalarType::Int16},
                                                                        {"MET_FLOAT", ScalarType::Float32}};
  const string_view type_name = need("ElementType");
  const auto type = kTypes.find(type_name);
  if (type == kTypes.end()) {
    fail(file, "unknown or unsupported ElementType '" + printable(type_name) +
                   "' (supported: MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_FLOAT)");
  }
  layout.type = type->second;
  checkSize(file, layout);
  for (const char* name : {"ElementSpacing", "ElementSize"}) {
    if (const auto value = key(name)) {
      const auto spacing = parseList<double>(file, name, *value, 3);
      layout.spacing = {checkSpacing(file, spacing[0]), checkSpacing(file, spacing[1]), checkSpacing(file, spacing[2])};
      break;
    }
  }
  for (const char* name : {"Offset", "Origin", "Position"}) {
    if (const auto value = key(name)) {
      const auto origin = parseList<double>(file, name, *value, 3);
      if (!std::all_of(origin.begin(), origin.end(), [](double c) { return std::isfinite(c); }))
        fail(file, std::string("'") + name + "' must hold three finite numbers");
      layout.origin = {origin[0], origin[1], origin[2]};
      break;
    }
  }
  layout.big_endian = flag("BinaryDataByteOrderMSB") || flag("ElementByteOrderMSB");
  const bool compressed = flag("CompressedData");
  const bool binary = !key("BinaryData") || flag("BinaryData");
  long long header_size = 0;
  if (const auto value = key("HeaderSize")) {
    const auto parsed = parseNumber<long long>(*value);
    if (!parsed || *parsed < -1) fail(file, "bad HeaderSize '" + printable(*value) + "'");
    header_size = *parsed;
  }

  FileBytes data_bytes = file_bytes;
  string_view data;
  if (lower(data_name) == "local") {
    if (header_size != 0) fail(file, "HeaderSize with ElementDataFile = LOCAL is not supported");
    data = text.substr(data_offset);
  } else {
    const auto parts = words(data_name);
    if (data_name.empty()) fail(file, "ElementDataFile is empty");
    if (parts[0] == "LIST") fail(file, "ElementDataFile = LIST (one file per slice) is not supported");
    if (data_name.find('%') != npos || (parts.size() >= 4 && parseNumber<long long>(parts[1]))) {
      fail(file, "ElementDataFile with a file name pattern (one file per slice) is not supported");
    }
    fs::path path = fs::path(data_name);
    if (path.is_relative()) path = file.parent_path() / path;
    data_bytes = readBytes(path, file, "data file " + path.string());
    data = data_bytes.bytes;
    // HeaderSize -1 means "the data is at the end of the file" (raw data only).
    if (header_size == -1 && (compressed || !binary)) fail(file, "HeaderSize -1 needs uncompressed binary data");
    const std::size_t skip = header_size == -1 ? (data.size() > layout.bytes() ? data.size() - layout.bytes() : 0)
                                               : std::size_t(header_size);
    if (skip > data.size()) checkRawSize(file, 0, layout.bytes());
    data.remove_prefix(skip);
  }

  if (!binary) return volumeFromText(file, layout, data);
  if (compressed) {
    if (const auto value = key("CompressedDataSize")) {
      const auto size = parseNumber<long long>(*value);
      if (!size || *size <= 0) fail(file, "bad CompressedDataSize '" + printable(*value) + "'");
      if (std::size_t(*size) > data.size()) {
        fail(file,
             fmt("truncated compressed data: CompressedDataSize is %lld, only %zu bytes present", *size, data.size()));
      }
      data = data.substr(0, std::size_t(*size));
    }
    const auto decoded = inflateExactly(file, data, layout.bytes());
    return volumeFromBytes(file, layout, reinterpret_cast<const char*>(decoded.get()), decoded);
  }
  checkRawSize(file, data.size(), layout.bytes());
  return volumeFromBytes(file, layout, data.data(), data_bytes.owner);
}

void writeMetaImage(const fs::path& file, const Volume& volume, ScalarType type, bool compressed) {
  const std::string extension = lower(file.extension().string());
  if (extension != ".mha" && extension != ".mhd") {
    fail(file, "cannot write: a MetaImage file name ends in .mha or .mhd");
  }
  std::string data = encodeSamples(volume, type);
  if (compressed) data = deflateBytes(data, false);
  static const char* const kTypeNames[] = {"MET_UCHAR", "MET_CHAR", "MET_USHORT", "MET_SHORT", "MET_FLOAT"};
  const glm::dvec3& s = volume.spacing;
  const glm::dvec3& o = volume.origin;
  std::string header = std::string("ObjectType = Image\nNDims = 3\nBinaryData = True\n") +
                       "BinaryDataByteOrderMSB = False\nCompressedData = " + (compressed ? "True" : "False") + "\n";
  if (compressed) header += fmt("CompressedDataSize = %zu\n", data.size());
  header += "TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = " + num(o.x) + " " + num(o.y) + " " + num(o.z) +
            "\nCenterOfRotation = 0 0 0\nElementSpacing = " + num(s.x) + " " + num(s.y) + " " + num(s.z) +
            fmt("\nDimSize = %d %d %d\n", volume.dims.x, volume.dims.y, volume.dims.z) +
            "ElementType = " + kTypeNames[static_cast<int>(type)] + "\n";
  if (extension == ".mha") {
    header += "ElementDataFile = LOCAL\n";
    writeFileAtomically(file, [&](const fs::path& temporary) { writeParts(temporary, file, {header, data}); });
    return;
  }
  // Data file first, so a header never names a data file that is not there yet.
  fs::path data_file = file;
  data_file.replace_extension(compressed ? ".zraw" : ".raw");
  header += "ElementDataFile = " + data_file.filename().string() + "\n";
  writeFileAtomically(data_file, [&](const fs::path& temporary) { writeParts(temporary, data_file, {data}); });
  try {
    writeFileAtomically(file, [&](const fs::path& temporary) { writeParts(temporary, file, {header}); });
  } catch (...) {
    removeQuietly(data_file);
    throw;
  }
}

std::vector<fs::path> volumeFiles(const fs::path& file) {
  std::vector<fs::path> files = {file};
  const std::string extension = lower(file.extension().string());
  if (extension != ".nrrd" && extension != ".nhdr" && extension != ".mhd" && extension != ".mha") return files;
  const FileBytes file_bytes = readBytes(file, file, "");
  std::string data_name;
  std::size_t data_offset = npos;
  if (extension == ".nrrd" || extension == ".nhdr") {
    const string_view text = file_bytes.bytes;
    if (text.size() < 8 || text.compare(0, 7, "NRRD000") != 0) return files;
    const auto fields = nrrdFields(file, text, data_offset);
    if (const auto it = fields.find("datafile"); it != fields.end()) data_name = it->second;
  } else {
    metaImageKeys(file, file_bytes.bytes, data_name, data_offset);
    if (lower(data_name) == "local") data_name.clear();
  }
  if (!data_name.empty()) {
    fs::path path(data_name);
    files.push_back(path.is_relative() ? file.parent_path() / path : path);
  }
  return files;
}

Volume readVolume(const fs::path& file) {
  const std::string extension = lower(file.extension().string());
  if (extension == ".nrrd" || extension == ".nhdr") return readNrrd(file);
  if (extension == ".mhd" || extension == ".mha") return readMetaImage(file);
  fail(file, "unknown volume file extension '" + extension + "' (expected .nrrd, .nhdr, .mhd or .mha)");
}

// ---- Summary -------------------------------------------------------------------------

std::string describeVolume(const Volume& volume, const std::string& source_name, int bins) {
  if (bins < 1) throw std::invalid_argument("describeVolume: bins must be at least 1");
  const glm::dvec3 extent = glm::dvec3(volume.dims - 1) * volume.spacing;
  std::string out =
      "file:     " + source_name + "\n" +
      fmt("dims:     %d x %d x %d (%zu voxels)\n", volume.dims.x, volume.dims.y, volume.dims.z, volume.voxelCount()) +
      "type:     " + scalarTypeName(volume.source_type) + "\n" +
      fmt("spacing:  %g x %g x %g\n", volume.spacing.x, volume.spacing.y, volume.spacing.z) +
      fmt("extent:   %g x %g x %g (bounds %g %g %g to %g %g %g)\n", extent.x, extent.y, extent.z, volume.origin.x,
          volume.origin.y, volume.origin.z, volume.boundsMax().x, volume.boundsMax().y, volume.boundsMax().z);
  const std::size_t n = samplesMatchDims(volume) ? volume.voxelCount() : 0;
  if (n == 0) return out + "values:   none\n";
  // Computed here rather than trusted from min_value/max_value, which callers may not update.
  double lo = 0.0, hi = 0.0, sum = 0.0;
  std::size_t at_min = 0;
  std::vector<std::size_t> counts(std::size_t(bins), 0);
  dispatchScalarType(volume.source_type, [&](auto tag) {
    const auto* v = volume.samplesAs<decltype(tag)>();
    const auto [lo_it, hi_it] = std::minmax_element(v, v + n);
    lo = double(*lo_it), hi = double(*hi_it);
    const double scale = hi > lo ? bins / (hi - lo) : 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      sum += double(v[i]);
      at_min += v[i] == *lo_it;
      counts[std::min(std::size_t(bins) - 1, std::size_t((double(v[i]) - lo) * scale))]++;
    }
  });
  out += fmt("range:    %g to %g\n", lo, hi) + fmt("mean:     %g\n", sum / double(n)) +
         fmt("minimum:  %.1f %% of voxels equal the minimum %g (the air, in most scans)\n", 100.0 * at_min / n, lo) +
         fmt("histogram (%d bins over [%g, %g], bars scaled to the fullest bin):\n", bins, lo, hi);
  const std::size_t fullest = *std::max_element(counts.begin(), counts.end());
  const double width = (hi - lo) / bins;
  for (int i = 0; i < bins; ++i) {
    const std::size_t count = counts[std::size_t(i)];
    // A non-empty bin shows at least one mark so small structures stay visible beside the air.
    const std::size_t bar = count == 0 ? 0 : std::max<std::size_t>(1, (count * 40 + fullest / 2) / fullest);
    out += fmt("  %10g .. %-10g %10zu %6.2f %% ", lo + i * width, i + 1 == bins ? hi : lo + (i + 1) * width, count,
               100.0 * count / n) +
           std::string(bar, '#') + "\n";
  }
  return out;
}

}  // namespace keylight
