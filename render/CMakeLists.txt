add_library(keylight_render
  src/atomic_file.cpp
  src/volume.cpp
  src/volume_io.cpp
  src/volume_level.cpp
  src/memory_budget.cpp
  src/transfer_function.cpp
  src/light_volume.cpp
  src/cone_sweep_row.cpp
  src/ray_caster.cpp
  src/lights.cpp
  src/image_io.cpp
  src/scene.cpp
  src/command_files.cpp
  src/classified_volume.cpp
  src/renderer.cpp)
add_library(keylight::render ALIAS keylight_render)
target_include_directories(keylight_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)  # src/: for Highway's HWY_TARGET_INCLUDE
target_link_libraries(keylight_render
  PUBLIC keylight::camera_paths glm::glm TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE PNG::PNG OpenEXR::OpenEXR ZLIB::ZLIB PkgConfig::LIBDEFLATE hwy::hwy)
# The light-volume sweep's row kernel is compiled by Highway for each instruction set
# (AVX-512, AVX2, SSE4, scalar) and chosen at run time. Without fused multiply-add
# contraction every target computes the same floats: results do not depend on the CPU.
set_source_files_properties(src/light_volume.cpp src/cone_sweep_row.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
