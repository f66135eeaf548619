#pragma once
// The slice engine: the simplified key objective (section 5) at many directions of one
// view, behind one interface with two backends, so that the key search (searchKeyLight,
// hence planView and the animation's slices) runs unchanged on either.
//
// - CPU: SimplifiedEvaluator::evaluate() per direction, the directions side by side on
//   the thread pool.
// - OpenCL: one work-item per direction on an OpenCL device (a GPU, or PoCL's CPU
//   device), the per-element math from objective_math.h, which the CPU backend's kernels
//   call too. Its sums run in the CPU's order, so its terms differ from the CPU's only
//   where a math function rounds its last bit differently;
//   tests/planner/test_slice_engine.cpp holds them to 1e-4 relative at every node.
//
// A device that is absent, a device without double precision, or a build without OpenCL
// is a std::runtime_error with one line, never a crash.

#include <keylight/camera_paths/camera.h>
#include <keylight/planner/key_objective.h>
#include <keylight/render/light_volume.h>

#include <glm/glm.hpp>

#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace keylight {

class SimplifiedEvaluator;

// Which backend computes the slices: `--device cpu`, `--device opencl[:N]` (N the index
// in openClDevices(), default the first GPU, else the first device), or `auto` (the
// first OpenCL GPU with double precision when there is one, else the CPU).
struct SliceDevice {
  enum class Kind { Auto, Cpu, OpenCl };
  Kind kind = Kind::Auto;
  int index = -1;  // OpenCl: the device's index; -1: the first GPU, else the first device
};
// Parses "auto", "cpu", "opencl", "opencl:N"; throws std::invalid_argument naming the text.
SliceDevice parseSliceDevice(std::string_view text);
std::string sliceDeviceName(const SliceDevice& device);

// What OpenCL sees (empty in a build without OpenCL or when no platform is installed).
struct OpenClDeviceInfo {
  int index = 0;
  std::string platform, name, version, driver;
  bool gpu = false;
  bool fp64 = false;  // double precision, which the kernels need
  int compute_units = 0;
  unsigned long long global_memory_bytes = 0;
};
std::vector<OpenClDeviceInfo> openClDevices();
bool builtWithOpenCl();
// The device `auto` and a bare `opencl` prefer: the first GPU with double precision; -1
// when there is none.
int firstOpenClGpu(const std::vector<OpenClDeviceInfo>& devices);

// Called with the number of directions finished so far (may be called from worker
// threads).
using SliceProgress = std::function<void(int)>;

// One view's tables on a backend (uploaded once), evaluated at any number of directions.
class PreparedSlice {
 public:
  virtual ~PreparedSlice() = default;
  // out[i] = the terms at directions[i]; the same for any thread count.
  virtual void evaluate(std::span<const LonLat> directions, std::span<KeyLightTerms> out,
                        const SliceProgress& progress = {}) = 0;
};

class SliceEngine {
 public:
  virtual ~SliceEngine() = default;
  // "cpu", or "opencl: PLATFORM / DEVICE".
  virtual std::string description() const = 0;
  // The evaluator must outlive the prepared slice.
  virtual std::unique_ptr<PreparedSlice> prepare(const SimplifiedEvaluator& view) const = 0;
  // The light sweeps of the planner (its basis light volumes, the accurate check's and the
  // accurate planner's): out[d] = sweepShadingIlluminance(extinction, to_lights[d],
  // aperture, offset_cells, samples) (render/light_volume.h). The CPU backend computes
  // exactly that, the directions side by side on the thread pool; the OpenCL backend
  // sweeps each light volume on the device with the same arithmetic
  // (render/light_sweep_math.h, render/cone_sweep.h), its values equal to the CPU's but
  // for the last bit of a float where the device's compiler rounds a constant or a
  // division differently (tests/planner/test_slice_engine.cpp).
  virtual std::vector<std::vector<float>> shadingIlluminance(const ExtinctionGrid& extinction,
                                                             std::span<const glm::dvec3> to_lights, double aperture,
                                                             double offset_cells,
                                                             std::span<const ViewSample> samples) const;
};

// The CPU backend (stateless; one instance serves every search).
const SliceEngine& cpuSliceEngine();
// The backend for `device`: the OpenCL program is built once per device per process
// (and its binary cached on disk, openClCacheFolder()). Throws std::runtime_error with
// one line when the device cannot be used.
std::shared_ptr<const SliceEngine> makeSliceEngine(const SliceDevice& device);
// Where compiled OpenCL programs are kept: $KEYLIGHT_CACHE_DIR, else
// $XDG_CACHE_HOME/keylight, else ~/.cache/keylight; then opencl/. Empty: no cache.
std::string openClCacheFolder();

}  // namespace keylight
