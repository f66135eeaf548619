#pragma once
// Shared by the benchmark programs: the shared volumes' scenes (through the scene
// loader), 8-bit pictures, SSIM and mean absolute difference, contact sheets, the
// light-direction angle, medians and the data folder.

#include <keylight/camera_paths/camera.h>
#include <keylight/render/image_io.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/scene.h>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace keylight::bench {

namespace fs = std::filesystem;

// KEYLIGHT_DATA_DIR, else ../shared/data (relative to the working directory: benchmarks
// are run from the repository root).
inline std::string dataDir() {
  const char* env = std::getenv("KEYLIGHT_DATA_DIR");
  return env && *env ? env : "../shared/data";
}

// The shared volume NAME_*.nrrd in data_dir (README of the shared data); empty if none.
// Throws std::runtime_error, naming the folder, when data_dir cannot be listed.
inline fs::path findSharedVolume(const std::string& data_dir, const std::string& name) {
  std::error_code ec;
  fs::directory_iterator it(data_dir, ec);
  if (ec)
    throw std::runtime_error("cannot read the data folder '" + data_dir + "' (" + ec.message() +
                             "); give it with --data or KEYLIGHT_DATA_DIR");
  for (const auto& e : it)
    if (e.path().extension() == ".nrrd" && e.path().filename().string().rfind(name + "_", 0) == 0) return e.path();
  return {};
}

// The shared volume NAME_*.nrrd in data_dir; throws std::runtime_error when it is missing.
inline fs::path sharedVolume(const std::string& data_dir, const std::string& name) {
  const fs::path volume = findSharedVolume(data_dir, name);
  if (volume.empty()) throw std::runtime_error("no shared volume " + name + " in " + data_dir);
  return volume;
}

// A benchmark's main: run(argc, argv), with an error that escapes it reported in one line
// (the program's name and the error) and exit status 1, instead of std::terminate.
template <class Run>
int guardedMain(int argc, char** argv, Run&& run) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", fs::path(argc > 0 ? argv[0] : "benchmark").filename().c_str(), e.what());
    return 1;
  }
}

// The benchmarks' scene of a shared volume, read by the scene loader so that every
// scene default (cone aperture, lookup offset, sampling) is the one `keylight` uses: the
// volume's reference transfer function (data_dir/tf/NAME.json), the automatic camera at
// (azimuth_deg, elevation_deg, view angle 30), a 512^2 image, sample step 0.5 and 128^3
// light volumes (as scenes/engine.json). Throws std::runtime_error when the volume is missing.
inline Scene sharedScene(const std::string& data_dir, const std::string& name, double azimuth_deg,
                         double elevation_deg = 25.0, int light_volume = 128) {
  const fs::path volume = sharedVolume(data_dir, name);
  const nlohmann::json j = {
      {"volume", fs::absolute(volume).string()},
      {"transfer_function", fs::absolute(fs::path(data_dir) / "tf" / (name + ".json")).string()},
      {"camera", {{"auto", {{"azimuth", azimuth_deg}, {"elevation", elevation_deg}, {"view_angle", 30}}}}},
      {"image", {{"width", 512}, {"height", 512}}},
      {"sample_step", 0.5},
      {"light_volume", {{"resolution", light_volume}}}};
  return sceneFromJson(j, fs::current_path(), name + " (benchmark scene)");
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Great-circle angle between two eye-frame light directions, degrees.
inline double angleDeg(LonLat a, LonLat b) {
  const double c = glm::dot(eyeVectorFromLonLat(a), eyeVectorFromLonLat(b));
  return std::acos(std::clamp(c, -1.0, 1.0)) * (180.0 / std::numbers::pi);
}

// ---------------------------------------------------------------------------------------
// 8-bit pictures, luminance, SSIM.

struct Picture {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
};

inline Picture pictureOf(const RenderResult& r) { return {r.width, r.height, toSrgb8(r, glm::dvec3(0.0))}; }

// Y of the 8-bit sRGB values (0-255), the luminance the proxies and SSIM use.
inline std::vector<double> luma8(const Picture& p) {
  std::vector<double> y(static_cast<std::size_t>(p.width) * p.height);
  for (std::size_t i = 0; i < y.size(); ++i)
    y[i] = 0.2126 * p.rgb[3 * i] + 0.7152 * p.rgb[3 * i + 1] + 0.0722 * p.rgb[3 * i + 2];
  return y;
}

// Separable Gaussian filter, "valid" mode: output (w - 10) x (h - 10).
inline std::vector<double> gaussianValid(const std::vector<double>& in, int w, int h, int& ow, int& oh) {
  constexpr int R = 5;
  constexpr double sigma = 1.5;
  std::array<double, 2 * R + 1> g{};
  double sum = 0.0;
  for (int i = -R; i <= R; ++i) sum += g[i + R] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (auto& v : g) v /= sum;
  ow = w - 2 * R;
  oh = h - 2 * R;
  std::vector<double> tmp(static_cast<std::size_t>(ow) * h), out(static_cast<std::size_t>(ow) * oh);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0.0;
      for (int k = 0; k <= 2 * R; ++k) s += g[k] * in[static_cast<std::size_t>(y) * w + x + k];
      tmp[static_cast<std::size_t>(y) * ow + x] = s;
    }
  for (int y = 0; y < oh; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0.0;
      for (int k = 0; k <= 2 * R; ++k) s += g[k] * tmp[static_cast<std::size_t>(y + k) * ow + x];
      out[static_cast<std::size_t>(y) * ow + x] = s;
    }
  return out;
}

// Mean SSIM (Wang, Bovik, Sheikh, Simoncelli 2004) of two luminance images on the 0-255 scale.
inline double ssim(const std::vector<double>& a, const std::vector<double>& b, int w, int h) {
  if (a.size() != b.size() || a.size() != static_cast<std::size_t>(w) * h || w < 11 || h < 11)
    throw std::invalid_argument("ssim: images of different or too small size");
  const double C1 = (0.01 * 255.0) * (0.01 * 255.0), C2 = (0.03 * 255.0) * (0.03 * 255.0);
  std::vector<double> aa(a.size()), bb(a.size()), ab(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) aa[i] = a[i] * a[i], bb[i] = b[i] * b[i], ab[i] = a[i] * b[i];
  int ow = 0, oh = 0;
  const auto ma = gaussianValid(a, w, h, ow, oh), mb = gaussianValid(b, w, h, ow, oh);
  const auto maa = gaussianValid(aa, w, h, ow, oh), mbb = gaussianValid(bb, w, h, ow, oh),
             mab = gaussianValid(ab, w, h, ow, oh);
  double sum = 0.0;
  for (std::size_t i = 0; i < ma.size(); ++i) {
    const double va = maa[i] - ma[i] * ma[i], vb = mbb[i] - mb[i] * mb[i], cov = mab[i] - ma[i] * mb[i];
    sum += ((2.0 * ma[i] * mb[i] + C1) * (2.0 * cov + C2)) / ((ma[i] * ma[i] + mb[i] * mb[i] + C1) * (va + vb + C2));
  }
  return sum / static_cast<double>(ma.size());
}

// Unit check of ssim(): identical images give 1, added noise lowers it (more noise, more),
// a constant image against itself gives 1, and the measure is symmetric.
inline nlohmann::json checkSsim() {
  const int w = 96, h = 80;
  std::vector<double> img(static_cast<std::size_t>(w) * h), noisy(img.size()), noisier(img.size());
  std::mt19937 rng(12345);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img[static_cast<std::size_t>(y) * w + x] = 128.0 + 60.0 * std::sin(x * 0.21) * std::cos(y * 0.13) + 0.5 * x;
  for (std::size_t i = 0; i < img.size(); ++i) {
    const double e = noise(rng);
    noisy[i] = std::clamp(img[i] + 5.0 * e, 0.0, 255.0);
    noisier[i] = std::clamp(img[i] + 20.0 * e, 0.0, 255.0);
  }
  const std::vector<double> flat(img.size(), 77.0);
  const double same = ssim(img, img, w, h), n5 = ssim(img, noisy, w, h), n20 = ssim(img, noisier, w, h),
               sym = ssim(noisy, img, w, h), flat_same = ssim(flat, flat, w, h);
  const bool ok = std::abs(same - 1.0) < 1e-12 && std::abs(flat_same - 1.0) < 1e-12 && n5 < 0.99 && n20 < n5 &&
                  std::abs(sym - n5) < 1e-12;
  if (!ok) {
    std::fprintf(stderr, "ssim unit check failed: same %.15g, noise5 %.6f, noise20 %.6f, sym %.6f, flat %.15g\n", same,
                 n5, n20, sym, flat_same);
    std::exit(3);
  }
  return {{"identical", same}, {"noise_sigma5", n5}, {"noise_sigma20", n20}, {"passed", ok}};
}

inline double meanAbsDiff(const Picture& a, const Picture& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) s += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  return s / static_cast<double>(a.rgb.size());
}

inline Picture absDiff(const Picture& a, const Picture& b, int gain) {
  Picture d{a.width, a.height, std::vector<std::uint8_t>(a.rgb.size())};
  for (std::size_t i = 0; i < a.rgb.size(); ++i)
    d.rgb[i] = static_cast<std::uint8_t>(std::min(255, gain * std::abs(int(a.rgb[i]) - int(b.rgb[i]))));
  return d;
}

// Box-filter reduction to size x size (each output pixel averages the source pixels its
// footprint touches), then, for step > 1, rounding of each channel to a multiple of step
// (fewer levels keep the contact-sheet PNGs small).
inline Picture shrink(const Picture& p, int size, int step = 1) {
  Picture q{size, size, std::vector<std::uint8_t>(static_cast<std::size_t>(size) * size * 3)};
  const double sx = double(p.width) / size, sy = double(p.height) / size;
  for (int y = 0; y < size; ++y) {
    const int y0 = int(std::floor(y * sy)), y1 = std::max(y0 + 1, int(std::ceil((y + 1) * sy)));
    for (int x = 0; x < size; ++x) {
      const int x0 = int(std::floor(x * sx)), x1 = std::max(x0 + 1, int(std::ceil((x + 1) * sx)));
      for (int c = 0; c < 3; ++c) {
        int s = 0, n = 0;
        for (int j = y0; j < std::min(y1, p.height); ++j)
          for (int i = x0; i < std::min(x1, p.width); ++i)
            s += p.rgb[(static_cast<std::size_t>(j) * p.width + i) * 3 + c], ++n;
        int v = n ? (s + n / 2) / n : 0;
        if (step > 1) v = std::min(255, (v + step / 2) / step * step);
        q.rgb[(static_cast<std::size_t>(y) * size + x) * 3 + c] = static_cast<std::uint8_t>(v);
      }
    }
  }
  return q;
}

// Tiles rows x cols pictures (row-major, all cells the size of the largest) with `gap`
// grey pixels between and around them.
inline void writeSheet(const fs::path& file, const std::vector<Picture>& cells, int rows, int cols, int gap) {
  int cw = 0, ch = 0;
  for (const auto& c : cells) cw = std::max(cw, c.width), ch = std::max(ch, c.height);
  const int W = cols * cw + (cols + 1) * gap, H = rows * ch + (rows + 1) * gap;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(W) * H * 3, 96);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const std::size_t idx = static_cast<std::size_t>(r) * cols + c;
      if (idx >= cells.size()) continue;
      const Picture& p = cells[idx];
      const int x0 = gap + c * (cw + gap), y0 = gap + r * (ch + gap);
      for (int y = 0; y < p.height; ++y)
        std::copy_n(&p.rgb[static_cast<std::size_t>(y) * p.width * 3], p.width * 3,
                    &out[(static_cast<std::size_t>(y0 + y) * W + x0) * 3]);
    }
  writeImage8(file, W, H, 3, out);
}

inline Picture readPicture(const fs::path& file) {
  const ImageData img = readImage(file);
  const int nc = static_cast<int>(img.channels.size());
  Picture p{img.width, img.height, std::vector<std::uint8_t>(static_cast<std::size_t>(img.width) * img.height * 3)};
  for (std::size_t i = 0; i < static_cast<std::size_t>(img.width) * img.height; ++i)
    for (int c = 0; c < 3; ++c) {
      const float v = img.pixels[i * nc + std::min(c, nc - 1)];
      p.rgb[i * 3 + c] = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
    }
  return p;
}

// The square around the non-black pixels of a picture (any channel above 8), with a 4 %
// margin, clamped to the picture; the whole picture when it is all black.
struct Box {
  int x0 = 0, y0 = 0, size = 0;
};
inline Box foregroundBox(const Picture& p) {
  int x0 = p.width, y0 = p.height, x1 = -1, y1 = -1;
  for (int y = 0; y < p.height; ++y)
    for (int x = 0; x < p.width; ++x) {
      const std::uint8_t* c = &p.rgb[(static_cast<std::size_t>(y) * p.width + x) * 3];
      if (std::max({c[0], c[1], c[2]}) > 8)
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  const int full = std::min(p.width, p.height);
  if (x1 < 0) return {0, 0, full};
  int size = std::max(x1 - x0 + 1, y1 - y0 + 1);
  size = std::min(full, size + 2 * static_cast<int>(std::ceil(0.04 * size)));
  const int cx = (x0 + x1 + 1) / 2, cy = (y0 + y1 + 1) / 2;
  return {std::clamp(cx - size / 2, 0, p.width - size), std::clamp(cy - size / 2, 0, p.height - size), size};
}
inline Picture crop(const Picture& p, const Box& b) {
  Picture q{b.size, b.size, std::vector<std::uint8_t>(static_cast<std::size_t>(b.size) * b.size * 3)};
  for (int y = 0; y < b.size; ++y)
    std::copy_n(&p.rgb[(static_cast<std::size_t>(b.y0 + y) * p.width + b.x0) * 3], b.size * 3,
                &q.rgb[static_cast<std::size_t>(y) * b.size * 3]);
  return q;
}

}  // namespace keylight::bench
