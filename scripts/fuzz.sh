#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (./build-fuzz: libraries instrumented for
# coverage, AddressSanitizer and UndefinedBehaviorSanitizer), makes seed corpora from the
# shared data and the bundled scenes, and runs every target.
# Usage: scripts/fuzz.sh [--seconds N | --runs N] [--jobs N]
#   --seconds N  run each target for N seconds (default 20: the CI run)
#   --runs N     run each target for N executions instead (the benchmark: 1000000)
# Results: bench-out/fuzz/<target>.log (the last line gives the executions and their rate);
# crashes are written as bench-out/fuzz/crash-* and fail the script.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=20 runs=0
while (($#)); do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    *) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
scripts/install-deps.sh --fuzz
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link -DKEYLIGHT_SANITIZE=address,undefined \
  -DKEYLIGHT_BUILD_TESTS=OFF -DKEYLIGHT_BUILD_FUZZERS=ON > /dev/null
targets=(volume search_volume scene transfer_function rig camera_path light_path paraview_state)
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]/#/keylight_fuzz_}" keylight
out=bench-out/fuzz
export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
corpus=$out/corpus
rm -rf "$corpus"; mkdir -p "$corpus"
python3 tests/fuzz/make_seed_corpus.py --data "${KEYLIGHT_DATA_DIR:-../shared/data}" --out "$corpus" \
  --keylight build-fuzz/planner/cli/keylight
status=0
for t in "${targets[@]}"; do
  limit=(-max_total_time="$seconds"); ((runs > 0)) && limit=(-runs="$runs")
  # 64 KiB inputs: a volume header with a few thousand samples; 2 GiB: a budget far
  # above any bounded load, far below an unbounded one.
  if ! build-fuzz/tests/fuzz/keylight_fuzz_"$t" "${limit[@]}" -max_len=65536 -rss_limit_mb=2048 -timeout=20 \
      -artifact_prefix="$out/crash-$t-" "$corpus/$t" > "$out/$t.log" 2>&1; then
    echo "fuzz.sh: $t found a defect (see $out/$t.log and $out/crash-$t-*)" >&2
    status=1
  fi
  echo "$t: $(grep -E '^(#[0-9]+|Done)' "$out/$t.log" | tail -1)"
done
exit $status
