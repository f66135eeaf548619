cmake_minimum_required(VERSION 3.25)
project(Keylight VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(KEYLIGHT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KEYLIGHT_NATIVE "Tune for the build machine (-march=native)" OFF)
option(KEYLIGHT_BUILD_BENCHMARKS "Build the benchmarks (tests/bench)" ON)
# address,undefined: the sanitizer build of scripts/sanitize.sh (docs/reliability.md).
set(KEYLIGHT_SANITIZE "" CACHE STRING "Sanitizers for the whole build, e.g. address,undefined")
# libFuzzer targets (tests/fuzz); needs clang (scripts/fuzz.sh).
option(KEYLIGHT_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(KeylightDependencies)

add_compile_options(-Wall -Wextra -Wpedantic)
if(KEYLIGHT_NATIVE)
  add_compile_options(-march=native)
endif()
if(KEYLIGHT_SANITIZE)
  # Every undefined behaviour the sanitizer finds is an error, never a warning to scroll past.
  add_compile_options(-fsanitize=${KEYLIGHT_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${KEYLIGHT_SANITIZE})
endif()

# Layers, bottom up: camera_paths -> render -> (dp) -> planner -> plot, then the keylight
# program, thin glue over them.
add_subdirectory(camera_paths)
add_subdirectory(render)
add_subdirectory(dp)
add_subdirectory(planner)
add_subdirectory(plot)
add_subdirectory(planner/cli)

if(KEYLIGHT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(KEYLIGHT_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
