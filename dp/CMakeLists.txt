# Generic path solver over per-frame objective slices (paper section 4.4, docs/dp.md).
# Knows nothing of rendering: plain arrays of values and unit directions in, a path out.
add_library(keylight_dp
  src/angles.cpp
  src/direction_index.cpp
  src/frames.cpp
  src/neighbours.cpp
  src/feasibility.cpp
  src/path_solver.cpp
  src/solve_c1.cpp
  src/solve_c2.cpp)
add_library(keylight::dp ALIAS keylight_dp)
target_include_directories(keylight_dp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# TBB is public so that callers and tests can cap the thread count (tbb::global_control).
target_link_libraries(keylight_dp PUBLIC glm::glm TBB::tbb)
