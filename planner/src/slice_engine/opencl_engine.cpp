// The OpenCL backend of the slice engine: the program (objective_math.h,
// key_slice_layout.h and key_slice.cl: the key slice, one work-item per direction;
// render's light_sweep_math.h and light_sweep.cl: the light sweeps, one work-item per
// node of a slice, then per sample), embedded at build time, built once per device per
// process, its binary cached on disk. The host calls only
// the OpenCL 1.2 API, which is OpenCL 3.0's core (everything newer is optional there), so
// that it runs on every 3.0 runtime and on the 1.2 ones still in use.
#define CL_HPP_TARGET_OPENCL_VERSION 120
#define CL_HPP_MINIMUM_OPENCL_VERSION 120
#define CL_HPP_ENABLE_EXCEPTIONS
#include <CL/opencl.hpp>

#include <keylight/planner/simplified_evaluator.h>
#include <keylight/render/atomic_file.h>
#include <keylight/render/cone_sweep.h>

#include "slice_engine/key_slice_layout.h"
#include "slice_engine/key_slice_source.h"
#include "slice_engine/opencl_engine.h"
#include "slice_engine/slice_tables.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace keylight {
namespace {

namespace fs = std::filesystem;

// "-cl-std=CL1.2": the kernels use nothing newer, and every OpenCL 3.0 device accepts it.
// No -cl-mad-enable or fast-math flag: the program rounds as the C++ code does.
constexpr const char* kBuildOptions = "-cl-std=CL1.2";

struct DeviceEntry {
  cl::Platform platform;
  cl::Device device;
  OpenClDeviceInfo info;
};

std::vector<DeviceEntry> enumerateDevices() {
  std::vector<DeviceEntry> out;
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error&) {
    return out;  // no ICD or no platform: nothing to list
  }
  for (const cl::Platform& p : platforms) {
    std::vector<cl::Device> devices;
    try {
      p.getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      continue;
    }
    for (const cl::Device& d : devices) {
      DeviceEntry e{p, d, {}};
      e.info.index = static_cast<int>(out.size());
      e.info.platform = p.getInfo<CL_PLATFORM_NAME>();
      e.info.name = d.getInfo<CL_DEVICE_NAME>();
      e.info.version = d.getInfo<CL_DEVICE_VERSION>();
      e.info.driver = d.getInfo<CL_DRIVER_VERSION>();
      e.info.gpu = (d.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_GPU) != 0;
      e.info.fp64 = d.getInfo<CL_DEVICE_DOUBLE_FP_CONFIG>() != 0;
      e.info.compute_units = static_cast<int>(d.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>());
      e.info.global_memory_bytes = d.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      for (std::string* s : {&e.info.platform, &e.info.name, &e.info.version, &e.info.driver})
        s->erase(std::find(s->begin(), s->end(), '\0'), s->end());
      out.push_back(std::move(e));
    }
  }
  return out;
}

std::string clFailure(const cl::Error& e) {
  return std::string("OpenCL: ") + e.what() + " failed (error " + std::to_string(e.err()) + ")";
}

std::uint64_t fnv1a(std::uint64_t h, const std::string& s) {
  for (const unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return (h ^ 0xffu) * 1099511628211ull;  // a separator, so that concatenations differ
}

// The cached binary's file for this device, source and options (empty: no cache).
fs::path cachedBinaryPath(const OpenClDeviceInfo& info, const std::string& source) {
  const std::string folder = openClCacheFolder();
  if (folder.empty()) return {};
  std::uint64_t h = 14695981039346656037ull;
  for (const std::string* s : {&source, &info.platform, &info.name, &info.version, &info.driver}) h = fnv1a(h, *s);
  h = fnv1a(h, kBuildOptions);
  char name[32];
  std::snprintf(name, sizeof name, "%016llx.bin", static_cast<unsigned long long>(h));
  return fs::path(folder) / name;
}

std::string firstLines(const std::string& log, std::size_t max_chars) {
  std::string s = log.substr(0, max_chars);
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

cl::Program buildFromBinary(const cl::Context& context, const cl::Device& device, const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) return {};
  try {
    cl::Program program(context, {device}, cl::Program::Binaries{bytes});
    program.build({device}, kBuildOptions);
    return program;
  } catch (const cl::Error&) {
    return {};  // stale or foreign binary: build from source instead
  }
}

void saveBinary(const cl::Program& program, const fs::path& file) {
  try {
    const std::vector<std::vector<unsigned char>> binaries = program.getInfo<CL_PROGRAM_BINARIES>();
    if (binaries.size() != 1 || binaries[0].empty()) return;
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    if (ec) return;
    writeFileAtomically(file, [&](const fs::path& tmp) {
      std::ofstream out(tmp, std::ios::binary);
      out.write(reinterpret_cast<const char*>(binaries[0].data()), static_cast<std::streamsize>(binaries[0].size()));
      if (!out) throw std::runtime_error(tmp.string() + ": cannot write");
    });
  } catch (const std::exception&) {
    // A cache that cannot be written costs the next run a build, nothing else.
  }
}

cl::Program buildProgram(const cl::Context& context, const DeviceEntry& entry) {
  const std::string source = keySliceProgramSource();
  const fs::path cached = cachedBinaryPath(entry.info, source);
  if (!cached.empty()) {
    cl::Program program = buildFromBinary(context, entry.device, cached);
    if (program()) return program;
  }
  cl::Program program(context, source);
  try {
    program.build({entry.device}, kBuildOptions);
  } catch (const cl::Error&) {
    const std::string log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(entry.device);
    throw std::runtime_error("OpenCL: the key-slice program does not build on " + entry.info.name + ": " +
                             firstLines(log, 300));
  }
  if (!cached.empty()) saveBinary(program, cached);
  return program;
}

// A buffer of a table (OpenCL has no empty buffers: an empty table gets one element).
template <typename T>
cl::Buffer tableBuffer(const cl::Context& context, const std::vector<T>& v) {
  T one{};
  const T* data = v.empty() ? &one : v.data();
  // CL_MEM_COPY_HOST_PTR only reads the host memory; the API takes it non-const.
  return cl::Buffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, std::max<std::size_t>(1, v.size()) * sizeof(T),
                    const_cast<T*>(data));
}

class OpenClSliceEngine;

class OpenClPreparedSlice final : public PreparedSlice {
 public:
  OpenClPreparedSlice(const OpenClSliceEngine& engine, const SimplifiedEvaluator& view);
  void evaluate(std::span<const LonLat> directions, std::span<KeyLightTerms> out,
                const SliceProgress& progress) override;

 private:
  const OpenClSliceEngine& engine_;
  const SimplifiedEvaluator& view_;
  int foreground_ = 0, aerial_ = 0;
  cl::Kernel kernel_;
  std::vector<cl::Buffer> tables_;  // the kernel's first arguments, in order
};

class OpenClSliceEngine final : public SliceEngine {
 public:
  explicit OpenClSliceEngine(const DeviceEntry& entry) : info_(entry.info), device_(entry.device) {
    context_ = cl::Context(device_);
    queue_ = cl::CommandQueue(context_, device_);
    program_ = buildProgram(context_, entry);
  }
  std::string description() const override { return "opencl: " + info_.platform + " / " + info_.name; }
  std::unique_ptr<PreparedSlice> prepare(const SimplifiedEvaluator& view) const override {
    try {
      return std::make_unique<OpenClPreparedSlice>(*this, view);
    } catch (const cl::Error& e) {
      throw std::runtime_error(clFailure(e));
    }
  }
  std::vector<std::vector<float>> shadingIlluminance(const ExtinctionGrid& extinction,
                                                     std::span<const glm::dvec3> to_lights, double aperture,
                                                     double offset_cells,
                                                     std::span<const ViewSample> samples) const override {
    try {
      return sweepOnDevice(extinction, to_lights, aperture, offset_cells, samples);
    } catch (const cl::Error& e) {
      throw std::runtime_error(clFailure(e));
    }
  }

  const cl::Context& context() const { return context_; }
  const cl::Program& program() const { return program_; }

 private:
  std::vector<std::vector<float>> sweepOnDevice(const ExtinctionGrid& extinction, std::span<const glm::dvec3> to_lights,
                                                double aperture, double offset_cells,
                                                std::span<const ViewSample> samples) const;

 public:
  cl::CommandQueue& queue() const { return queue_; }
  std::mutex& mutex() const { return mutex_; }

 private:
  OpenClDeviceInfo info_;
  cl::Device device_;
  cl::Context context_;
  mutable cl::CommandQueue queue_;
  cl::Program program_;
  mutable std::mutex mutex_;  // one batch at a time on the queue
};

OpenClPreparedSlice::OpenClPreparedSlice(const OpenClSliceEngine& engine, const SimplifiedEvaluator& view)
    : engine_(engine), view_(view) {
  const SliceTables t = SliceTables::of(view);
  foreground_ = t.view_i[KL_VI_FOREGROUND];
  aerial_ = t.view_i[KL_VI_AERIAL];
  const cl::Context& c = engine.context();
  tables_ = {tableBuffer(c, t.view_d),    tableBuffer(c, t.view_i),       tableBuffer(c, t.bin_n),
             tableBuffer(c, t.bin_sum),   tableBuffer(c, t.fg_pixel),     tableBuffer(c, t.fg_grad_x),
             tableBuffer(c, t.fg_grad_y), tableBuffer(c, t.fg_lum),       tableBuffer(c, t.fg_t),
             tableBuffer(c, t.fg_depth),  tableBuffer(c, t.fg_step),      tableBuffer(c, t.fg_eye),
             tableBuffer(c, t.fg_world),  tableBuffer(c, t.depth_buffer), tableBuffer(c, t.wedge_maps),
             tableBuffer(c, t.aerial_d),  tableBuffer(c, t.aerial_n),     tableBuffer(c, t.aerial_veil),
             tableBuffer(c, t.aerial_ill)};
  kernel_ = cl::Kernel(engine.program(), "key_slice");
}

void OpenClPreparedSlice::evaluate(std::span<const LonLat> directions, std::span<KeyLightTerms> out,
                                   const SliceProgress& progress) {
  if (out.size() != directions.size()) throw std::invalid_argument("PreparedSlice::evaluate: one output per direction");
  if (directions.empty()) return;
  // Directions per launch: the scratch (each direction's shadow pairs and aerial
  // contrasts) within 64 MiB, and at most 4096 directions, so that progress moves.
  const std::size_t per_direction = (3 * static_cast<std::size_t>(foreground_) + aerial_ + 1) * sizeof(double);
  const std::size_t chunk = std::clamp<std::size_t>((64u << 20) / per_direction, 1, 4096);
  const std::size_t n_chunk = std::min(chunk, directions.size());
  try {
    std::lock_guard<std::mutex> lock(engine_.mutex());
    const cl::Context& c = engine_.context();
    cl::CommandQueue& queue = engine_.queue();
    const cl::Buffer scratch(c, CL_MEM_READ_WRITE, n_chunk * per_direction);
    const cl::Buffer out_d(c, CL_MEM_WRITE_ONLY, n_chunk * KL_OUT_COUNT * sizeof(double));
    const cl::Buffer out_i(c, CL_MEM_WRITE_ONLY, n_chunk * KL_OUT_I_COUNT * sizeof(int));
    std::vector<double> terms_d(n_chunk * KL_OUT_COUNT);
    std::vector<int> terms_i(n_chunk * KL_OUT_I_COUNT);
    for (std::size_t begin = 0; begin < directions.size(); begin += n_chunk) {
      const std::size_t n = std::min(n_chunk, directions.size() - begin);
      const SliceDirections d = SliceDirections::of(view_, directions.subspan(begin, n));
      const cl::Buffer dir_d = tableBuffer(c, d.dir_d), beta = tableBuffer(c, d.beta), used = tableBuffer(c, d.used),
                       n_used = tableBuffer(c, d.n_used);
      cl_uint arg = 0;
      for (const cl::Buffer& b : tables_) kernel_.setArg(arg++, b);
      for (const cl::Buffer* b : {&dir_d, &beta, &used, &n_used}) kernel_.setArg(arg++, *b);
      kernel_.setArg(arg++, static_cast<cl_int>(n));
      for (const cl::Buffer* b : {&scratch, &out_d, &out_i}) kernel_.setArg(arg++, *b);
      queue.enqueueNDRangeKernel(kernel_, cl::NullRange, cl::NDRange(n), cl::NullRange);
      queue.enqueueReadBuffer(out_d, CL_FALSE, 0, n * KL_OUT_COUNT * sizeof(double), terms_d.data());
      queue.enqueueReadBuffer(out_i, CL_TRUE, 0, n * KL_OUT_I_COUNT * sizeof(int), terms_i.data());
      for (std::size_t i = 0; i < n; ++i) {
        KeyLightTerms& t = out[begin + i];
        t.local = terms_d[i * KL_OUT_COUNT + KL_OUT_LOCAL];
        t.shadow = terms_d[i * KL_OUT_COUNT + KL_OUT_SHADOW];
        t.aerial = terms_d[i * KL_OUT_COUNT + KL_OUT_AERIAL];
        t.key = terms_d[i * KL_OUT_COUNT + KL_OUT_KEY];
        t.shadow_pairs = terms_i[i * KL_OUT_I_COUNT + KL_OUT_PAIRS];
        t.aerial_pixels = terms_i[i * KL_OUT_I_COUNT + KL_OUT_AERIAL_PIXELS];
      }
      if (progress) progress(static_cast<int>(begin + n));
    }
  } catch (const cl::Error& e) {
    throw std::runtime_error(clFailure(e));
  }
}

// The arguments of cone_sweep_slices for a group of lights that share a sweep axis (and
// so the slices' size): per light and step 8 integers (slice, previous slice, upstream b
// and c, here b0 and c0, there b0 and c0) and 8 weights (here's, there's); per light its
// cone taps padded with zero weights to the group's most, and half its slice step.
struct SweepGroupTables {
  std::vector<cl_int> step_i, spread_offset;
  std::vector<cl_float> step_f, spread_weight, half_ds;
  std::size_t max_taps = 1;
  static SweepGroupTables of(const std::vector<ConeSweepPlan>& plans, const std::vector<std::size_t>& group) {
    SweepGroupTables t;
    for (const std::size_t d : group) t.max_taps = std::max(t.max_taps, plans[d].spread_weights.size());
    for (const std::size_t d : group) {
      const ConeSweepPlan& w = plans[d];
      for (int k = 1; k < w.na; ++k) {
        const ConeSweepStep st = coneSweepStep(w, k);
        for (const int v : {st.slice, st.slice - w.step, st.upstream.x, st.upstream.y, st.here.b0, st.here.c0,
                            st.there.b0, st.there.c0})
          t.step_i.push_back(v);
        for (const float v : st.here.w) t.step_f.push_back(v);
        for (const float v : st.there.w) t.step_f.push_back(v);
      }
      for (std::size_t k = 0; k < t.max_taps; ++k) {
        const bool tap = k < w.spread_weights.size();
        t.spread_offset.push_back(tap ? w.spread_offsets[k].x : 0);
        t.spread_offset.push_back(tap ? w.spread_offsets[k].y : 0);
        t.spread_weight.push_back(tap ? w.spread_weights[k] : 0.0f);
      }
      t.half_ds.push_back(static_cast<cl_float>(0.5 * w.ds));
    }
    return t;
  }
};

// The light volumes are swept on the device, the lights that share a sweep axis together
// (one launch per slice for all of them, light_sweep.cl), and read at the samples there;
// only the samples' Ill comes back. The extinction of each sweep axis used and the
// samples' positions are uploaded once per call.
std::vector<std::vector<float>> OpenClSliceEngine::sweepOnDevice(const ExtinctionGrid& extinction,
                                                                 std::span<const glm::dvec3> to_lights, double aperture,
                                                                 double offset_cells,
                                                                 std::span<const ViewSample> samples) const {
  std::vector<std::vector<float>> out(to_lights.size());
  if (samples.empty() || to_lights.empty()) return out;
  std::vector<ConeSweepPlan> plans;
  for (const glm::dvec3& l : to_lights) plans.push_back(planConeSweep(extinction, l, aperture));
  std::vector<float> position(3 * samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i)
    for (int j = 0; j < 3; ++j) position[3 * i + j] = samples[i].position[j];
  const std::size_t nodes = extinction.nodeCount();

  std::lock_guard<std::mutex> lock(mutex_);
  const cl::Buffer position_d = tableBuffer(context_, position);
  const cl::Buffer ill_d(context_, CL_MEM_WRITE_ONLY, samples.size() * sizeof(float));
  cl::Kernel sweep(program_, "cone_sweep_slices"), lookup(program_, "shading_lookup");
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<std::size_t> group;  // the lights that sweep along this axis
    for (std::size_t d = 0; d < plans.size(); ++d)
      if (plans[d].a == axis) group.push_back(d);
    if (group.empty()) continue;
    const ConeSweepPlan& shape = plans[group.front()];
    const int na = shape.na, nb = shape.nb, nc = shape.nc;
    if (na < 2 || nb < 2 || nc < 2) {  // a grid one node thin: no slab to sweep; the CPU's lookup
      for (const std::size_t d : group)
        out[d] = sweepShadingIlluminance(extinction, to_lights[d], aperture, offset_cells, samples);
      continue;
    }
    const SweepGroupTables t = SweepGroupTables::of(plans, group);
    const cl::Buffer tau_d = tableBuffer(context_, extinction.tau_by_axis[axis]);
    const cl::Buffer volumes_d(context_, CL_MEM_READ_WRITE, group.size() * nodes * sizeof(float));
    const std::size_t slice = static_cast<std::size_t>(nb) * nc;
    for (std::size_t g = 0; g < group.size(); ++g)  // each face slice sees the light: Ill = 1
      queue_.enqueueFillBuffer(volumes_d, 1.0f, (g * nodes + plans[group[g]].first * slice) * sizeof(float),
                               slice * sizeof(float));
    const cl::Buffer step_i_d = tableBuffer(context_, t.step_i), step_f_d = tableBuffer(context_, t.step_f);
    const cl::Buffer offset_d = tableBuffer(context_, t.spread_offset);
    const cl::Buffer weight_d = tableBuffer(context_, t.spread_weight), half_ds_d = tableBuffer(context_, t.half_ds);
    cl_uint arg = 0;
    sweep.setArg(arg++, volumes_d);
    sweep.setArg(arg++, static_cast<cl_long>(nodes));
    sweep.setArg(arg++, tau_d);
    for (const int v : {nb, nc, na}) sweep.setArg(arg++, static_cast<cl_int>(v));
    const cl_uint k_arg = arg++;
    for (const cl::Buffer* b : {&step_i_d, &step_f_d, &offset_d, &weight_d}) sweep.setArg(arg++, *b);
    sweep.setArg(arg++, static_cast<cl_int>(t.max_taps));
    sweep.setArg(arg++, half_ds_d);
    // As the CPU's sweep, the group's stops after the last slab that holds a sample of any
    // of its lights (render/cone_sweep.h); the slices after it are never read.
    int steps = 0;
    for (const std::size_t d : group) {
      const glm::dvec3 toward = shadingLookupOffset(extinction, plans[d], offset_cells);
      glm::vec3 g;
      int slab = 0;
      for (const ViewSample& sample : samples)
        if (shadingLookupSlab(extinction, plans[d], toward, sample.position, &g, &slab))
          steps = std::max(steps, sweepStepsThroughSlab(plans[d], slab));
    }
    for (int k = 1; k <= steps; ++k) {
      sweep.setArg(k_arg, static_cast<cl_int>(k));
      queue_.enqueueNDRangeKernel(sweep, cl::NullRange, cl::NDRange(nb, nc, group.size()), cl::NullRange);
    }
    for (std::size_t g = 0; g < group.size(); ++g) {
      const ConeSweepPlan& w = plans[group[g]];
      std::vector<float> slice_offset;
      for (const glm::vec2& o : w.slice_offset) slice_offset.push_back(o.x), slice_offset.push_back(o.y);
      const cl::Buffer slice_offset_d = tableBuffer(context_, slice_offset);
      const glm::dvec3 toward = shadingLookupOffset(extinction, w, offset_cells);
      arg = 0;
      lookup.setArg(arg++, volumes_d);
      lookup.setArg(arg++, static_cast<cl_long>(g * nodes));
      lookup.setArg(arg++, slice_offset_d);
      for (const int v : {w.a, w.na, w.nb, w.nc}) lookup.setArg(arg++, static_cast<cl_int>(v));
      lookup.setArg(arg++, position_d);
      lookup.setArg(arg++, static_cast<cl_int>(samples.size()));
      for (const glm::dvec3* v : {&extinction.origin, &extinction.spacing, &toward})
        for (int j = 0; j < 3; ++j) lookup.setArg(arg++, static_cast<cl_double>((*v)[j]));
      for (int j = 0; j < 3; ++j) lookup.setArg(arg++, static_cast<cl_int>(extinction.dims[j]));
      lookup.setArg(arg++, ill_d);
      queue_.enqueueNDRangeKernel(lookup, cl::NullRange, cl::NDRange(samples.size()), cl::NullRange);
      std::vector<float>& ill = out[group[g]];
      ill.resize(samples.size());
      queue_.enqueueReadBuffer(ill_d, CL_TRUE, 0, samples.size() * sizeof(float), ill.data());
    }
  }
  return out;
}

}  // namespace

bool builtWithOpenCl() { return true; }

std::vector<OpenClDeviceInfo> openClDevices() {
  std::vector<OpenClDeviceInfo> out;
  try {
    for (const DeviceEntry& e : enumerateDevices()) out.push_back(e.info);
  } catch (const cl::Error&) {
  }
  return out;
}

std::shared_ptr<const SliceEngine> openClSliceEngine(int index) {
  static std::mutex mutex;
  static std::map<int, std::shared_ptr<const SliceEngine>> engines;  // one program build per device
  std::lock_guard<std::mutex> lock(mutex);
  std::vector<DeviceEntry> devices;
  try {
    devices = enumerateDevices();
  } catch (const cl::Error& e) {
    throw std::runtime_error(clFailure(e));
  }
  if (devices.empty())
    throw std::runtime_error(
        "--device opencl: OpenCL sees no device (install a driver: pocl-opencl-icd for this CPU, the vendor's for a "
        "GPU)");
  if (index < 0) {
    std::vector<OpenClDeviceInfo> infos;
    for (const DeviceEntry& e : devices) infos.push_back(e.info);
    index = std::max(0, firstOpenClGpu(infos));
  }
  if (index >= static_cast<int>(devices.size()))
    throw std::runtime_error("--device opencl:" + std::to_string(index) + ": OpenCL sees " +
                             std::to_string(devices.size()) + " device(s), 0 to " + std::to_string(devices.size() - 1) +
                             " (keylight info --devices)");
  const DeviceEntry& entry = devices[index];
  if (!entry.info.fp64)
    throw std::runtime_error("--device opencl:" + std::to_string(index) + " (" + entry.info.name +
                             "): no double precision (cl_khr_fp64), which the key-slice kernels need");
  if (auto it = engines.find(index); it != engines.end()) return it->second;
  try {
    auto engine = std::make_shared<const OpenClSliceEngine>(entry);
    engines.emplace(index, engine);
    return engine;
  } catch (const cl::Error& e) {
    throw std::runtime_error(clFailure(e));
  }
}

}  // namespace keylight
