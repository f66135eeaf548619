#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (GCC), in
# ./build-sanitize. Any report fails the run; the only suppression is a leak inside
# libfontconfig (scripts/lsan.supp), which Cairo's text calls reach and which is not ours.
# Usage: scripts/sanitize.sh [ctest args]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKEYLIGHT_SANITIZE=address,undefined \
  -DKEYLIGHT_BUILD_BENCHMARKS=OFF
cmake --build build-sanitize -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# The checks against ParaView (label "paraview") run in scripts/paraview-tests.sh: here
# they would sanitize only the keylight runs they make, which the suite already covers.
ctest --test-dir build-sanitize --output-on-failure -j"$(nproc)" --timeout 900 -LE paraview "$@"
