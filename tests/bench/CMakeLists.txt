# Benchmarks: built with the project, run by hand (not part of ctest). See docs/benchmarks.md.
add_executable(keylight_bench_render bench_render.cpp)
target_link_libraries(keylight_bench_render PRIVATE keylight::render CLI11::CLI11 TBB::tbb nlohmann_json::nlohmann_json)
