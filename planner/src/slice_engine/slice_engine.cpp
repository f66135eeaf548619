#include <keylight/planner/simplified_evaluator.h>
#include <keylight/planner/slice_engine.h>

#include "slice_engine/opencl_engine.h"

#include <tbb/parallel_for.h>

#include <atomic>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace keylight {
namespace {

class CpuPreparedSlice final : public PreparedSlice {
 public:
  explicit CpuPreparedSlice(const SimplifiedEvaluator& view) : view_(view) {}
  void evaluate(std::span<const LonLat> directions, std::span<KeyLightTerms> out,
                const SliceProgress& progress) override {
    if (out.size() != directions.size())
      throw std::invalid_argument("PreparedSlice::evaluate: one output per direction");
    std::atomic<int> done{0};
    tbb::parallel_for(std::size_t{0}, directions.size(), [&](std::size_t i) {
      out[i] = view_.evaluate(directions[i]);
      const int n = done += 1;
      if (progress) progress(n);
    });
  }

 private:
  const SimplifiedEvaluator& view_;
};

class CpuSliceEngine final : public SliceEngine {
 public:
  std::string description() const override { return "cpu"; }
  std::unique_ptr<PreparedSlice> prepare(const SimplifiedEvaluator& view) const override {
    return std::make_unique<CpuPreparedSlice>(view);
  }
};

}  // namespace

std::vector<std::vector<float>> SliceEngine::shadingIlluminance(const ExtinctionGrid& extinction,
                                                                std::span<const glm::dvec3> to_lights, double aperture,
                                                                double offset_cells,
                                                                std::span<const ViewSample> samples) const {
  std::vector<std::vector<float>> ill(to_lights.size());
  tbb::parallel_for(std::size_t{0}, to_lights.size(), [&](std::size_t d) {
    ill[d] = sweepShadingIlluminance(extinction, to_lights[d], aperture, offset_cells, samples);
  });
  return ill;
}

SliceDevice parseSliceDevice(std::string_view text) {
  if (text == "auto") return {SliceDevice::Kind::Auto, -1};
  if (text == "cpu") return {SliceDevice::Kind::Cpu, -1};
  if (text == "opencl") return {SliceDevice::Kind::OpenCl, -1};
  constexpr std::string_view prefix = "opencl:";
  if (text.substr(0, prefix.size()) == prefix) {
    const std::string_view digits = text.substr(prefix.size());
    int index = -1;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
    if (error == std::errc() && end == digits.data() + digits.size() && !digits.empty() && index >= 0)
      return {SliceDevice::Kind::OpenCl, index};
  }
  throw std::invalid_argument("device '" + std::string(text) +
                              "': expected auto, cpu, opencl or opencl:N (N from keylight info --devices)");
}

std::string sliceDeviceName(const SliceDevice& device) {
  switch (device.kind) {
    case SliceDevice::Kind::Auto:
      return "auto";
    case SliceDevice::Kind::Cpu:
      return "cpu";
    case SliceDevice::Kind::OpenCl:
      return device.index < 0 ? "opencl" : "opencl:" + std::to_string(device.index);
  }
  return "auto";
}

int firstOpenClGpu(const std::vector<OpenClDeviceInfo>& devices) {
  for (const OpenClDeviceInfo& d : devices)
    if (d.gpu && d.fp64) return d.index;
  return -1;
}

const SliceEngine& cpuSliceEngine() {
  static const CpuSliceEngine engine;
  return engine;
}

std::shared_ptr<const SliceEngine> makeSliceEngine(const SliceDevice& device) {
  // The CPU engine is a process-wide object; the shared pointer does not own it.
  const std::shared_ptr<const SliceEngine> cpu(&cpuSliceEngine(), [](const SliceEngine*) {});
  switch (device.kind) {
    case SliceDevice::Kind::Cpu:
      return cpu;
    case SliceDevice::Kind::OpenCl:
      return openClSliceEngine(device.index);
    case SliceDevice::Kind::Auto: {
      const int gpu = firstOpenClGpu(openClDevices());
      return gpu >= 0 ? openClSliceEngine(gpu) : cpu;
    }
  }
  return cpu;
}

std::string openClCacheFolder() {
  namespace fs = std::filesystem;
  if (const char* dir = std::getenv("KEYLIGHT_CACHE_DIR"); dir && *dir) return (fs::path(dir) / "opencl").string();
  if (const char* dir = std::getenv("XDG_CACHE_HOME"); dir && *dir)
    return (fs::path(dir) / "keylight" / "opencl").string();
  if (const char* home = std::getenv("HOME"); home && *home)
    return (fs::path(home) / ".cache" / "keylight" / "opencl").string();
  return {};
}

}  // namespace keylight
