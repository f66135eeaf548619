#!/usr/bin/env bash
# Two builds' `keylight plan` time (keylight_bench_plan_speed, its defaults, 2 threads) on
# the eight shared volumes: the builds take turns, RUNS runs each of 3 repeats per volume,
# in the order old, new, new, old, old, new, ... (on a loaded machine whichever build runs
# second in a pair can gain from it; the alternation cancels that).
# Prints, per volume, each build's median plan time over its runs, their ratio, and the
# median over the runs of the per-run ratios, with the new build's parts; the raw lines
# go to OUT.
#
#   tests/bench/ab_plan_speed.sh OLD_BENCH NEW_BENCH [OUT] [RUNS]
#
# OLD_BENCH and NEW_BENCH: the keylight_bench_plan_speed of each build. Run from the
# repository root (the data folder: KEYLIGHT_DATA_DIR, else ../shared/data).
set -euo pipefail
old=$1 new=$2 out=${3:-bench-out/ab-plan-speed.jsonl} runs=${4:-3}
volumes=engine,aneurism,boston_teapot,cthead,chest_ct_lidc,mrbrain,neghip,mri_head_ch2
mkdir -p "$(dirname "$out")"
: > "$out"
for run in $(seq "$runs"); do
  order="old new"; (( run % 2 == 0 )) && order="new old"
  for side in $order; do
    bin=$old; [[ $side == new ]] && bin=$new
    "$bin" --repeats 3 --threads 2 --volumes "$volumes" 2> /dev/null |
      sed "s/^{/{\"build\":\"$side\",\"run\":$run,/" >> "$out"
  done
done
/usr/bin/python3 - "$out" <<'PY'
import collections, json, statistics, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
by = collections.defaultdict(lambda: collections.defaultdict(dict))
for r in rows:
    by[r["volume"]][r["run"]][r["build"]] = r
ms = lambda rs, key: statistics.median(r[key] for r in rs) * 1e3
print("| volume | old plan (ms) | new plan (ms) | new / old | new / old, median of runs "
      "| new: view | 13 light volumes | key search | accurate check | fill | detail |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for volume, runs in by.items():
    old = [r["old"] for r in runs.values() if "old" in r]
    new = [r["new"] for r in runs.values() if "new" in r]
    ratios = [r["new"]["plan_total_s"] / r["old"]["plan_total_s"] for r in runs.values() if len(r) == 2]
    search = statistics.median(r["key_s"] - r["key_check_s"] for r in new) * 1e3
    print(f"| {volume} | {ms(old, 'plan_total_s'):.0f} | {ms(new, 'plan_total_s'):.0f} "
          f"| {ms(new, 'plan_total_s') / ms(old, 'plan_total_s'):.2f} | {statistics.median(ratios):.2f} "
          f"| {ms(new, 'view_s'):.0f} | {ms(new, 'basis_s'):.0f} | {search:.0f} | {ms(new, 'key_check_s'):.0f} "
          f"| {ms(new, 'fill_s'):.0f} | {ms(new, 'detail_s'):.0f} |")
PY
