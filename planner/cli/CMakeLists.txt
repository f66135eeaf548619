add_executable(keylight main.cpp animate.cpp plan_flags.cpp export_paraview.cpp)
target_link_libraries(keylight PRIVATE keylight::plot keylight::planner keylight::render keylight::camera_paths CLI11::CLI11 TBB::tbb)
