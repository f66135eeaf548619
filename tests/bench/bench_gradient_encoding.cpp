// Gradients computed at the sample (sampleValueGradient, what the renderer does) against
// a stored quantised normal per voxel (a 16-bit octahedral direction and an 8-bit
// logarithmic magnitude, 3 bytes a voxel, the kind of encoding VTK's ray caster keeps),
// on the visible samples of a real view: time per sample and the error each puts into the
// diffuse term max(0, n . l) that shading reads (docs/rendering.md, "Volume
// representation").
//
//     build/tests/bench/keylight_bench_gradient_encoding [--data DIR] [--volumes a,b] [--repeats 5]
//
// One JSON line per volume.

#include <keylight/render/classified_volume.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/sampling.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include <tbb/global_control.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <vector>

#include "bench_support.h"

namespace {
using namespace keylight;
using Clock = std::chrono::steady_clock;

// Octahedral map of a unit vector to two 8-bit coordinates (Cigolle et al. 2014).
std::uint16_t encodeOctahedral(glm::vec3 n) {
  n /= std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  glm::vec2 e(n.x, n.y);
  if (n.z < 0.0f)
    e = (1.0f - glm::abs(glm::vec2(e.y, e.x))) * glm::vec2(e.x >= 0 ? 1.0f : -1.0f, e.y >= 0 ? 1.0f : -1.0f);
  const auto q = [](float v) { return static_cast<std::uint16_t>(std::lround((v * 0.5f + 0.5f) * 255.0f)); };
  return static_cast<std::uint16_t>(q(e.x) | (q(e.y) << 8));
}

glm::vec3 decodeOctahedral(std::uint16_t code) {
  const glm::vec2 e(static_cast<float>(code & 255) / 255.0f * 2.0f - 1.0f,
                    static_cast<float>(code >> 8) / 255.0f * 2.0f - 1.0f);
  glm::vec3 n(e.x, e.y, 1.0f - std::abs(e.x) - std::abs(e.y));
  const float t = std::max(-n.z, 0.0f);
  n.x += n.x >= 0.0f ? -t : t;
  n.y += n.y >= 0.0f ? -t : t;
  return glm::normalize(n);
}

struct QuantisedGradients {
  std::vector<std::uint16_t> direction;
  std::vector<std::uint8_t> magnitude;  // log scale over [1e-6, max] of the range per voxel
  float log_min = 0.0f, log_step = 1.0f;
  // Decoding tables, as a renderer would keep them: every direction code, every magnitude.
  std::vector<glm::vec3> direction_of_code;
  std::vector<float> magnitude_of_code;
};

template <class T>
QuantisedGradients quantise(const ClassifiedVolume& cv) {
  const glm::ivec3 d = cv.dims;
  QuantisedGradients q;
  q.direction.resize(cv.volume.voxelCount());
  q.magnitude.resize(cv.volume.voxelCount());
  const GridView<T> grid = cv.grid<T>();
  const glm::vec3 inv_spacing(1.0 / cv.spacing);
  std::vector<glm::vec3> g(cv.volume.voxelCount());
  float largest = 0.0f;
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const glm::vec4 vg = sampleValueGradient(grid, glm::vec3(std::min(x, d.x - 1), y, z));
        const glm::vec3 gw = glm::vec3(vg.y, vg.z, vg.w) * inv_spacing;
        g[grid.index(x, y, z)] = gw;
        largest = std::max(largest, glm::length(gw));
      }
  const float smallest = 1e-6f * std::max(1e-12f, cv.max_value - cv.min_value);
  q.log_min = std::log(smallest);
  q.log_step = (std::log(std::max(largest, smallest * 2.0f)) - q.log_min) / 254.0f;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const float m = glm::length(g[i]);
    q.direction[i] = m > smallest ? encodeOctahedral(g[i] / m) : 0;
    q.magnitude[i] =
        m > smallest ? static_cast<std::uint8_t>(1 + std::lround((std::log(m) - q.log_min) / q.log_step)) : 0;
  }
  q.direction_of_code.resize(65536);
  for (int code = 0; code < 65536; ++code)
    q.direction_of_code[code] = decodeOctahedral(static_cast<std::uint16_t>(code));
  q.magnitude_of_code.assign(256, 0.0f);
  for (int code = 1; code < 256; ++code)
    q.magnitude_of_code[code] = std::exp(q.log_min + static_cast<float>(code - 1) * q.log_step);
  return q;
}

// The quantised gradient at grid coordinate p: the eight corners decoded and interpolated.
glm::vec3 quantisedGradientAt(const QuantisedGradients& q, const glm::ivec3& d, const glm::vec3& p) {
  const int x0 = std::min(static_cast<int>(p.x), d.x - 2), y0 = std::min(static_cast<int>(p.y), d.y - 2),
            z0 = std::min(static_cast<int>(p.z), d.z - 2);
  const glm::vec3 f = p - glm::vec3(x0, y0, z0);
  glm::vec3 c[8];
  for (int k = 0; k < 8; ++k) {
    const std::size_t i =
        (static_cast<std::size_t>(z0 + (k >> 2)) * d.y + (y0 + ((k >> 1) & 1))) * d.x + (x0 + (k & 1));
    c[k] = q.direction_of_code[q.direction[i]] * q.magnitude_of_code[q.magnitude[i]];
  }
  const glm::vec3 c00 = c[0] + (c[1] - c[0]) * f.x, c10 = c[2] + (c[3] - c[2]) * f.x;
  const glm::vec3 c01 = c[4] + (c[5] - c[4]) * f.x, c11 = c[6] + (c[7] - c[6]) * f.x;
  const glm::vec3 c0 = c00 + (c10 - c00) * f.y, c1 = c01 + (c11 - c01) * f.y;
  return c0 + (c1 - c0) * f.z;
}

}  // namespace

int runBenchmark(int argc, char** argv) {
  CLI::App app{"Gradients at the sample against stored quantised normals"};
  std::string data_dir = bench::dataDir();
  std::vector<std::string> names = {"engine", "aneurism", "boston_teapot", "cthead", "chest_ct_lidc", "mrbrain"};
  int repeats = 5;
  app.add_option("--data", data_dir, "shared data folder (env KEYLIGHT_DATA_DIR)");
  app.add_option("--volumes", names, "volume names")->delimiter(',');
  app.add_option("--repeats", repeats, "timed passes (median)")->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);
  tbb::global_control serial(tbb::global_control::max_allowed_parallelism, 1);  // per-sample time, one core

  for (const std::string& name : names) {
    const Volume volume = readVolume(bench::findSharedVolume(data_dir, name));
    const TransferFunction tf = loadTransferFunction(std::filesystem::path(data_dir) / "tf" / (name + ".json"));
    const ClassifiedVolume cv = classifyVolume(volume, tf);
    RayCastSettings rs;
    rs.width = rs.height = 512;
    rs.collect_samples = true;
    rs.min_sample_visibility = 1e-4;
    const Camera camera = frameVolume(volume, 30.0, 30.0, 20.0);
    const RenderResult r =
        renderVolume(cv, camera, {{Light{{0.0, 0.0}, 1.0, LightRole::Key}, nullptr}}, rs, LightingSettings{});
    const std::vector<ViewSample>& samples = r.samples->samples;
    std::vector<glm::vec3> points(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i)
      points[i] = glm::vec3((glm::dvec3(samples[i].position) - cv.origin) / cv.spacing);
    const glm::vec3 inv_spacing(1.0 / cv.spacing);

    nlohmann::json row = {{"volume", name}, {"visible_samples", samples.size()}};
    dispatchScalarType(volume.source_type, [&](auto tag) {
      using T = decltype(tag);
      const GridView<T> grid = cv.grid<T>();
      const auto t_q = Clock::now();
      const QuantisedGradients q = quantise<T>(cv);
      row["quantise_s"] = std::chrono::duration<double>(Clock::now() - t_q).count();
      std::vector<double> on_the_fly, stored;
      std::vector<glm::vec3> exact(points.size()), coded(points.size());
      for (int rep = 0; rep < repeats; ++rep) {
        auto t = Clock::now();
        for (std::size_t i = 0; i < points.size(); ++i) {
          const glm::vec4 vg = sampleValueGradient(grid, points[i]);
          exact[i] = glm::vec3(vg.y, vg.z, vg.w) * inv_spacing;
        }
        on_the_fly.push_back(std::chrono::duration<double>(Clock::now() - t).count());
        t = Clock::now();
        for (std::size_t i = 0; i < points.size(); ++i) coded[i] = quantisedGradientAt(q, cv.dims, points[i]);
        stored.push_back(std::chrono::duration<double>(Clock::now() - t).count());
      }
      const double n = static_cast<double>(std::max<std::size_t>(points.size(), 1));
      row["on_the_fly_ns_per_sample"] = bench::median(on_the_fly) / n * 1e9;
      row["quantised_ns_per_sample"] = bench::median(stored) / n * 1e9;
      row["bytes_per_voxel"] = {{"samples", scalarTypeSize(volume.source_type)}, {"quantised_normals", 3}};
      // The diffuse term's error per pixel: the visibility-weighted mean of
      // |max(0, n_q . l) - max(0, n . l)| over each pixel's samples, for the headlight and an
      // oblique light, in 8-bit levels of a fully lit white surface.
      const EyeFrame frame = eyeFrame(normalizedCamera(camera));
      for (const auto& [label, lonlat] :
           {std::pair{"headlight", LonLat{0.0, 0.0}}, std::pair{"oblique", LonLat{2.36, 0.79}}}) {
        const glm::vec3 l = glm::vec3(worldFromEye(frame, eyeVectorFromLonLat(lonlat)));
        std::vector<double> pixel_error;
        for (const PixelComposite& px : r.samples->pixels) {
          double err = 0.0, weight = 0.0;
          for (std::uint32_t s = px.first_sample; s < px.first_sample + px.sample_count; ++s) {
            const float me = glm::length(exact[s]), mq = glm::length(coded[s]);
            const float de = me > 0.0f ? std::max(0.0f, glm::dot(-exact[s] / me, l)) : 1.0f;
            const float dq = mq > 0.0f ? std::max(0.0f, glm::dot(-coded[s] / mq, l)) : 1.0f;
            err += samples[s].visibility * std::abs(dq - de);
            weight += samples[s].visibility;
          }
          if (weight > 0.0) pixel_error.push_back(255.0 * err);
        }
        std::sort(pixel_error.begin(), pixel_error.end());
        row[label] = {
            {"mean_levels", pixel_error.empty()
                                ? 0.0
                                : std::accumulate(pixel_error.begin(), pixel_error.end(), 0.0) / pixel_error.size()},
            {"p99_levels", pixel_error.empty() ? 0.0 : pixel_error[pixel_error.size() * 99 / 100]},
            {"max_levels", pixel_error.empty() ? 0.0 : pixel_error.back()}};
      }
    });
    std::printf("%s\n", row.dump().c_str());
    std::fflush(stdout);
  }
  return 0;
}

int main(int argc, char** argv) { return keylight::bench::guardedMain(argc, argv, runBenchmark); }
