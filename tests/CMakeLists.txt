find_package(GTest REQUIRED)
include(GoogleTest)

# Tests and benchmarks find the shared data through KEYLIGHT_DATA_DIR at run time,
# falling back to ../shared/data next to the source tree.
set(KEYLIGHT_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data")

add_library(keylight_test_support INTERFACE)
target_include_directories(keylight_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(keylight_test_support INTERFACE
  KEYLIGHT_DEFAULT_DATA_DIR="${KEYLIGHT_DEFAULT_DATA_DIR}"
  KEYLIGHT_CLI_PATH="$<TARGET_FILE:keylight>"
  # The MPI launcher keylight was built for ("" when built without MPI): the distributed
  # animation's tests run under it (tests/planner/test_animate_distributed.cpp).
  KEYLIGHT_MPIEXEC="${KEYLIGHT_MPIEXEC}")

# The straightforward references the planner's fast paths are held to bit for bit (test
# oracles, not part of the library; support/reference_planner.h). They call the planner's
# internal kernels (planner/src/kernels/), so each source is built with the flags of the
# library file whose fast path it mirrors.
add_library(keylight_reference_planner STATIC support/reference_key_evaluation.cpp
            support/reference_accessory_lights.cpp)
target_include_directories(keylight_reference_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support
                           PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
target_link_libraries(keylight_reference_planner PUBLIC keylight::planner PRIVATE TBB::tbb)
set_source_files_properties(support/reference_key_evaluation.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
set_source_files_properties(support/reference_accessory_lights.cpp PROPERTIES COMPILE_OPTIONS
                            "-fno-math-errno;-ffp-contract=off")

# One test program per module; each file under the module's folder is part of it.
function(keylight_module_tests module)
  file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(NOT _sources)
    return()
  endif()
  add_executable(keylight_${module}_tests ${_sources})
  target_link_libraries(keylight_${module}_tests PRIVATE ${ARGN} keylight_test_support
                        GTest::gtest GTest::gtest_main)
  add_dependencies(keylight_${module}_tests keylight)
  gtest_discover_tests(keylight_${module}_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "KEYLIGHT_CLI=$<TARGET_FILE:keylight>")
endfunction()

keylight_module_tests(camera_paths keylight::camera_paths nlohmann_json::nlohmann_json)
keylight_module_tests(render keylight::render keylight::camera_paths OpenImageIO::OpenImageIO hwy::hwy)
keylight_module_tests(planner keylight::planner keylight::render keylight::camera_paths keylight_reference_planner
                      hwy::hwy)
keylight_module_tests(dp keylight::dp)
keylight_module_tests(plot keylight::plot keylight::planner keylight::render keylight::camera_paths)

# Against ParaView itself (pvpython under Xvfb), when both are installed: label "paraview",
# run by scripts/paraview-tests.sh, left out of scripts/test.sh (docs/file-formats.md,
# "ParaView state").
find_program(KEYLIGHT_PVPYTHON pvpython)
find_program(KEYLIGHT_XVFB_RUN xvfb-run)
if(KEYLIGHT_PVPYTHON AND KEYLIGHT_XVFB_RUN)
  foreach(_check cameras export)
    add_test(NAME paraview_${_check}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/paraview/paraview_${_check}.sh $<TARGET_FILE:keylight>
                     ${KEYLIGHT_PVPYTHON} ${CMAKE_CURRENT_BINARY_DIR}/paraview_${_check})
    # xvfb-run -a picks a free display by trying: two at once can pick the same one.
    set_tests_properties(paraview_${_check} PROPERTIES LABELS paraview TIMEOUT 600 RESOURCE_LOCK xvfb)
  endforeach()
endif()

if(KEYLIGHT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
  # keylight_bench_plan_speed --check compares the simplified key slice with the reference;
  # keylight_bench_slice_engine --march-census counts the reference's march steps.
  target_link_libraries(keylight_bench_plan_speed PRIVATE keylight_reference_planner)
  target_link_libraries(keylight_bench_slice_engine PRIVATE keylight_reference_planner)
endif()
