#!/usr/bin/env python3
"""Renderer benchmark against VTK's CPU ray caster, in one run (docs/benchmarks.md).

For each shared 256-class volume: Keylight's medians of light-volume construction and
ray casting (oblique key light with shadows, headlight with shadows, headlight without
a light volume), then vtkFixedPointVolumeRayCastMapper on the same camera, image size,
sample distance and thread count, and the ratios taken in the same run.

The two renderers are interleaved per volume, so that both see the same machine state:
for each of --repeats rounds, keylight_bench_render for that volume with --ours-repeats (default 1; it
reads and classifies the volume once per round, outside the timed part), then vtk_peer.py
with --peer-repeats timed renders (default 1; its first render, which builds its gradient
encodings, is excluded as before). Per volume the table gives the medians over the rounds
and the medians of the per-round ratios key / VTK and VTK / headlight.

    /usr/bin/python3 tests/bench/run_render_bench.py [--build build] [--data ../shared/data]
        [--repeats 7] [--threads 2] [--out bench-out/render] [--ours-repeats 1] [--peer-repeats 1]
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys

CASES = ("key_shadowed", "headlight_shadowed", "headlight_unshadowed")


def median(values):
    return statistics.median(values)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default=os.environ.get("KEYLIGHT_DATA_DIR", "../shared/data"))
    ap.add_argument("--volumes", default="engine,aneurism,boston_teapot,cthead,chest_ct_lidc,mrbrain")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved rounds per volume")
    ap.add_argument("--ours-repeats", type=int, default=1, help="keylight_bench_render --repeats per round")
    ap.add_argument("--peer-repeats", type=int, default=1, help="timed VTK renders per round (median taken)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--out", default="bench-out/render")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    here = os.path.dirname(os.path.abspath(__file__))
    bench = os.path.join(args.build, "tests", "bench", "keylight_bench_render")

    rows = []
    for name in [v for v in args.volumes.split(",") if v]:
        volume = next(f for f in os.listdir(args.data) if f.startswith(name + "_") and f.endswith(".nrrd"))
        ours_rounds, peer_rounds = [], []
        for r in range(args.repeats):
            cmd = [bench, "--data", args.data, "--volumes", name, "--repeats", str(args.ours_repeats),
                   "--threads", str(args.threads), "--size", str(args.size), "--out", args.out, "--step", "1.0"]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()
            ours_rounds.append(next(json.loads(line) for line in out if line.strip()))
            # The camera file is written by the C++ program in this round; VTK uses the same.
            peer_cmd = ["xvfb-run", "-a", "/usr/bin/python3", os.path.join(here, "vtk_peer.py"),
                        "--volume", os.path.join(args.data, volume), "--tf", os.path.join(args.data, "tf", name + ".json"),
                        "--size", str(args.size), "--repeats", str(args.peer_repeats), "--threads", str(args.threads),
                        "--camera-json", os.path.join(args.out, name + "-camera.json"),
                        "--png", os.path.join(args.out, name + "-vtk.png")]
            peer_rounds.append(json.loads(subprocess.run(peer_cmd, check=True, capture_output=True,
                                                         text=True).stdout.strip().splitlines()[-1]))
            print(f"{name}: round {r + 1}/{args.repeats}", file=sys.stderr)

        # Medians over the rounds, in the shape keylight_bench_render gives for one run.
        ours = {k: v for k, v in ours_rounds[0].items() if k not in CASES}
        ours["repeats"] = args.repeats * args.ours_repeats
        for key in ("read_s", "classify_s", "extinction_grid_s"):
            if key in ours:
                ours[key] = median([o[key] for o in ours_rounds])
        for c in CASES:
            lv = median([o[c]["light_volume_median_s"] for o in ours_rounds])
            rc = median([o[c]["ray_cast_median_s"] for o in ours_rounds])
            ours[c] = {"light_volume_median_s": lv, "ray_cast_median_s": rc, "total_median_s": lv + rc,
                       "total_per_round_s": [o[c]["total_median_s"] for o in ours_rounds]}
        vtk_times = [p["render_median_s"] for p in peer_rounds]
        peer = dict(peer_rounds[-1])
        peer.update({"render_median_s": median(vtk_times), "render_min_s": min(p["render_min_s"] for p in peer_rounds),
                     "render_max_s": max(p["render_max_s"] for p in peer_rounds),
                     "first_render_s": median([p["first_render_s"] for p in peer_rounds]),
                     "rounds": args.repeats, "repeats_per_round": args.peer_repeats,
                     "render_per_round_s": vtk_times})
        key_rounds = [o["key_shadowed"]["total_median_s"] for o in ours_rounds]
        head_rounds = [o["headlight_unshadowed"]["total_median_s"] for o in ours_rounds]
        key_vs_vtk = [k / v for k, v in zip(key_rounds, vtk_times)]
        vtk_vs_head = [v / h for v, h in zip(vtk_times, head_rounds)]
        key = ours["key_shadowed"]
        head = ours["headlight_unshadowed"]
        rows.append({"volume": name, "ours": ours, "vtk": peer, "ours_rounds": ours_rounds, "vtk_rounds": peer_rounds,
                     "key_total_s": key["total_median_s"], "key_light_volume_s": key["light_volume_median_s"],
                     "key_ray_cast_s": key["ray_cast_median_s"], "headlight_s": head["total_median_s"],
                     "headlight_shadowed_s": ours["headlight_shadowed"]["total_median_s"], "vtk_s": peer["render_median_s"],
                     "key_vs_vtk": median(key_vs_vtk), "vtk_vs_headlight": median(vtk_vs_head),
                     "key_vs_vtk_per_round": key_vs_vtk, "vtk_vs_headlight_per_round": vtk_vs_head,
                     "key_vs_vtk_of_medians": key["total_median_s"] / peer["render_median_s"],
                     "vtk_vs_headlight_of_medians": peer["render_median_s"] / head["total_median_s"]})
        print(f"{name}: done", file=sys.stderr)

    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                   "interleaved": True, "rounds": args.repeats, "ours_repeats": args.ours_repeats,
                   "peer_repeats": args.peer_repeats, "rows": rows}, f, indent=1)
    print(f"| volume | key: light volume (ms) | key: ray cast (ms) | key total (ms) | headlight, no light volume (ms) "
          f"| headlight + light volume (ms) | VTK (ms) | key / VTK | VTK / headlight |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['volume']} | {row['key_light_volume_s']*1e3:.1f} | {row['key_ray_cast_s']*1e3:.1f} | "
              f"{row['key_total_s']*1e3:.1f} | {row['headlight_s']*1e3:.1f} | {row['headlight_shadowed_s']*1e3:.1f} | "
              f"{row['vtk_s']*1e3:.1f} | {row['key_vs_vtk']:.2f} | {row['vtk_vs_headlight']:.2f} |")
    print(f"\n{args.repeats} interleaved rounds per volume (keylight_bench_render --repeats {args.ours_repeats}, then vtk_peer.py "
          f"--repeats {args.peer_repeats}); times are medians over the rounds, ratios the medians of the per-round ratios.")


if __name__ == "__main__":
    main()
