#!/usr/bin/env python3
"""One process against `mpirun -n RANKS` on the same animation, interleaved per round
(one, ranks, one, ranks, ...) so that each round's ratio is taken on the same machine state
(docs/benchmarks.md, "Distributed animation"). Every run starts from an empty output
folder. Per run: wall time, each stage's time from keylight's own time line, the ranks'
balance line, and each process's peak RSS (/usr/bin/time -v around every rank). Checks
that every run's lightpath.json, search volume and frames are byte-identical to the first
one-process run's. Prints a Markdown table and writes --json.

    tests/bench/run_distributed_bench.py build/planner/cli/keylight --rounds 3 \
        --json docs/bench-results/distributed.jsonl
"""
import argparse
import hashlib
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path


def digest(folder: Path) -> str:
    """One hash over the outputs that must be byte-identical."""
    h = hashlib.sha256()
    names = ["lightpath.json", "search_volume.json", "search_volume.raw"]
    names += sorted(str(p.relative_to(folder)) for p in (folder / "frames").glob("*.png"))
    for name in names:
        h.update(name.encode())
        h.update((folder / name).read_bytes())
    return h.hexdigest()


def peak_rss_mib(time_file: Path) -> float:
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", time_file.read_text())
    return int(m.group(1)) / 1024.0 if m else float("nan")


def run(keylight: str, args: list, out: Path, ranks: int, mpiexec: str, work: Path) -> dict:
    shutil.rmtree(out, ignore_errors=True)
    times = work / f"time-{out.name}"
    shutil.rmtree(times, ignore_errors=True)
    times.mkdir(parents=True)
    # Each rank under its own /usr/bin/time, so that every process's peak RSS is seen.
    wrapped = ["sh", "-c", f'exec /usr/bin/time -v -o "{times}/rank-${{OMPI_COMM_WORLD_RANK:-0}}.txt" "$@"', "sh",
               keylight]
    cmd = wrapped + ["animate"] + args + ["-o", str(out)]
    if ranks > 1:
        launcher = [mpiexec, "-n", str(ranks), "--oversubscribe"]
        if os.getuid() == 0:
            launcher.append("--allow-run-as-root")
        cmd = launcher + cmd
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit(f"run failed ({' '.join(cmd)}):\n{p.stderr}")
    line = next(l for l in p.stdout.splitlines() if l.startswith("time:"))
    stage = {k: float(v) for k, v in re.findall(r"(slices|path|accessory lights|frames) ([0-9.]+) s", line)}
    balance = next((l for l in p.stdout.splitlines() if l.startswith("ranks:")), "")
    busy = [float(x) for x in re.findall(r"(\d+)%", balance.split(" of ")[0])] if balance else []
    rss = [peak_rss_mib(f) for f in sorted(times.glob("rank-*.txt"))]
    return {"ranks": ranks, "wall_s": wall, "stages_s": stage, "busy_percent": busy, "peak_rss_mib": rss,
            "digest": digest(out)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("keylight")
    ap.add_argument("--scene", default="scenes/engine-orbit.json")
    ap.add_argument("--fps", default="12")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--mpiexec", default=shutil.which("mpiexec") or "mpiexec")
    ap.add_argument("--work", default="bench-out/distributed")
    ap.add_argument("--json", help="append one JSON line per run here")
    a = ap.parse_args()
    work = Path(a.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    args = [a.scene, "--fps", a.fps, "--no-video", "-q"]
    runs = []
    for r in range(a.rounds):
        for ranks in (1, a.ranks):
            res = run(a.keylight, args, work / f"out-{ranks}-{r}", ranks, a.mpiexec, work)
            res["round"] = r
            runs.append(res)
            print(f"round {r} ranks {ranks}: {res['wall_s']:.1f} s, stages {res['stages_s']}, busy "
                  f"{res['busy_percent']}, peak RSS {[round(x) for x in res['peak_rss_mib']]} MiB", file=sys.stderr)
    reference = runs[0]["digest"]
    identical = all(r["digest"] == reference for r in runs)
    one = [r for r in runs if r["ranks"] == 1]
    many = [r for r in runs if r["ranks"] == a.ranks]
    speedups = [o["wall_s"] / m["wall_s"] for o, m in zip(one, many)]
    print(f"| processes | wall (s), median | slices | path | accessory lights | frames | busy per rank | peak RSS per "
          f"process (MiB) |")
    print("|---|---|---|---|---|---|---|---|")
    for group in (one, many):
        med = lambda key: statistics.median(r["stages_s"].get(key, 0.0) for r in group)
        busy = group[len(group) // 2]["busy_percent"]
        rss = [round(statistics.median(r["peak_rss_mib"][i] for r in group)) for i in range(len(group[0]["peak_rss_mib"]))]
        print(f"| {group[0]['ranks']} | {statistics.median(r['wall_s'] for r in group):.1f} | {med('slices'):.1f} | "
              f"{med('path'):.2f} | {med('accessory lights'):.1f} | {med('frames'):.1f} | "
              f"{', '.join(f'{b:.0f} %' for b in busy) if busy else '-'} | {', '.join(map(str, rss))} |")
    print(f"\nspeed-up per round (one-process wall / {a.ranks}-rank wall): "
          f"{', '.join(f'{s:.2f}' for s in speedups)}; median {statistics.median(speedups):.2f}")
    print(f"outputs byte-identical across all {len(runs)} runs: {'yes' if identical else 'NO'}")
    if a.json:
        with open(a.json, "a") as f:
            for r in runs:
                f.write(json.dumps(r) + "\n")
    if not identical:
        sys.exit(1)


if __name__ == "__main__":
    main()
