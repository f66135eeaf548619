// The compact volume representation: samples in their own type (mapped from raw files),
// gradients computed where a sample is needed, extinction from the transfer function,
// the planner's coarser levels, and the memory budget that refuses what cannot fit.

#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/memory_budget.h>
#include <keylight/render/ray_caster.h>
#include <keylight/render/renderer.h>
#include <keylight/render/sampling.h>
#include <keylight/render/volume_io.h>
#include <keylight/render/volume_level.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "analytic_scenes.h"
#include "test_data.h"

namespace keylight {
namespace {
namespace fs = std::filesystem;

// A uint8 volume of noise over a smooth ramp: every voxel differs from its neighbours, so a
// gradient error anywhere shows.
Volume noiseVolume(glm::ivec3 dims, ScalarType type, unsigned seed) {
  Volume v = allocateVolume(dims, type, {0.8, 1.0, 1.7}, {3.0, -2.0, 0.5});
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(0, 60);
  dispatchScalarType(type, [&](auto tag) {
    using T = decltype(tag);
    const std::span<T> s = v.writableSamples<T>();
    for (int z = 0; z < dims.z; ++z)
      for (int y = 0; y < dims.y; ++y)
        for (int x = 0; x < dims.x; ++x) s[v.index(x, y, z)] = static_cast<T>(3 * x + 2 * y + z + noise(rng));
  });
  updateValueRange(v);
  return v;
}

// The reference the representation replaces: a float grid of (value, central-difference
// gradient in world units) per voxel, one-sided at the border, interpolated trilinearly.
std::vector<glm::vec4> storedGradientGrid(const Volume& v) {
  const glm::ivec3 d = v.dims;
  std::vector<glm::vec4> grid(v.voxelCount());
  for (int z = 0; z < d.z; ++z)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x) {
        const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, d.x - 1);
        const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, d.y - 1);
        const int z0 = std::max(z - 1, 0), z1 = std::min(z + 1, d.z - 1);
        const double gx = (double(v.at(x1, y, z)) - v.at(x0, y, z)) / (x1 - x0) / v.spacing.x;
        const double gy = (double(v.at(x, y1, z)) - v.at(x, y0, z)) / (y1 - y0) / v.spacing.y;
        const double gz = (double(v.at(x, y, z1)) - v.at(x, y, z0)) / (z1 - z0) / v.spacing.z;
        grid[v.index(x, y, z)] = glm::vec4(v.at(x, y, z), gx, gy, gz);
      }
  return grid;
}

TEST(VolumeRepresentation, GradientAtSampleTimeEqualsTheStoredCentralDifferences) {
  // Bound: the on-the-fly gradient is the same interpolation of the same differences; only
  // float rounding differs (the spacing divides after interpolating instead of before), so
  // it agrees to a few float ulps of the gradient's scale (here ~60 per voxel): 1e-4.
  for (const ScalarType type : {ScalarType::UInt8, ScalarType::Int16, ScalarType::Float32}) {
    SCOPED_TRACE(scalarTypeName(type));
    const Volume v = noiseVolume({9, 7, 6}, type, 11);
    const std::vector<glm::vec4> stored = storedGradientGrid(v);
    const glm::vec3 inv_spacing(1.0 / v.spacing);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    double worst = 0.0;
    dispatchScalarType(type, [&](auto tag) {
      using T = decltype(tag);
      const GridView<T> grid{v.samplesAs<T>(), v.dims};
      for (int i = 0; i < 4000; ++i) {
        // Every cell, the border cells included, and the far faces exactly.
        glm::vec3 p(u(rng) * 8.0f, u(rng) * 6.0f, u(rng) * 5.0f);
        if (i % 10 == 0) p.x = 8.0f;
        if (i % 10 == 1) p.z = 0.0f;
        const glm::vec4 expected = sampleTrilinear(GridView<glm::vec4>{stored.data(), v.dims}, p);
        const glm::vec4 got = sampleValueGradient(grid, p);
        const glm::vec3 gradient = glm::vec3(got.y, got.z, got.w) * inv_spacing;
        EXPECT_NEAR(got.x, expected.x, 1e-4) << p.x << " " << p.y << " " << p.z;
        EXPECT_NEAR(sampleValue(grid, p), expected.x, 1e-4);
        for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(double(gradient[a]) - expected[a + 1]));
      }
    });
    EXPECT_LT(worst, 1e-4);
  }
}

TEST(VolumeRepresentation, ANativeTypeRendersAsItsFloatCopy) {
  // The ray caster reads uint8 samples in place; the same values held as float must give
  // the same image (the float path is the reference arithmetic).
  const Volume bytes = noiseVolume({24, 20, 18}, ScalarType::UInt8, 5);
  Volume floats = allocateVolume(bytes.dims, ScalarType::Float32, bytes.spacing, bytes.origin);
  for (std::size_t i = 0; i < bytes.voxelCount(); ++i) floats.writableSamples<float>()[i] = bytes.valueAt(i);
  updateValueRange(floats);
  TransferFunction tf;
  tf.color = {{0.0, glm::dvec3(1.0, 0.8, 0.6)}, {200.0, glm::dvec3(0.4, 0.6, 1.0)}};
  tf.opacity = {{0.0, 0.0}, {60.0, 0.0}, {140.0, 0.3}, {200.0, 0.9}};
  Camera camera;
  camera.focal_point = bytes.center();
  camera.position = bytes.center() + glm::dvec3(30.0, -50.0, 40.0);
  camera.view_up = {0.0, 0.0, 1.0};
  RayCastSettings rs;
  rs.width = rs.height = 48;
  const std::vector<Light> rig = {{{135.0 * 3.14159265 / 180.0, 0.6}, 1.0, LightRole::Key}};
  const ClassifiedVolume a = classifyVolume(bytes, tf), b = classifyVolume(floats, tf);
  const RenderResult ra = renderFrame(a, buildExtinctionGrid(a, 16), camera, rig, rs, LightingSettings{});
  const RenderResult rb = renderFrame(b, buildExtinctionGrid(b, 16), camera, rig, rs, LightingSettings{});
  float worst = 0.0f, lit = 0.0f;
  for (std::size_t i = 0; i < ra.rgba.size(); ++i) {
    for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(ra.rgba[i][c] - rb.rgba[i][c]));
    lit = std::max(lit, ra.rgba[i].a);
  }
  EXPECT_GT(lit, 0.5f);  // the scene is not empty
  EXPECT_LT(worst, 1e-5f);
}

TEST(VolumeRepresentation, AClassificationAddsTablesAndMacrocellsOnly) {
  const Volume v = noiseVolume({64, 64, 64}, ScalarType::UInt8, 1);
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(0.5));
  // The samples are shared with the volume, not copied.
  EXPECT_EQ(cv.volume.samples.data(), v.samples.data());
  // 256 extinctions, the 4096-entry table with its range maxima, and 1/64 of a byte a voxel.
  EXPECT_LT(cv.overheadBytes(), std::size_t{1} << 20);
  // The per-value extinction is the transfer table's at that value.
  for (int value : {0, 1, 100, 255})
    EXPECT_EQ(cv.extinctionOf(static_cast<std::uint8_t>(value)), lookupTransfer(cv.transfer, float(value)).w);
}

TEST(VolumeRepresentation, RawFilesAreMappedAndGzipIsDecoded) {
  const fs::path dir = test::scratchDir("representation-io");
  const Volume v = noiseVolume({17, 9, 5}, ScalarType::UInt16, 2);
  writeNrrd(dir / "raw.nrrd", v, ScalarType::UInt16, NrrdEncoding::Raw);
  writeNrrd(dir / "gz.nrrd", v, ScalarType::UInt16, NrrdEncoding::Gzip);
  for (const char* name : {"raw.nrrd", "gz.nrrd"}) {
    SCOPED_TRACE(name);
    const Volume r = readVolume(dir / name);
    ASSERT_EQ(r.source_type, ScalarType::UInt16);
    ASSERT_EQ(r.samples.size(), v.samples.size());
    EXPECT_EQ(0, std::memcmp(r.samples.data(), v.samples.data(), v.samples.size()));
    EXPECT_EQ(r.min_value, v.min_value);
    EXPECT_EQ(r.max_value, v.max_value);
  }
  // Mapped samples are read-only; a copy of the volume shares them. An 8-bit file is
  // always used in place; a 16-bit one when its header's length is even (aligned samples),
  // else copied into an allocation of its own (writable).
  writeNrrd(dir / "bytes.nrrd", noiseVolume({17, 9, 5}, ScalarType::UInt8, 2), ScalarType::UInt8, NrrdEncoding::Raw);
  Volume bytes = readVolume(dir / "bytes.nrrd");
  EXPECT_FALSE(bytes.samples.writable());
  EXPECT_THROW(bytes.writableSamples<std::uint8_t>(), std::logic_error);
  const Volume copy = bytes;
  EXPECT_EQ(copy.samples.data(), bytes.samples.data());
  const Volume words = readVolume(dir / "raw.nrrd");
  const std::size_t header = fs::file_size(dir / "raw.nrrd") - v.samples.size();
  EXPECT_EQ(words.samples.writable(), header % 2 == 1) << "header of " << header << " bytes";
  EXPECT_THROW(words.samplesAs<std::uint8_t>(), std::logic_error);
  fs::remove_all(dir);
}

TEST(VolumeLevel, DimsHalveUntilTheyFit) {
  EXPECT_EQ(levelDims({512, 512, 440}, 256), glm::ivec3(256, 256, 220));
  EXPECT_EQ(levelDims({1024, 1024, 880}, 256), glm::ivec3(256, 256, 220));
  EXPECT_EQ(levelDims({257, 100, 2048}, 256), glm::ivec3(129, 100, 256));
  EXPECT_EQ(levelDims({256, 256, 110}, 256), glm::ivec3(256, 256, 110));
  EXPECT_THROW(levelDims({8, 8, 8}, 1), std::invalid_argument);
}

TEST(VolumeLevel, KeepsTheBoundsAndAveragesALinearFieldExactly) {
  // A tent-weighted mean of a linear field is the field at the node wherever the tent is
  // whole (away from the border): the level of a ramp is the ramp.
  const Volume v = test::makeVolume({41, 33, 29}, {1.0, 0.5, 2.0}, [](const glm::dvec3& p) {
    return static_cast<float>(2.0 * p.x - 3.0 * p.y + 0.5 * p.z);
  });
  const Volume level = resampleVolume(v, {21, 17, 15});
  EXPECT_EQ(level.source_type, ScalarType::Float32);
  EXPECT_EQ(level.boundsMin(), v.boundsMin());
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(level.boundsMax()[a], v.boundsMax()[a], 1e-12);
  for (int z = 1; z < 14; ++z)
    for (int y = 1; y < 16; ++y)
      for (int x = 1; x < 20; ++x) {
        const glm::dvec3 p = level.origin + glm::dvec3(x, y, z) * level.spacing;
        ASSERT_NEAR(level.at(x, y, z), 2.0 * p.x - 3.0 * p.y + 0.5 * p.z, 1e-3) << x << " " << y << " " << z;
      }
  // The level of a volume that already fits is the volume itself.
  EXPECT_EQ(volumeLevel(v, 64).samples.data(), v.samples.data());
}

TEST(VolumeLevel, IntegerLevelsRoundTheMeanAndDoNotDependOnThreads) {
  const Volume v = noiseVolume({50, 40, 30}, ScalarType::UInt8, 9);
  const Volume level = resampleVolume(v, {25, 20, 15});
  EXPECT_EQ(level.source_type, ScalarType::UInt8);
  // Node (10, 10, 10) sits on voxel (20.42, 20.53, 20.71): its value is a mean of voxels
  // around there, so it lies within their range.
  float lo = 1e9f, hi = -1e9f;
  for (int z = 18; z <= 23; ++z)
    for (int y = 18; y <= 23; ++y)
      for (int x = 18; x <= 23; ++x) lo = std::min(lo, v.at(x, y, z)), hi = std::max(hi, v.at(x, y, z));
  EXPECT_GE(level.at(10, 10, 10), lo);
  EXPECT_LE(level.at(10, 10, 10), hi);
  Volume one_thread;
  {
    tbb::global_control serial(tbb::global_control::max_allowed_parallelism, 1);
    one_thread = resampleVolume(v, {25, 20, 15});
  }
  EXPECT_EQ(0, std::memcmp(one_thread.samples.data(), level.samples.data(), level.samples.size()));
}

TEST(MemoryBudget, EstimatesMatchTheAllocations) {
  const Volume v = noiseVolume({40, 30, 20}, ScalarType::UInt8, 4);
  const ClassifiedVolume cv = classifyVolume(v, test::stepTransferFunction(0.5));
  for (int resolution : {8, 16, 64}) {
    const ExtinctionGrid grid = buildExtinctionGrid(cv, resolution);
    std::size_t grid_bytes = 0;
    for (const auto& axis : grid.tau_by_axis) grid_bytes += axis.size() * sizeof(float);
    EXPECT_EQ(extinctionGridBytes(v.dims, resolution), grid_bytes);
    const LightVolume lv = buildLightVolume(grid, glm::normalize(glm::dvec3(1.0, 2.0, 3.0)), 1.0);
    EXPECT_EQ(lightVolumeBytes(v.dims, resolution), lv.ill.size() * sizeof(float));
  }
  // A grid for lights that sweep along y keeps that copy of tau only, and refuses others.
  const ExtinctionGrid along_y = buildExtinctionGrid(cv, 16, {false, true, false});
  EXPECT_TRUE(along_y.tau_by_axis[0].empty());
  EXPECT_TRUE(along_y.tau_by_axis[2].empty());
  EXPECT_EQ(along_y.tau_by_axis[1], buildExtinctionGrid(cv, 16).tau_by_axis[1]);
  EXPECT_EQ(lightSweepAxis({0.1, -0.9, 0.3}), 1);
  EXPECT_NO_THROW(buildLightVolume(along_y, {0.1, -0.9, 0.3}, 1.0));
  EXPECT_THROW(buildLightVolume(along_y, {0.9, 0.1, 0.3}, 1.0), std::invalid_argument);
  RayCastSettings rs;
  rs.width = 30;
  rs.height = 20;
  const RenderResult r =
      renderVolume(cv, frameVolume(v), {{lightPreset("headlight")[0], nullptr}}, rs, LightingSettings{});
  const std::size_t buffers =
      r.rgba.size() * sizeof(glm::vec4) + r.normal.size() * sizeof(glm::vec3) +
      (r.depth.size() + r.illuminance.size() + r.ratio.size() + r.opacity.size()) * sizeof(float);
  EXPECT_GE(frameBufferBytes(30, 20), buffers);
  EXPECT_LE(frameBufferBytes(30, 20), buffers + 30 * 20 * 6);  // plus the 8-bit image and its encoder's copy
}

TEST(MemoryBudget, ARefusalNamesTheNeedTheLimitAndTheHint) {
  MemoryEstimate need;
  need.add("volume samples", std::size_t{3} << 30).add("light volumes", std::size_t{64} << 20).add("image", 1000);
  try {
    checkMemory("scene.json", need, "lower the light-volume resolution",
                MemoryLimit{std::size_t{1} << 30, "MemAvailable"});
    FAIL() << "no refusal";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("scene.json: needs 3.06 GiB of memory (volume samples 3.00 GiB, light volumes 64.0 MiB", 0), 0u)
        << m;
    EXPECT_NE(m.find("MemAvailable allows 1.00 GiB"), std::string::npos) << m;
    EXPECT_NE(m.find("lower the light-volume resolution"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos);
  }
  EXPECT_NO_THROW(checkMemory("scene.json", need, "", MemoryLimit{std::size_t{4} << 30, "cgroup memory.max"}));
}

TEST(MemoryBudget, TheEnvironmentLimitBindsAndAGzipVolumeIsRefusedBeforeDecoding) {
  const fs::path dir = test::scratchDir("representation-budget");
  writeNrrd(dir / "gz.nrrd", noiseVolume({64, 64, 64}, ScalarType::UInt8, 6), ScalarType::UInt8, NrrdEncoding::Gzip);
  ::setenv("KEYLIGHT_MEMORY_LIMIT", "100K", 1);
  const MemoryLimit limit = memoryLimit();
  EXPECT_EQ(limit.bytes, std::size_t{100} << 10);
  EXPECT_EQ(limit.source, "KEYLIGHT_MEMORY_LIMIT");
  try {
    (void)readVolume(dir / "gz.nrrd");
    FAIL() << "a 256 KiB volume was decoded under a 100 KiB limit";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind((dir / "gz.nrrd").string() + ": needs 256 KiB of memory", 0), 0u) << m;
    EXPECT_NE(m.find("KEYLIGHT_MEMORY_LIMIT allows 100 KiB"), std::string::npos) << m;
  }
  ::setenv("KEYLIGHT_MEMORY_LIMIT", "1G", 1);
  EXPECT_NO_THROW((void)readVolume(dir / "gz.nrrd"));
  ::setenv("KEYLIGHT_MEMORY_LIMIT", "lots", 1);
  EXPECT_THROW((void)memoryLimit(), std::runtime_error);
  ::unsetenv("KEYLIGHT_MEMORY_LIMIT");
  // Without the variable the limit is the machine's: known, and more than this test needs.
  EXPECT_GT(memoryLimit().bytes, std::size_t{1} << 20);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace keylight
