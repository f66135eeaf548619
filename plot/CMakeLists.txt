# The drawing library: the light-path plot, the objective landscapes, the render overlay
# and the benchmarks' chart kit, on one palette and one text style (Cairo). It sits on top
# of the planner; no other library links Cairo.
add_library(keylight_plot
  src/palette.cpp
  src/canvas.cpp
  src/chart.cpp
  src/landscape_image.cpp
  src/light_path_plot.cpp
  src/overlay.cpp)
add_library(keylight::plot ALIAS keylight_plot)
target_include_directories(keylight_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(keylight_plot
  PUBLIC keylight::planner keylight::render keylight::camera_paths glm::glm PkgConfig::CAIRO)
