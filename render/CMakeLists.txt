add_library(keylight_render
  src/atomic_file.cpp
  src/volume.cpp
  src/volume_io.cpp
  src/transfer_function.cpp
  src/light_volume.cpp
  src/ray_caster.cpp
  src/lights.cpp
  src/image_io.cpp
  src/scene.cpp
  src/classified_volume.cpp
  src/renderer.cpp
  src/overlay.cpp)
add_library(keylight::render ALIAS keylight_render)
target_include_directories(keylight_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(keylight_render
  PUBLIC keylight::camera_paths glm::glm TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE OpenImageIO::OpenImageIO OpenEXR::OpenEXR ZLIB::ZLIB PkgConfig::CAIRO)
