#!/usr/bin/env python3
"""The best local maxima of two key-light slices of one view, each with the other's value there.

usage: slice_maxima.py SIMPLIFIED.json ACCURATE.json [COUNT]

The slices are keylight_bench_planner's NAME_slice_{simplified,accurate}.json (C_key per
node, value[lat_index * lon_count + lon_index]). Prints, for each slice, its COUNT (default
12) best local maxima (8-neighbourhood, longitude not wrapping: the key grid spans [0, pi]),
with their value relative to the slice's maximum and the other slice's value there, and,
over the box of the accurate maxima listed, the range of simplified / accurate. This is
where docs/accuracy.md's reading of chest_ct_lidc's plateau comes from.
"""
import json
import sys


def load(path):
    j = json.load(open(path))
    n_lon, n_lat, step = j["lon_count"], j["lat_count"], j["step_deg"]
    v = j["key"]
    return [[v[b * n_lon + a] for a in range(n_lon)] for b in range(n_lat)], step


simplified, step = load(sys.argv[1])
accurate, _ = load(sys.argv[2])
count = int(sys.argv[3]) if len(sys.argv) > 3 else 12
n_lat, n_lon = len(accurate), len(accurate[0])


def maxima(v):
    out = []
    for b in range(n_lat):
        for a in range(n_lon):
            around = [v[b + db][a + da] for db in (-1, 0, 1) for da in (-1, 0, 1)
                      if (da or db) and 0 <= b + db < n_lat and 0 <= a + da < n_lon]
            if all(x <= v[b][a] for x in around):
                out.append((v[b][a], a, b))
    return sorted(out, reverse=True)[:count]


for name, v, other in (("simplified", simplified, accurate), ("accurate", accurate, simplified)):
    top = max(max(row) for row in v)
    print("%s slice: its %d best local maxima (lon, lat deg): value / max, the other slice's value" % (name, count))
    for x, a, b in maxima(v):
        print("  (%5.1f, %4.1f)  %.4f  %.4f / %.4f" % (a * step, b * step, x / top, x, other[b][a]))

acc = maxima(accurate)
a0, a1 = min(a for _, a, _ in acc), max(a for _, a, _ in acc)
b0, b1 = min(b for _, _, b in acc), max(b for _, _, b in acc)
ratios = [simplified[b][a] / accurate[b][a] for b in range(b0, b1 + 1) for a in range(a0, a1 + 1) if accurate[b][a] > 0]
print("accurate maxima within %.1f %% of the maximum, over lon %.1f-%.1f, lat %.1f-%.1f deg" % (
    100 * (1 - acc[-1][0] / acc[0][0]), a0 * step, a1 * step, b0 * step, b1 * step))
print("simplified / accurate over that box: %.3f-%.3f" % (min(ratios), max(ratios)))
