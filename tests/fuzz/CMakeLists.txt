# libFuzzer targets for every loader of user files (docs/reliability.md). Built by
# scripts/fuzz.sh with clang, the libraries instrumented for coverage and sanitized.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "KEYLIGHT_BUILD_FUZZERS needs clang (CMAKE_CXX_COMPILER=clang++)")
endif()

function(keylight_fuzzer name source)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE keylight::planner keylight::render keylight::camera_paths)
endfunction()

keylight_fuzzer(keylight_fuzz_volume fuzz_volume.cpp)
keylight_fuzzer(keylight_fuzz_search_volume fuzz_search_volume.cpp)
keylight_fuzzer(keylight_fuzz_paraview_state fuzz_paraview_state.cpp)
foreach(loader scene transfer_function rig camera_path light_path)
  keylight_fuzzer(keylight_fuzz_${loader} fuzz_json_loader.cpp)
  target_compile_definitions(keylight_fuzz_${loader} PRIVATE KEYLIGHT_FUZZ_${loader})
endforeach()
