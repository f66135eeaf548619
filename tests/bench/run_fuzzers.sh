#!/usr/bin/env bash
# The fuzzers' long run: every target for 1,000,000 executions (scripts/fuzz.sh --runs),
# then a table of executions, rate and coverage per target for docs/reliability.md.
#   tests/bench/run_fuzzers.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-1000000}
start=$(date +%s)
scripts/fuzz.sh --runs "$runs"
echo "all targets: $(( $(date +%s) - start )) s"
for log in bench-out/fuzz/*.log; do
  t=$(basename "$log" .log)
  # libFuzzer's last status line: "#N DONE cov: C ft: F corp: K/... exec/s: R ..."
  line=$(grep -E '^#[0-9]+' "$log" | tail -1)
  echo "$t | $(sed -E 's/^#([0-9]+).*cov: ([0-9]+).*corp: ([0-9]+).*exec\/s: ([0-9]+).*/\1 executions | cov \2 | corpus \3 | \4 exec\/s/' <<< "$line")"
done
