#!/usr/bin/python3
"""A plan's cost and result on a large volume against the same view of its 256-class source.

For each NAME (engine, chest_ct_lidc): the scene of the upsampled volume written by
tests/bench/make_large_volumes.py (NAME_512x..._uint8.json), the same scene on the shared
256-class volume (same camera, image, light volumes, transfer function; written into OUT),
and the large volume planned from itself (`--plan-voxels 4096`). Interleaved rounds of the
three plans; per plan the wall time, the plan's own total and the peak RSS (`/usr/bin/time
-v`), then the key light of each and the SSIM of the frames each rig renders on the large
volume against the full-resolution plan's frame.

    /usr/bin/python3 tests/bench/run_plan_level_bench.py [--large bench-out/large] [--data ../shared/data]
        [--keylight build/planner/cli/keylight] [--names engine,chest_ct_lidc] [--size 512]
        [--repeats 5] [--out bench-out/plan-level]
"""
import argparse
import glob
import json
import math
import os
import re
import statistics
import subprocess
import sys

import numpy as np

PLAN_RE = re.compile(r"^time \((\w+)\): key ([\d.]+) s .*total ([\d.]+) s", re.M)


def timed(cmd, log):
    full = ["/usr/bin/time", "-v"] + cmd
    p = subprocess.run(full, capture_output=True, text=True)
    with open(log, "w") as f:
        f.write(" ".join(cmd) + "\n" + p.stdout + p.stderr)
    if p.returncode != 0:
        raise RuntimeError("failed: %s\n%s" % (" ".join(cmd), p.stderr[-2000:]))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1)) * 1024
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)", p.stderr)
    wall_s = (int(wall.group(1) or 0) * 3600 + int(wall.group(2)) * 60 + float(wall.group(3)))
    return p.stdout, wall_s, rss


def key_of(rig_file):
    with open(rig_file) as f:
        rig = json.load(f)
    lights = rig["lights"] if isinstance(rig, dict) else rig
    key = next(l for l in lights if l.get("role", "key") == "key")
    return float(key["longitude"]), float(key["latitude"])


def eye_vector(lon_deg, lat_deg):
    # Latitude from the view direction toward the eye (0 = headlight), longitude in the image plane.
    lon, lat = math.radians(lon_deg), math.radians(lat_deg)
    return np.array([math.sin(lat) * math.cos(lon), math.sin(lat) * math.sin(lon), math.cos(lat)])


def angle_deg(a, b):
    return math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(eye_vector(*a), eye_vector(*b)))))))


def read_png(path):
    """The PNG as floats in [0, 1] (through oiiotool's binary PPM, which numpy reads)."""
    ppm = path + ".ppm"
    subprocess.run(["oiiotool", path, "-d", "uint8", "-o", ppm], check=True)
    with open(ppm, "rb") as f:
        data = f.read()
    fields, offset = [], 0
    while len(fields) < 4:  # magic, width, height, maximum; whitespace-separated
        while data[offset:offset + 1].isspace():
            offset += 1
        end = offset
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[offset:end])
        offset = end
    width, height = int(fields[1]), int(fields[2])
    pixels = np.frombuffer(data, dtype=np.uint8, count=width * height * 3, offset=offset + 1)
    os.remove(ppm)
    return pixels.reshape(height, width, 3).astype(np.float64) / 255.0


def ssim(a, b):
    """SSIM of the luminance of two images (8x8 box windows, the usual constants)."""
    ya = a[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    yb = b[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    k = 8
    h, w = (ya.shape[0] // k) * k, (ya.shape[1] // k) * k
    wa = ya[:h, :w].reshape(h // k, k, w // k, k)
    wb = yb[:h, :w].reshape(h // k, k, w // k, k)
    ma, mb = wa.mean(axis=(1, 3)), wb.mean(axis=(1, 3))
    va, vb = wa.var(axis=(1, 3)), wb.var(axis=(1, 3))
    cov = ((wa - ma[:, None, :, None]) * (wb - mb[:, None, :, None])).mean(axis=(1, 3))
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    s = ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma ** 2 + mb ** 2 + c1) * (va + vb + c2))
    return float(s.mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--large", default="bench-out/large")
    ap.add_argument("--data", default=os.environ.get("KEYLIGHT_DATA_DIR", "../shared/data"))
    ap.add_argument("--keylight", default="build/planner/cli/keylight")
    ap.add_argument("--names", default="engine,chest_ct_lidc")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="bench-out/plan-level")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for name in args.names.split(","):
        large = sorted(glob.glob(os.path.join(args.large, "%s_%dx*_uint8.json" % (name, args.size))))
        if not large:
            print("no %d-class scene for %s in %s" % (args.size, name, args.large), file=sys.stderr)
            continue
        with open(large[0]) as f:
            scene = json.load(f)
        source = glob.glob(os.path.join(args.data, name + "_*.nrrd"))[0]
        small = dict(scene, volume=os.path.abspath(source))
        small_file = os.path.join(args.out, name + "-256.json")
        with open(small_file, "w") as f:
            json.dump(small, f, indent=1)
        variants = {"level": (large[0], []), "source_256": (small_file, []), "full": (large[0], ["--plan-voxels", "4096"])}
        runs = {v: [] for v in variants}
        for r in range(args.repeats):
            for v, (scene_file, extra) in variants.items():
                rig = os.path.join(args.out, "%s-%s-rig.json" % (name, v))
                out, wall, rss = timed([args.keylight, "plan", scene_file, "-o", rig, "-q"] + extra,
                                       os.path.join(args.out, "%s-%s-r%d.log" % (name, v, r)))
                m = PLAN_RE.search(out)
                runs[v].append({"wall_s": wall, "plan_s": float(m.group(3)), "key_s": float(m.group(2)), "rss": rss})
            print("%s round %d done" % (name, r), file=sys.stderr)
        keys = {v: key_of(os.path.join(args.out, "%s-%s-rig.json" % (name, v))) for v in variants}
        images = {}
        for v in variants:
            png = os.path.join(args.out, "%s-%s.png" % (name, v))
            subprocess.run([args.keylight, "render", large[0], "--rig", os.path.join(args.out, "%s-%s-rig.json" % (name, v)),
                            "-o", png, "-q"], check=True)
            images[v] = read_png(png)
        row = {"volume": name, "large_scene": large[0]}
        for v in variants:
            row[v] = {"plan_s_median": statistics.median(x["plan_s"] for x in runs[v]),
                      "wall_s_median": statistics.median(x["wall_s"] for x in runs[v]),
                      "rss_max": max(x["rss"] for x in runs[v]), "key": keys[v], "runs": runs[v],
                      "key_angle_vs_full_deg": angle_deg(keys[v], keys["full"]),
                      "ssim_vs_full": ssim(images[v], images["full"])}
        # Paired per round: the level's plan time over the 256-class plan's, and over the full plan's.
        row["level_vs_256"] = statistics.median(a["plan_s"] / b["plan_s"] for a, b in zip(runs["level"], runs["source_256"]))
        row["level_vs_full"] = statistics.median(a["plan_s"] / b["plan_s"] for a, b in zip(runs["level"], runs["full"]))
        rows.append(row)
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(rows, f, indent=1)
    print("command: " + " ".join(sys.argv))
    print("| volume | plan | plan total (s) | wall (s) | peak RSS (MB) | key (lon, lat) | key vs full (deg) | SSIM vs full |")
    print("|---|---|---|---|---|---|---|---|")
    for row in rows:
        for v in ("level", "source_256", "full"):
            x = row[v]
            print("| %s | %s | %.3f | %.2f | %.0f | (%.1f, %.1f) | %.1f | %.4f |" % (
                row["volume"], v, x["plan_s_median"], x["wall_s_median"], x["rss_max"] / 1e6, x["key"][0], x["key"][1],
                x["key_angle_vs_full_deg"], x["ssim_vs_full"]))
        print("| %s | paired ratios | level / 256-class %.2f, level / full %.2f | | | | | |" % (
            row["volume"], row["level_vs_256"], row["level_vs_full"]))


if __name__ == "__main__":
    main()
