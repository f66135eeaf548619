// The slice engine: its device names, and the OpenCL backend against the CPU backend on
// the same views (PoCL's CPU device here; any OpenCL device with double precision
// elsewhere). In a build with OpenCL these tests need a device: they fail, not skip,
// without one, so that CI runs them (scripts/install-deps.sh installs PoCL).

#include <keylight/planner/key_search.h>
#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/slice_engine.h>
#include <keylight/render/classified_volume.h>
#include <keylight/render/light_volume.h>
#include <keylight/render/scene.h>
#include <keylight/render/transfer_function.h>
#include <keylight/render/volume_io.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "analytic_scenes.h"
#include "test_data.h"

namespace keylight {
namespace {

TEST(SliceDevice, ParsesTheDeviceNamesAndRefusesOthers) {
  EXPECT_EQ(parseSliceDevice("cpu").kind, SliceDevice::Kind::Cpu);
  EXPECT_EQ(parseSliceDevice("auto").kind, SliceDevice::Kind::Auto);
  EXPECT_EQ(parseSliceDevice("opencl").kind, SliceDevice::Kind::OpenCl);
  EXPECT_EQ(parseSliceDevice("opencl").index, -1);
  EXPECT_EQ(parseSliceDevice("opencl:3").index, 3);
  for (const char* bad : {"", "gpu", "opencl:", "opencl:-1", "opencl:1x", "OpenCL", "cpu:0"})
    EXPECT_THROW(parseSliceDevice(bad), std::invalid_argument) << bad;
  for (const char* name : {"auto", "cpu", "opencl", "opencl:2"})
    EXPECT_EQ(sliceDeviceName(parseSliceDevice(name)), name);
}

TEST(SliceDevice, AnAbsentDeviceIsOneLineNotACrash) {
  try {
    makeSliceEngine({SliceDevice::Kind::OpenCl, 999});
    FAIL() << "opencl:999 accepted";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find("opencl"), std::string::npos) << what;
  }
  EXPECT_EQ(makeSliceEngine({SliceDevice::Kind::Cpu, -1})->description(), "cpu");
}

TEST(SliceDevice, TheProgramCacheFollowsTheEnvironment) {
  // The two variables as the test found them, put back at the end.
  std::vector<std::pair<const char*, std::optional<std::string>>> saved;
  for (const char* name : {"KEYLIGHT_CACHE_DIR", "XDG_CACHE_HOME"}) {
    const char* value = std::getenv(name);
    saved.emplace_back(name, value ? std::optional<std::string>(value) : std::nullopt);
  }
  ::setenv("KEYLIGHT_CACHE_DIR", "/tmp/keylight-cache-test", 1);
  EXPECT_EQ(openClCacheFolder(), "/tmp/keylight-cache-test/opencl");
  ::unsetenv("KEYLIGHT_CACHE_DIR");
  ::setenv("XDG_CACHE_HOME", "/tmp/xdg", 1);
  EXPECT_EQ(openClCacheFolder(), "/tmp/xdg/keylight/opencl");
  for (const auto& [name, value] : saved)
    if (value)
      ::setenv(name, value->c_str(), 1);
    else
      ::unsetenv(name);
}

// The sphere over a plane, seen obliquely: shadows, contours and (with a translucent
// shell) aerial layers, so that every term of the slice is exercised.
struct SliceScene {
  Volume volume;
  ClassifiedVolume classified;
  ExtinctionGrid grid;
  ViewContext view;
  explicit SliceScene(double opacity)
      : volume(test::sphereAbovePlane({64, 64, 48}, {32.0, 32.0, 26.0}, 8.0, 8.0)),
        classified(classifyVolume(volume, test::stepTransferFunction(opacity))),
        grid(buildExtinctionGrid(classified, 64)),
        view(makeViewContext(classified, test::obliqueShadowSceneCamera(), ViewContextSettings{96, 96, 0.5, 1.5})) {}
};

std::shared_ptr<const SliceEngine> openClEngineForTests() {
  if (!builtWithOpenCl()) return nullptr;
  // No device in a build with OpenCL is a failure: the install script installs PoCL.
  EXPECT_FALSE(openClDevices().empty()) << "built with OpenCL but no OpenCL device (install pocl-opencl-icd)";
  if (openClDevices().empty()) return nullptr;
  return makeSliceEngine({SliceDevice::Kind::OpenCl, -1});
}

// |a - b| <= 1e-4 |b| (and 1e-12 absolute, for terms that are 0 on one side by rounding).
void expectClose(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-4 * std::abs(b) + 1e-12) << what << ": " << a << " against " << b;
}

void expectSameSlice(const KeySlice& gpu, const KeySlice& cpu) {
  ASSERT_EQ(gpu.terms.size(), cpu.terms.size());
  int with_pairs = 0;
  for (std::size_t i = 0; i < cpu.terms.size(); ++i) {
    const KeyLightTerms &g = gpu.terms[i], &c = cpu.terms[i];
    const std::string at = "node " + std::to_string(i);
    expectClose(g.key, c.key, at + " key");
    expectClose(g.local, c.local, at + " local");
    expectClose(g.shadow, c.shadow, at + " shadow");
    expectClose(g.aerial, c.aerial, at + " aerial");
    EXPECT_EQ(g.shadow_pairs, c.shadow_pairs) << at;
    EXPECT_EQ(g.aerial_pixels, c.aerial_pixels) << at;
    with_pairs += c.shadow_pairs > 0;
  }
  EXPECT_GT(with_pairs, static_cast<int>(cpu.terms.size()) / 4);  // the shadow term is exercised
  EXPECT_EQ(gpu.best, cpu.best);
}

TEST(SliceEngine, OpenClSlicesEqualTheCpuSlicesAtEveryNode) {
  const auto engine = openClEngineForTests();
  if (!engine) return;
  EXPECT_EQ(engine->description().rfind("opencl: ", 0), 0u) << engine->description();
  for (const double opacity : {0.95, 0.3}) {  // opaque, then translucent (aerial layers)
    const SliceScene scene(opacity);
    const LightingModel model{&scene.grid, std::numbers::pi / 3, 2.0};
    const SphericalGrid grid = keyLightGrid(5);
    for (const KeyObjectiveOptions& options : {KeyObjectiveOptions::defaults(), KeyObjectiveOptions::literal()}) {
      KeySearchSettings cpu_settings, gpu_settings;
      gpu_settings.slice_engine = engine.get();
      const BasisIlluminance basis = basisIlluminance(scene.view, model);
      const KeySlice cpu =
          searchKeyLight(scene.view, model, grid, options, SearchMode::Simplified, cpu_settings, {}, &basis);
      const KeySlice gpu =
          searchKeyLight(scene.view, model, grid, options, SearchMode::Simplified, gpu_settings, {}, &basis);
      SCOPED_TRACE("opacity " + std::to_string(opacity));
      expectSameSlice(gpu, cpu);
    }
  }
}

// The same on a shared CT volume at the planner's view (128^2) and basis resolution: the
// whole n = 6 slice, every node within 1e-4, the same pair counts and the same optimum.
TEST(SliceEngine, OpenClSlicesEqualTheCpuSlicesOnTheEngineCt) {
  const std::filesystem::path data = test::dataDir();
  if (!std::filesystem::exists(data / "engine_256x256x110_uint8.nrrd"))
    GTEST_SKIP() << "no engine data set under " << data;
  const auto engine = openClEngineForTests();
  if (!engine) return;
  const Volume volume = readVolume(data / "engine_256x256x110_uint8.nrrd");
  const ClassifiedVolume cv = classifyVolume(volume, loadTransferFunction(data / "tf/engine.json"));
  const ExtinctionGrid grid = buildExtinctionGrid(cv, 64);
  const ViewContext view = makeViewContext(cv, frameVolume(volume, 30.0, 25.0, 30.0), ViewContextSettings{128, 128});
  const LightingModel model{&grid, std::numbers::pi / 3, 2.0};
  const BasisIlluminance basis = basisIlluminance(view, model);
  KeySearchSettings cpu_settings, gpu_settings;
  gpu_settings.slice_engine = engine.get();
  const SphericalGrid key_grid = keyLightGrid(6);
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  const KeySlice cpu = searchKeyLight(view, model, key_grid, options, SearchMode::Simplified, cpu_settings, {}, &basis);
  const KeySlice gpu = searchKeyLight(view, model, key_grid, options, SearchMode::Simplified, gpu_settings, {}, &basis);
  expectSameSlice(gpu, cpu);
}

// The light sweeps on the device (SliceEngine::shadingIlluminance) against the CPU's
// sweepShadingIlluminance at every sample of the view: every sweep axis in both
// directions, oblique and near-axis lights, a hard shadow (aperture 0), the render cone
// and the basis cone, on the grid of the volume's own size and on a coarser, anisotropic
// one. The device runs the same float operations in the same order, so the values are
// the same floats (all of them on PoCL); the bounds leave room for a device that flushes
// denormal floats to zero: 1e-6 of Ill (a four-thousandth of an 8-bit level) at most, and
// 99.9 % of the samples bit for bit.
TEST(SliceEngine, OpenClLightSweepsEqualTheCpuSweeps) {
  const auto engine = openClEngineForTests();
  if (!engine) return;
  const std::vector<glm::dvec3> lights = {{1.0, 0.3, 0.2}, {-1.0, 0.2, -0.4}, {0.2, 1.0, 0.4}, {0.3, -1.0, 0.1},
                                          {0.3, 0.1, 1.0}, {-0.2, 0.4, -1.0}, {1.0, 1.0, 1.0}, {-0.7, 0.5, -0.5},
                                          {0.0, 0.0, 1.0}, {1.0, 0.0, 0.0}};
  for (const double opacity : {0.95, 0.3}) {
    const SliceScene scene(opacity);
    const ExtinctionGrid coarse = buildExtinctionGrid(scene.classified, 40);
    for (const ExtinctionGrid* grid : {&scene.grid, &coarse})
      for (const double aperture : {0.0, std::numbers::pi / 3, std::numbers::pi / 2}) {
        const auto device = engine->shadingIlluminance(*grid, lights, aperture, 2.0, scene.view.samples.samples);
        ASSERT_EQ(device.size(), lights.size());
        for (std::size_t d = 0; d < lights.size(); ++d) {
          const std::vector<float> cpu =
              sweepShadingIlluminance(*grid, lights[d], aperture, 2.0, scene.view.samples.samples);
          ASSERT_EQ(device[d].size(), cpu.size());
          double largest = 0.0, shadowed = 0.0;
          std::size_t equal = 0;
          for (std::size_t i = 0; i < cpu.size(); ++i) {
            largest = std::max(largest, static_cast<double>(std::abs(device[d][i] - cpu[i])));
            equal += device[d][i] == cpu[i];
            shadowed = std::max(shadowed, 1.0 - cpu[i]);
          }
          SCOPED_TRACE("opacity " + std::to_string(opacity) + ", grid " + std::to_string(grid->dims.x) + ", aperture " +
                       std::to_string(aperture) + ", light " + std::to_string(d));
          EXPECT_LE(largest, 1e-6);
          EXPECT_GE(static_cast<double>(equal), 0.999 * static_cast<double>(cpu.size()));  // the same floats
          EXPECT_GT(shadowed, 0.1);  // the light is attenuated somewhere: the sweep is exercised
        }
      }
  }
}

// The accurate planner, whose every candidate is a light volume, and the simplified one's
// basis and accurate check, with their light sweeps on the device: the same slices as on
// the CPU, node for node, and the same key.
TEST(SliceEngine, PlannersWithTheirLightSweepsOnOpenClMatchTheCpu) {
  const auto engine = openClEngineForTests();
  if (!engine) return;
  const SliceScene scene(0.95);
  const LightingModel cpu_model{&scene.grid, std::numbers::pi / 3, 2.0};
  LightingModel device_model = cpu_model;
  device_model.engine = engine.get();
  const KeyObjectiveOptions options = KeyObjectiveOptions::defaults();
  const SphericalGrid grid = keyLightGrid(4);
  const KeySearchSettings exhaustive;
  const KeySlice cpu = searchKeyLight(scene.view, cpu_model, grid, options, SearchMode::Accurate, exhaustive);
  const KeySlice device = searchKeyLight(scene.view, device_model, grid, options, SearchMode::Accurate, exhaustive);
  expectSameSlice(device, cpu);

  const BasisIlluminance cpu_basis = basisIlluminance(scene.view, cpu_model);
  const BasisIlluminance device_basis = basisIlluminance(scene.view, device_model);
  for (int k = 0; k < cpu_basis.count(); ++k) {
    ASSERT_EQ(device_basis.ill[k].size(), cpu_basis.ill[k].size());
    for (std::size_t i = 0; i < cpu_basis.ill[k].size(); ++i)
      ASSERT_NEAR(device_basis.ill[k][i], cpu_basis.ill[k][i], 1e-6) << "basis " << k << ", sample " << i;
  }
  KeySearchSettings checked;
  checked.accurate_check = 6;
  const KeySlice cpu_checked =
      searchKeyLight(scene.view, cpu_model, keyLightGrid(5), options, SearchMode::Simplified, checked, {}, &cpu_basis);
  const KeySlice device_checked = searchKeyLight(scene.view, device_model, keyLightGrid(5), options,
                                                 SearchMode::Simplified, checked, {}, &device_basis);
  expectSameSlice(device_checked, cpu_checked);
  ASSERT_EQ(device_checked.accurate_checked.size(), cpu_checked.accurate_checked.size());
  for (std::size_t i = 0; i < cpu_checked.accurate_checked.size(); ++i) {
    EXPECT_EQ(device_checked.accurate_checked[i].first, cpu_checked.accurate_checked[i].first);
    expectClose(device_checked.accurate_checked[i].second.key, cpu_checked.accurate_checked[i].second.key, "check");
  }
}

}  // namespace
}  // namespace keylight
