#!/usr/bin/env python3
"""Markdown tables of docs/stability.md section 4 from keylight_bench_key_stability's JSON lines.

usage: key_stability_tables.py RUN.jsonl [OTHER.jsonl LABEL ...]
       key_stability_tables.py --supersample RUN_M2.jsonl RUN_M4.jsonl ...  (--supersample M runs)

RUN is the default objective's run. Prints:
  1. per volume and setting, the accurate planner's key: its angle to the reference
     setting's key (view 128^2, light volume 128^3), the reference objective's regret at
     it, and the SSIM of its rendering against the reference key's;
  2. per volume and setting, the angle between the simplified and the accurate key in
     that setting (the agreement target's angle), with the count of settings within 5 deg;
  3. for each OTHER run (another reading), the largest move of the accurate key over the
     view-buffer settings per volume beside RUN's.
"""
import json
import sys


def lines(path):
    return [json.loads(l) for l in open(path) if l.strip()]


def by_volume(rows):
    out = {}
    for r in rows:
        out.setdefault(r["volume"], []).append(r)
    return out


if sys.argv[1] == "--supersample":
    runs = [lines(f) for f in sys.argv[2:]]
    head = ["volume"]
    for r in runs:
        k = r[0]["phases_per_set"]
        head += ["%d single phases: largest angle (deg) / lowest SSIM" % (2 * k),
                 "means over 2 sets of %d: keys" % k, "angle (deg) / SSIM" % ()]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    vols = [j["volume"] for j in runs[0]]
    for v in vols:
        cells = [v]
        for r in runs:
            j = next(x for x in r if x["volume"] == v)
            cells += ["%.1f / %.3f" % (j["single_phases_largest_angle_deg"], j["single_phases_lowest_ssim"]),
                      "(%.1f, %.1f), (%.1f, %.1f)" % (j["mean_over_p"]["lon_deg"], j["mean_over_p"]["lat_deg"],
                                                    j["mean_over_q"]["lon_deg"], j["mean_over_q"]["lat_deg"]),
                      "**%.1f** / %.4f" % (j["means_angle_deg"], j["means_ssim"])]
        print("| " + " | ".join(cells) + " |")
    # Runs with the simplified planner on the same phases (averaged_agreement).
    for r in runs:
        if "averaged_agreement" not in r[0]:
            continue
        k = r[0]["phases_per_set"]
        print("\n### The two planners on the same phases (%d per set)" % k)
        print("| volume | single phases within 5 deg: search / with the check | averaged over P: search, with the check (deg / SSIM) | averaged over Q: search, with the check (deg / SSIM) |")
        print("|---|---|---|---|")
        for j in r:
            a = j["single_phase_agreement_within_5deg"]
            cells = [j["volume"], "%d / %d of %d" % (a["search"], a["with_check"], a["phases"])]
            for side in j["averaged_agreement"]:
                cells.append("%.1f / %.3f, **%.1f** / %.3f" % (
                    side["simplified_search"]["angle_deg"], side["simplified_search"]["ssim"],
                    side["simplified_with_check"]["angle_deg"], side["simplified_with_check"]["ssim"]))
            print("| " + " | ".join(cells) + " |")
    sys.exit(0)

main = by_volume(lines(sys.argv[1]))
others = [(sys.argv[i + 1], by_volume(lines(sys.argv[i]))) for i in range(2, len(sys.argv) - 1, 2)]
settings = [r["setting"] for r in next(iter(main.values()))]

print("### The accurate key in each setting: angle to the reference key (deg) / regret / SSIM")
print("| volume | " + " | ".join(settings) + " |")
print("|---|" + "---|" * len(settings))
for volume, rows in main.items():
    cells = []
    for r in rows:
        a = r["accurate"]
        cells.append("%.1f / %.1f %% / %.3f" % (a["angle_to_reference_deg"], 100 * a["reference_regret"],
                                               a["ssim_to_reference"]))
    print("| %s | %s |" % (volume, " | ".join(cells)))

print("\n### Simplified against accurate in each setting: angle (deg)")
print("| volume | " + " | ".join(settings) + " | within 5 deg |")
print("|---|" + "---|" * (len(settings) + 1))
for volume, rows in main.items():
    within = sum(r["simplified_to_accurate_deg"] <= 5.0 for r in rows)
    print("| %s | %s | %d of %d |" % (volume, " | ".join("%.1f" % r["simplified_to_accurate_deg"] for r in rows),
                                      within, len(rows)))

if others:
    # Over the view-buffer settings only, which every run has.
    print("\n### Largest move of the accurate key over the view buffers (deg) / lowest SSIM, by reading")
    print("| volume | default | " + " | ".join(label for label, _ in others) + " |")
    print("|---|---|" + "---|" * len(others))
    for volume, rows in main.items():
        def worst(rs):
            rs = [r for r in rs if r["setting"].startswith("view")]
            return "%.1f / %.3f" % (max(r["accurate"]["angle_to_reference_deg"] for r in rs),
                                    min(r["accurate"]["ssim_to_reference"] for r in rs))
        cells = [worst(rows)] + [worst(o[volume]) if volume in o else "" for _, o in others]
        print("| %s | %s |" % (volume, " | ".join(cells)))
