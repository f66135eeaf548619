# Benchmarks: built with the project, run by hand (not part of ctest). See docs/benchmarks.md.
add_executable(keylight_bench_render bench_render.cpp)
target_link_libraries(keylight_bench_render PRIVATE keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# Key-light objective landscapes, literal vs default readings (docs/objectives.md).
add_executable(keylight_objective_landscapes objective_landscapes.cpp)
target_link_libraries(keylight_objective_landscapes PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# Planner accuracy: simplified vs accurate planner, baselines with objective-free proxies (docs/accuracy.md).
add_executable(keylight_bench_planner bench_planner.cpp)
target_link_libraries(keylight_bench_planner PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

add_executable(keylight_bench_plan_speed bench_plan_speed.cpp)
target_link_libraries(keylight_bench_plan_speed PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# Key-light path solver (dp/): C1 and C2 solve times on the key-light grid (docs/dp.md).
if(TARGET keylight::dp)
  add_executable(keylight_bench_dp bench_dp.cpp)
  target_link_libraries(keylight_bench_dp PRIVATE keylight::dp CLI11::CLI11 TBB::tbb)
endif()

# Orbit stability: DP key-light path against the per-frame optimum (docs/stability.md).
add_executable(keylight_bench_orbit_flicker bench_orbit_flicker.cpp)
target_link_libraries(keylight_bench_orbit_flicker PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# Stability studies (docs/stability.md): Fig. 10 multi-start ascent, Fig. 17 opacity sweep.
add_executable(keylight_bench_multistart bench_multistart.cpp)
target_link_libraries(keylight_bench_multistart PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json keylight::plot)
target_compile_definitions(keylight_bench_multistart PRIVATE KEYLIGHT_DEFAULT_DATA_DIR="${KEYLIGHT_DEFAULT_DATA_DIR}")
add_executable(keylight_bench_opacity_sweep bench_opacity_sweep.cpp)
target_link_libraries(keylight_bench_opacity_sweep PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json keylight::plot)
target_compile_definitions(keylight_bench_opacity_sweep PRIVATE KEYLIGHT_DEFAULT_DATA_DIR="${KEYLIGHT_DEFAULT_DATA_DIR}")

# Speed against accuracy of the simplifications and shortcuts (docs/speed-accuracy.md).
add_executable(keylight_bench_speed_accuracy bench_speed_accuracy.cpp)
target_link_libraries(keylight_bench_speed_accuracy PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json keylight::plot)

# The parts of one accurate key-light evaluation (docs/benchmarks.md, "Planning speed").
add_executable(keylight_bench_accurate_evaluation bench_accurate_evaluation.cpp)
target_link_libraries(keylight_bench_accurate_evaluation PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# The key light under changes of the view buffer and light-volume resolution: the noise
# floor under the agreement targets (docs/stability.md, section 4).
add_executable(keylight_bench_key_stability bench_key_stability.cpp)
target_link_libraries(keylight_bench_key_stability PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# Gradients at the sample against stored quantised normals: time and shading error (docs/rendering.md).
add_executable(keylight_bench_gradient_encoding bench_gradient_encoding.cpp)
target_link_libraries(keylight_bench_gradient_encoding PRIVATE keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

add_executable(keylight_bench_animation_model bench_animation_model.cpp)
target_link_libraries(keylight_bench_animation_model PRIVATE keylight::plot keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)
# The slice engine's backends side by side (docs/benchmarks.md, "The slice engine").
add_executable(keylight_bench_slice_engine bench_slice_engine.cpp)
target_link_libraries(keylight_bench_slice_engine PRIVATE keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)

# The planner's level of a large volume beside the full plan's own noise (docs/speed-accuracy.md).
add_executable(keylight_bench_plan_level_noise bench_plan_level_noise.cpp)
target_link_libraries(keylight_bench_plan_level_noise PRIVATE keylight::planner keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)
