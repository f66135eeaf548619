#!/usr/bin/env python3
"""Median table of docs/bench-results/speed-accuracy.csv (docs/speed-accuracy.md):
one row per series and value, medians over the views of plan time, key angle, regret,
MAD and 1 - SSIM, and the number of views where the key is the default's.

usage: speed_accuracy_table.py CSV [AZIMUTH]   (AZIMUTH: only the views of that camera frame)"""
import csv, sys, statistics as st
rows = list(csv.DictReader(open(sys.argv[1])))
if len(sys.argv) > 2:
    rows = [r for r in rows if float(r["azimuth"]) == float(sys.argv[2])]
views = sorted({(r["volume"], r["azimuth"]) for r in rows})
default_key = {(r["volume"], r["azimuth"]): (r["key_lon_deg"], r["key_lat_deg"]) for r in rows if r["series"] == "default"}
groups = {}
for r in rows:
    groups.setdefault((r["series"], float(r["value"])), []).append(r)
order = ["reference", "default", "coarse_to_fine", "key_n", "accessory_n", "basis", "light_volume", "normal_table", "view",
         "aperture", "light_volume_from_scene", "accurate_check", "accurate_check_no_climb", "accurate_key_n",
         "accurate_coarse_to_fine"]
order += sorted({r["series"] for r in rows} - set(order))  # any series not listed above, last
print("%d views: %s" % (len(views), ", ".join("%s/%s" % v for v in views)))
print("| series | value | views | plan s (median) | key angle deg | regret | MAD | 1 - SSIM | same key as default |")
print("|---|---|---|---|---|---|---|---|---|")
for series in order:
    for (s, v), g in sorted(groups.items(), key=lambda kv: kv[0][1]):
        if s != series: continue
        med = lambda k: st.median(float(x[k]) for x in g)
        same = sum(1 for x in g if (x["key_lon_deg"], x["key_lat_deg"]) == default_key.get((x["volume"], x["azimuth"])))
        print("| %s | %g | %d | %.3f | %.2f | %.4f | %.2f | %.4f | %d |" % (s, v, len(g), med("plan_s"), med("key_angle_deg"),
              med("regret"), med("mad"), 1 - med("ssim"), same))
