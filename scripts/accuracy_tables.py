#!/usr/bin/env python3
"""Markdown tables of docs/accuracy.md from keylight_bench_planner's JSON lines.

usage: accuracy_tables.py MAIN.json [COMPARE.json]

MAIN is the run the tables describe; COMPARE (optional) another run of the same volumes
(e.g. another --basis), whose angle / regret / SSIM are given beside MAIN's. Prints:
  1. simplified against accurate (keys, angle, regret, MAD, SSIM, lights, targets);
  2. times per side (the paper's Table 1 split);
  3. the fill stage: which stop rule ended it and the candidate it turned down;
  4. baselines and the planned rigs: proxies and key terms.
"""
import json
import sys


def lines(path):
    return [json.loads(l) for l in open(path) if l.strip()]


def key(d):
    return "%.1f, %.1f" % (d["lon_deg"], d["lat_deg"])


def mark(ok):
    return "" if ok else " ✗"


main = lines(sys.argv[1])
compare = {j["volume"]: j for j in lines(sys.argv[2])} if len(sys.argv) > 2 else {}

print("### Simplified against accurate")
keys_only = all("ssim_keys_only" in j["comparison"] for j in main)  # runs since 2026-12-18 13:20
head = ["volume", "simplified key", "accurate key", "angle (deg)", "regret", "reverse regret", "MAD (0-255)", "SSIM"]
head += ["SSIM, key lights alone"] if keys_only else []
head += ["lights simp. / acc. (key+fill+detail)"]
if compare:
    head.append("other run: angle / regret / SSIM")
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
met = 0
for j in main:
    c, s, a = j["comparison"], j["simplified"]["rig"], j["accurate"]["rig"]
    t = c["targets"]
    met += all(t.values())
    row = [j["volume"], key(s["key"]), key(a["key"]), "%.1f%s" % (c["key_angle_deg"], mark(t["angle_le_5"])),
           "%.1f %%%s" % (100 * c["regret"], mark(t["regret_le_2pct"])),
           "%.1f %%" % (100 * c["simplified_regret_of_accurate_key"]), "%.2f" % c["mean_abs_diff_srgb"],
           "%.4f%s" % (c["ssim"], mark(t["ssim_ge_0_98"]))]
    row += ["%.4f" % c["ssim_keys_only"]] if keys_only else []
    row += ["1+%d+%d / 1+%d+%d" % (len(s["fills"]), len(s["details"]), len(a["fills"]), len(a["details"]))]
    if compare:
        o = compare.get(j["volume"])
        row.append("%.1f / %.1f %% / %.4f" % (o["comparison"]["key_angle_deg"], 100 * o["comparison"]["regret"],
                                            o["comparison"]["ssim"]) if o else "")
    print("| " + " | ".join(row) + " |")
print("\nAll three targets met on %d of %d volumes." % (met, len(main)))

print("\n### Times (s)")
print("| volume | view samples | simplified: basis | key | fill | detail | total | accurate: key | fill | detail | total | accurate / simplified |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for j in main:
    s, a = j["simplified"]["time_s"], j["accurate"]["time_s"]
    print("| %s | %d | %.2f | %.2f | %.2f | %.2f | %.2f | %.1f | %.1f | %.1f | %.1f | %.0fx |" % (
        j["volume"], j["samples"], s["basis"], s["key"], s["fill"], s["detail"], s["total"], a["key"], a["fill"],
        a["detail"], a["total"], a["total"] / s["total"]))

print("\n### The fill stage")
print("| volume | side | fills | stop rule | C_fill without a fill (S, P) | best candidate turned down: dir, intensity | its S, P, C |")
print("|---|---|---|---|---|---|---|")
for j in main:
    for side in ("simplified", "accurate"):
        r = j[side]["rig"]
        w, rj = r["fill_without"], r["fill_rejected"]
        print("| %s | %s | %d | %s | %.3f (%.2f, %.3f) | %s | %s |" % (
            j["volume"], side, len(r["fills"]), r["fill_stop"], w["C"], w["S"], w["P"],
            "%s, %.3f" % (key(rj["dir"]), rj["intensity"]) if rj else "-",
            "%.2f, %.3f, %.3f" % (rj["S"], rj["P"], rj["C"]) if rj else "-"))

print("\n### Baselines and the planned rig")
print("| volume | rig | key (lon, lat) | relief | relief / luma | dark share | mean Y (0-255) | C_key | C_local | C_shadow | C_aerial | pairs |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
names = [("headlight", "headlight"), ("lightkit", "lightkit*"), ("four", "four*"), ("butterfly", "butterfly"),
         ("planned", "planned (simplified)"), ("planned_accurate", "planned (accurate)")]
relief_ok = dark_ok = 0
for j in main:
    b = j["baselines"]
    hl, lk = b["headlight"]["proxies"], b["lightkit"]["proxies"]
    for i, (k, label) in enumerate(names):
        p, t = b[k]["proxies"], b[k]["key_terms"]
        r_mark = mark(p["relief"] > hl["relief"]) if k == "planned" else ""
        d_mark = mark(p["dark_share"] <= lk["dark_share"]) if k == "planned" else ""
        print("| %s | %s | %s | %.2f%s | %.3f | %.1f %%%s | %.0f | %.2f | %.2f | %.2f | %.2f | %d |" % (
            j["volume"] if i == 0 else "", label, key(b[k]["key_dir"]), p["relief"], r_mark, p["relief_relative"],
            100 * p["dark_share"], d_mark, p["mean_luma8"], t["key"], t["local"], t["shadow"], t["aerial"],
            t["shadow_pairs"]))
    relief_ok += b["planned"]["proxies"]["relief"] > hl["relief"]
    dark_ok += b["planned"]["proxies"]["dark_share"] <= lk["dark_share"]
print("\nRelief above the headlight on %d of %d; dark share at most the light kit's on %d of %d." % (
    relief_ok, len(main), dark_ok, len(main)))
