# The planner library (sections 3-5 of the paper). Sources are listed explicitly; add new
# ones here. One folder per stage of the data flow (docs/architecture.md): the perception terms and
# their evaluators, the key search with its check, the accessory lights, the view planner
# that assembles them, and the animation; kernels/ holds the formulas they share, and
# paraview/ writes a planned animation as a pvpython script.
add_library(keylight_planner
  src/perception/weighted_stats.cpp
  src/perception/objectives.cpp
  src/perception/view_context.cpp
  src/perception/view_phases.cpp
  src/perception/key_objective.cpp
  src/perception/global_effects.cpp
  src/perception/simplified_evaluator.cpp
  src/perception/shadow_march_lanes.cpp
  src/key_search/spherical_grid.cpp
  src/key_search/key_search.cpp
  src/slice_engine/slice_engine.cpp
  src/slice_engine/slice_tables.cpp
  src/accessories/accessory_lights.cpp
  src/accessories/intensity_lanes.cpp
  src/view_plan/scene_budget.cpp
  src/view_plan/view_plan.cpp
  src/animation/light_path.cpp
  src/animation/animation_cache.cpp
  src/animation/animation.cpp
  src/animation/animation_stages.cpp
  src/paraview/paraview_export.cpp)
add_library(keylight::planner ALIAS keylight_planner)
target_include_directories(keylight_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(keylight_planner PUBLIC keylight::render keylight::camera_paths keylight::dp glm::glm TBB::tbb
                      PRIVATE hwy::hwy)
# The accessory searches' inner loops take square roots of sums of squares, never
# negative; without errno for sqrt they vectorise (the results are the same: errno only).
# Their lane loops (intensity_lanes.cpp) are Highway code compiled for every target;
# with no multiply-add contraction every target rounds as the scalar code does.
set_source_files_properties(src/accessories/accessory_lights.cpp src/accessories/intensity_lanes.cpp
                            PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")
# The kernels of the key objective (src/kernels/) are compiled in both evaluators and in
# tests/support's reference; none of them contracts (simplified_evaluator.cpp has it as a
# pragma), so each copy of a formula rounds the same way.
# The shadow march's lanes (shadow_march_lanes.cpp, Highway code compiled for every
# target) round step for step as the scalar march does.
set_source_files_properties(src/perception/key_objective.cpp src/slice_engine/slice_tables.cpp
                            src/perception/shadow_march_lanes.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

# The slice engine's OpenCL backend (docs/architecture.md, "The slice engine"): on when
# the OpenCL loader and the C++ bindings are installed (Debian: ocl-icd-opencl-dev,
# opencl-clhpp-headers), else the engine has the CPU backend only and `--device opencl`
# says so in one line. The program's source (the objective's shared math, the argument
# layout and the key-slice kernel; the light volume's shared math and the light-sweep
# kernels) is embedded in the binary; editing any of them re-runs this step.
option(KEYLIGHT_WITH_OPENCL "Build the slice engine's OpenCL backend when OpenCL is found" ON)
find_package(OpenCL QUIET)
find_path(KEYLIGHT_OPENCL_HPP_DIR CL/opencl.hpp HINTS ${OpenCL_INCLUDE_DIRS})
if(KEYLIGHT_WITH_OPENCL AND OpenCL_FOUND AND KEYLIGHT_OPENCL_HPP_DIR)
  set(program_parts include/keylight/planner/objective_math.h src/slice_engine/key_slice_layout.h
                    src/slice_engine/key_slice.cl ../render/include/keylight/render/light_sweep_math.h
                    src/slice_engine/light_sweep.cl)
  set(program_text "")
  foreach(part IN LISTS program_parts)
    file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${part} part_text)
    string(APPEND program_text "${part_text}\n")
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${part})
  endforeach()
  list(JOIN program_parts ", " program_names)
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/key_slice_source.cpp
       CONTENT "// Generated from ${program_names} (planner/) by planner/CMakeLists.txt.\n#include \"slice_engine/key_slice_source.h\"\nstd::string keylight::keySliceProgramSource() {\n  return R\"KLCL(@program_text@)KLCL\";\n}\n"
       @ONLY)
  target_sources(keylight_planner PRIVATE src/slice_engine/opencl_engine.cpp
                                          ${CMAKE_CURRENT_BINARY_DIR}/generated/key_slice_source.cpp)
  target_include_directories(keylight_planner PRIVATE ${KEYLIGHT_OPENCL_HPP_DIR})
  target_link_libraries(keylight_planner PRIVATE OpenCL::OpenCL)
  message(STATUS "Keylight: slice engine with the OpenCL backend")
else()
  target_sources(keylight_planner PRIVATE src/slice_engine/opencl_absent.cpp)
  message(STATUS "Keylight: slice engine without OpenCL (CPU backend only)")
endif()

