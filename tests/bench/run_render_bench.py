#!/usr/bin/env python3
"""Renderer benchmark against VTK's CPU ray caster, in one run (docs/benchmarks.md).

For each shared 256-class volume: Keylight's medians of light-volume construction and
ray casting (oblique key light with shadows, headlight with shadows, headlight without
a light volume), then vtkFixedPointVolumeRayCastMapper on the same camera, image size,
sample distance and thread count, and the ratios taken in the same run.

    /usr/bin/python3 tests/bench/run_render_bench.py [--build build] [--data ../shared/data]
        [--repeats 7] [--threads 2] [--out bench-out/render]
"""
import argparse
import json
import os
import platform
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default=os.environ.get("KEYLIGHT_DATA_DIR", "../shared/data"))
    ap.add_argument("--volumes", default="engine,aneurism,boston_teapot,cthead,chest_ct_lidc,mrbrain")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--out", default="bench-out/render")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    here = os.path.dirname(os.path.abspath(__file__))

    bench = os.path.join(args.build, "tests", "bench", "keylight_bench_render")
    cmd = [bench, "--data", args.data, "--volumes", args.volumes, "--repeats", str(args.repeats),
           "--threads", str(args.threads), "--size", str(args.size), "--out", args.out, "--step", "1.0"]
    ours = [json.loads(line) for line in subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()]

    rows = []
    for r in ours:
        name = r["volume"]
        volume = next(f for f in os.listdir(args.data) if f.startswith(name + "_") and f.endswith(".nrrd"))
        peer_cmd = ["xvfb-run", "-a", "/usr/bin/python3", os.path.join(here, "vtk_peer.py"),
                    "--volume", os.path.join(args.data, volume), "--tf", os.path.join(args.data, "tf", name + ".json"),
                    "--size", str(args.size), "--repeats", str(args.repeats), "--threads", str(args.threads),
                    "--camera-json", os.path.join(args.out, name + "-camera.json"),
                    "--png", os.path.join(args.out, name + "-vtk.png")]
        peer = json.loads(subprocess.run(peer_cmd, check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1])
        vtk = peer["render_median_s"]
        key = r["key_shadowed"]
        head = r["headlight_unshadowed"]
        rows.append({"volume": name, "ours": r, "vtk": peer,
                     "key_total_s": key["total_median_s"], "key_light_volume_s": key["light_volume_median_s"],
                     "key_ray_cast_s": key["ray_cast_median_s"], "headlight_s": head["total_median_s"],
                     "headlight_shadowed_s": r["headlight_shadowed"]["total_median_s"], "vtk_s": vtk,
                     "key_vs_vtk": key["total_median_s"] / vtk, "vtk_vs_headlight": vtk / head["total_median_s"]})
        print(f"{name}: done", file=sys.stderr)

    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "rows": rows}, f, indent=1)
    print(f"| volume | key: light volume (ms) | key: ray cast (ms) | key total (ms) | headlight, no light volume (ms) "
          f"| headlight + light volume (ms) | VTK (ms) | key / VTK | VTK / headlight |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['volume']} | {row['key_light_volume_s']*1e3:.1f} | {row['key_ray_cast_s']*1e3:.1f} | "
              f"{row['key_total_s']*1e3:.1f} | {row['headlight_s']*1e3:.1f} | {row['headlight_shadowed_s']*1e3:.1f} | "
              f"{row['vtk_s']*1e3:.1f} | {row['key_vs_vtk']:.2f} | {row['vtk_vs_headlight']:.2f} |")


if __name__ == "__main__":
    main()
