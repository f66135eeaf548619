#!/usr/bin/env bash
# Two builds' whole CPU key slice and light sweeps on the eight shared volumes, on one
# pinned core: RUNS runs of each build, 5 rounds per volume (each round times the CPU
# backend twice: keylight_bench_slice_engine --device cpu), in the order old, new, new,
# old, old, new, ... (the build that runs second in a pair can gain from it; the
# alternation cancels that). Prints, per
# volume and for the slice, the 13 basis sweeps and the accurate check's sweep, the
# fastest round of each build (the steadiest figure on a shared machine), their ratio,
# and the median over the runs of the ratio of the runs' medians; the raw lines go to OUT.
#
#   tests/bench/ab_slice_engine.sh OLD_BENCH NEW_BENCH [OUT] [RUNS] [BENCH OPTIONS...]
#
# OLD_BENCH and NEW_BENCH: the keylight_bench_slice_engine of each build; BENCH OPTIONS go
# to both (--key-n 2, a slice of a few nodes, times the sweeps in short rounds). Run from
# the repository root (the data folder: KEYLIGHT_DATA_DIR, else ../shared/data).
set -euo pipefail
old=$1 new=$2 out=${3:-bench-out/ab-slice-engine.jsonl} runs=${4:-3}
shift $(($# < 4 ? $# : 4))
mkdir -p "$(dirname "$out")"
: > "$out"
for run in $(seq "$runs"); do
  order="old new"; (( run % 2 == 0 )) && order="new old"
  for side in $order; do
    bin=$old; [[ $side == new ]] && bin=$new
    taskset -c 1 "$bin" --device cpu --repeats 5 --threads 1 "$@" 2> /dev/null |
      sed "s/^{/{\"build\":\"$side\",\"run\":$run,/" >> "$out"
  done
done
/usr/bin/python3 - "$out" <<'PY'
import collections, json, statistics, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
# The slice's rounds are in the output; the sweeps' medians per run (each run's figure
# is the median of its rounds).
parts = {"slice": lambda r: r["cpu_rounds_s"] + r["other_rounds_s"],
         "13 basis sweeps": lambda r: [r["basis_cpu_s"], r["basis_other_s"]],
         "check sweep": lambda r: [r["check_cpu_s"], r["check_other_s"]]}
for part, times_of in parts.items():
    fastest = collections.defaultdict(lambda: collections.defaultdict(list))
    run_median = collections.defaultdict(lambda: collections.defaultdict(dict))
    for r in rows:
        times = times_of(r)
        fastest[r["volume"]][r["build"]] += times
        run_median[r["volume"]][r["run"]][r["build"]] = statistics.median(times)
    print(f"\n{part}\n")
    print("| volume | old, fastest (ms) | new, fastest (ms) | new / old, fastest | new / old, median of runs |")
    print("|---|---|---|---|---|")
    for volume, by_build in fastest.items():
        old, new = min(by_build["old"]), min(by_build["new"])
        ratios = [m["new"] / m["old"] for m in run_median[volume].values() if len(m) == 2]
        print(f"| {volume} | {old * 1e3:.1f} | {new * 1e3:.1f} | {new / old:.2f} | {statistics.median(ratios):.2f} |")
PY
