#pragma once
// The OpenCL backend of the slice engine (opencl_engine.cpp), or, in a build without
// OpenCL, its one-line refusal (opencl_absent.cpp). Internal to the planner.

#include <keylight/planner/slice_engine.h>

#include <memory>

namespace keylight {

// index < 0: the first GPU with double precision, else the first device.
std::shared_ptr<const SliceEngine> openClSliceEngine(int index);

}  // namespace keylight
