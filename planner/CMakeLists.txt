# The planner library (sections 3-5 of the paper). Sources are listed explicitly; add new
# ones here. One folder per stage of the data flow (docs/architecture.md): the perception terms and
# their evaluators, the key search with its check, the accessory lights, the view planner
# that assembles them, and the animation; kernels/ holds the formulas they share.
add_library(keylight_planner
  src/perception/weighted_stats.cpp
  src/perception/objectives.cpp
  src/perception/view_context.cpp
  src/perception/view_phases.cpp
  src/perception/key_objective.cpp
  src/perception/global_effects.cpp
  src/perception/simplified_evaluator.cpp
  src/key_search/spherical_grid.cpp
  src/key_search/key_search.cpp
  src/accessories/accessory_lights.cpp
  src/view_plan/scene_budget.cpp
  src/view_plan/view_plan.cpp
  src/animation/light_path.cpp
  src/animation/animation.cpp)
add_library(keylight::planner ALIAS keylight_planner)
target_include_directories(keylight_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(keylight_planner PUBLIC keylight::render keylight::camera_paths keylight::dp glm::glm TBB::tbb)
# The accessory searches' inner loops take square roots of sums of squares, never
# negative; without errno for sqrt they vectorise (the results are the same: errno only).
# Their lane loops are compiled for AVX-512, AVX2 and the baseline (target_clones); with
# no multiply-add contraction every clone rounds as the baseline does.
set_source_files_properties(src/accessories/accessory_lights.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-ffp-contract=off")
# The kernels of the key objective (src/kernels/) are compiled in both evaluators and in
# tests/support's reference; none of them contracts (simplified_evaluator.cpp has it as a
# pragma), so each copy of a formula rounds the same way.
set_source_files_properties(src/perception/key_objective.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

