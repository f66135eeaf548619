#pragma once
// The OpenCL key-slice program's source: objective_math.h, key_slice_layout.h and
// key_slice.cl, embedded at build time (planner/CMakeLists.txt). Internal to the planner.

#include <string>

namespace keylight {

std::string keySliceProgramSource();

}  // namespace keylight
