#!/usr/bin/env python3
"""How noisy an animation's objective slices are, and how the light path follows them.

usage: lightpath_noise.py OUT [OUT ...]

Each OUT is a `keylight animate` output folder (lightpath.json, search_volume.json/.raw).
Prints per folder:
- slice noise: per frame t (not the first or last), the mean over the grid nodes of
  |C_t - (C_{t-1} + C_{t+1}) / 2| over the mean of C_t, then the median over frames. A
  smooth change of the slices with the camera (linear over three frames) gives 0; noise
  from frame to frame, as the aliasing of docs/stability.md section 4, does not;
- optimum jump: the angle (world frame) between the per-frame optima of adjacent frames,
  median and 90th percentile, and how many exceed 10 deg;
- path: its summed C_key over the per-frame optima's (each on its own objective, so not
  comparable across objectives), the largest step, and the median angle from each
  frame's key to its optimum.
docs/animation.md ("Sub-pixel phases") reports this for the engine orbit.
"""
import json
import math
import statistics
import sys

import numpy as np


def angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def report(out):
    path = json.load(open(f"{out}/lightpath.json"))
    header = json.load(open(f"{out}/search_volume.json"))
    g = header["grid"]
    v = np.fromfile(f"{out}/{header['data_file']}", dtype="<f4").reshape(header["frame_count"], g["lat_count"],
                                                                          g["lon_count"])
    second = np.abs(v[1:-1] - 0.5 * (v[:-2] + v[2:])).mean(axis=(1, 2)) / v[1:-1].mean(axis=(1, 2))
    frames = path["frames"]
    optima = [f["optimum"]["world"] for f in frames]
    keys = [f["key"]["world"] for f in frames]
    jumps = [angle_deg(optima[i], optima[i + 1]) for i in range(len(optima) - 1)]
    steps = [angle_deg(keys[i], keys[i + 1]) for i in range(len(keys) - 1)]
    to_optimum = [angle_deg(k, o) for k, o in zip(keys, optima)]
    print(f"{out}: {len(frames)} frames; slice noise {statistics.median(second):.4f}; "
          f"optimum jump median {statistics.median(jumps):.1f} deg, p90 {np.percentile(jumps, 90):.1f}, "
          f"{sum(j > 10.0 for j in jumps)} of {len(jumps)} over 10 deg; "
          f"path {100.0 * path['total_value'] / path['independent_total_value']:.1f} % of the optima, "
          f"largest step {max(steps):.2f} deg, key to optimum median {statistics.median(to_optimum):.1f} deg")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for folder in sys.argv[1:]:
        report(folder)
