add_library(keylight_camera_paths
  src/camera.cpp
  src/camera_path.cpp
  src/camera_path_json.cpp
  src/json_file.cpp
  src/paraview_state.cpp)
add_library(keylight::camera_paths ALIAS keylight_camera_paths)
target_include_directories(keylight_camera_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(keylight_camera_paths PUBLIC glm::glm nlohmann_json::nlohmann_json PRIVATE pugixml::pugixml)
