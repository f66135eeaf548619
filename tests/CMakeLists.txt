find_package(GTest REQUIRED)
include(GoogleTest)

# Tests and benchmarks find the shared data through KEYLIGHT_DATA_DIR at run time,
# falling back to ../shared/data next to the source tree.
set(KEYLIGHT_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data")

add_library(keylight_test_support INTERFACE)
target_include_directories(keylight_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(keylight_test_support INTERFACE
  KEYLIGHT_DEFAULT_DATA_DIR="${KEYLIGHT_DEFAULT_DATA_DIR}"
  KEYLIGHT_CLI_PATH="$<TARGET_FILE:keylight>")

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
keylight_module_tests(render keylight::render keylight::camera_paths OpenImageIO::OpenImageIO)
keylight_module_tests(planner keylight::planner keylight::render keylight::camera_paths)
keylight_module_tests(dp keylight::dp)

add_subdirectory(bench)
