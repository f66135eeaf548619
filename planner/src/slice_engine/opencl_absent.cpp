// The slice engine in a build without OpenCL: no devices, and a one-line refusal.
#include "slice_engine/opencl_engine.h"

#include <stdexcept>

namespace keylight {

bool builtWithOpenCl() { return false; }
std::vector<OpenClDeviceInfo> openClDevices() { return {}; }
std::shared_ptr<const SliceEngine> openClSliceEngine(int) {
  throw std::runtime_error(
      "--device opencl: this keylight was built without OpenCL (install ocl-icd-opencl-dev and "
      "opencl-clhpp-headers and rebuild)");
}

}  // namespace keylight
