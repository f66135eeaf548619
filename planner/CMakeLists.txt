# The planner library (sections 3-5 of the paper): light-direction grids, weighted
# statistics, the perception objectives, the key and accessory searches, the animation.
# Sources are listed explicitly; add new ones here.
add_library(keylight_planner
  src/spherical_grid.cpp
  src/weighted_stats.cpp
  src/objectives.cpp
  src/view_context.cpp
  src/view_phases.cpp
  src/key_objective.cpp
  src/global_effects.cpp
  src/key_search.cpp
  src/view_plan.cpp
  src/scene_budget.cpp
  src/accessory_lights.cpp
  src/simplified_evaluator.cpp
  src/light_path.cpp
  src/animation.cpp)
add_library(keylight::planner ALIAS keylight_planner)
target_include_directories(keylight_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(keylight_planner PUBLIC keylight::render keylight::camera_paths keylight::dp glm::glm TBB::tbb)
# The accessory searches' inner loops take square roots of sums of squares, never
# negative; without errno for sqrt they vectorise (the results are the same: errno only).
# Their lane loops are compiled for AVX-512, AVX2 and the baseline (target_clones); with
# no multiply-add contraction every clone rounds as the baseline does.
set_source_files_properties(src/accessory_lights.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")
# The kernels of the key objective (src/kernels/) are compiled in both evaluators and in
# tests/support's reference; none of them contracts (simplified_evaluator.cpp has it as a
# pragma), so each copy of a formula rounds the same way.
set_source_files_properties(src/key_objective.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

