#!/usr/bin/env python3
"""Error of --slice-spacing (docs/animation.md "Slice spacing"): compares light paths
planned from interpolated slices with the path planned from every frame's exact slice.

usage: slice_spacing_error.py FULL_OUT SPACED_OUT [SPACED_OUT ...]

For each spaced run: the keyframe count, the objective its path keeps on the exact
slices (sum over frames of the exact C_key at its grid node, over the full path's sum),
and the angle between its key light and the full path's per frame (mean, max)."""
import json, math, struct, sys, os

def load_volume(out):
    h = json.load(open(os.path.join(out, "search_volume.json")))
    g = h["grid"]; n = g["lat_count"] * g["lon_count"]
    raw = open(os.path.join(out, h["data_file"]), "rb").read()
    vals = struct.unpack("<%df" % (len(raw) // 4), raw)
    return [vals[k * n:(k + 1) * n] for k in range(h["frame_count"])]

def angle(a, b):
    d = sum(x * y for x, y in zip(a, b)); c = [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]]
    return math.degrees(math.atan2(math.sqrt(sum(x * x for x in c)), d))

full_dir = sys.argv[1]
exact = load_volume(full_dir)
full = json.load(open(os.path.join(full_dir, "lightpath.json")))
full_total = sum(exact[k][f["key"]["node"]] for k, f in enumerate(full["frames"]))
print("| spacing (deg) | exact slices | objective kept (% of every-frame path) | key angle to every-frame path, mean / max (deg) |")
print("|---|---|---|---|")
print("| 0 | %d | 100.0 | 0 / 0 |" % len(full["frames"]))
for d in sys.argv[2:]:
    p = json.load(open(os.path.join(d, "lightpath.json")))
    kept = sum(exact[k][f["key"]["node"]] for k, f in enumerate(p["frames"])) / full_total
    ang = [angle(f["key"]["world"], g["key"]["world"]) for f, g in zip(p["frames"], full["frames"])]
    keys = sum(1 for f in p["frames"] if f.get("slice", "computed") == "computed")
    print("| %g | %d | %.1f | %.1f / %.1f |" % (p["slice_spacing_deg"], keys, 100 * kept, sum(ang) / len(ang), max(ang)))
