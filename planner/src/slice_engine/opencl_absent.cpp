// The slice engine in a build without OpenCL: no devices, and a one-line refusal.
#include "slice_engine/opencl_engine.h"

#include <stdexcept>
#include <string>

namespace keylight {

bool builtWithOpenCl() { return false; }
std::vector<OpenClDeviceInfo> openClDevices() { return {}; }
std::shared_ptr<const SliceEngine> openClSliceEngine(int index) {
  throw std::runtime_error("--device " + sliceDeviceName({SliceDevice::Kind::OpenCl, index}) +
                           ": this keylight was built without OpenCL (install ocl-icd-opencl-dev and "
                           "opencl-clhpp-headers and rebuild)");
}

}  // namespace keylight
