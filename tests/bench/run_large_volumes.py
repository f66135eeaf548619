#!/usr/bin/python3
"""Time and measure Keylight (render, plan, animate) and VTK's CPU ray caster on large volumes.

The volumes and scenes come from tests/bench/make_large_volumes.py (NAME_XxYxZ_TYPE.nrrd with
NAME_XxYxZ_TYPE.json, -orbit.json and -camera.json beside it). Every command runs under
`/usr/bin/time -v` (peak RSS and wall time); the VTK peer as
`xvfb-run -a /usr/bin/time -v /usr/bin/python3 tests/bench/vtk_peer.py ...`, so the RSS is the
Python process's. Per volume, --repeats rounds of: keylight render, VTK, keylight plan,
keylight animate (8 frames), so that both renderers see the same machine state; the report
gives medians and the medians of the per-round ratios ours / VTK.

    /usr/bin/python3 tests/bench/run_large_volumes.py [--volumes bench-out/large]
        [--keylight build/planner/cli/keylight] [--sizes 512,1024] [--names engine,chest_ct_lidc]
        [--repeats 3] [--out bench-out/large] [--threads 2] [--vtk-repeats 3] [--frames 0-7]
        [--encoding raw|gzip] [--skip-vtk] [--skip-plan] [--skip-animate] [--timeout 3600]

A command that fails (non-zero exit, killed, out of memory, timeout) is recorded as failed with
its last stderr line; the script goes on. Results: OUT/results.json (rewritten after every
command), logs in OUT/logs/, and a markdown table on stdout headed by the command line.
"""
import argparse
import glob
import json
import os
import platform
import re
import shlex
import shutil
import signal
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
PEER = os.path.join(HERE, "vtk_peer.py")
PY = "/usr/bin/python3"

# "extinction grid N ms" is printed by builds that time it apart from classification; it
# counts as set-up (read + classify + extinction grid) beside the older builds' "classify".
RENDER_RE = re.compile(r"read (\d+(?:\.\d+)?) ms, classify (\d+(?:\.\d+)?) ms, (?:extinction grid (\d+(?:\.\d+)?) ms, )?"
                       r"light volumes (\d+(?:\.\d+)?) ms, "
                       r"ray cast (\d+(?:\.\d+)?) ms")
PLAN_RE = re.compile(r"^time \((\w+)\): key ([\d.]+) s .*fill ([\d.]+) s, detail ([\d.]+) s, total ([\d.]+) s", re.M)
PLAN_LV_RE = re.compile(r"^light volumes: (\d+) per axis \(scene (\d+)\)", re.M)
ANIM_RE = re.compile(r"^time: slices ([\d.]+) s (?:on .*? )?\((\d+) computed.*?\), path ([\d.]+) s, accessory lights ([\d.]+) s "
                     r"\(.*?\), frames ([\d.]+) s \((\d+) rendered.*?\), total ([\d.]+) s", re.M)


# --------------------------------------------------------------------------
# Running one command
# --------------------------------------------------------------------------

def parse_time_v(text):
    """GNU time -v output -> {"rss_kb", "wall_s", "user_s", "sys_s", "exit_status", "signal"}."""
    out = {}
    for line in text.splitlines():
        line = line.strip()
        key, _, value = line.rpartition(": ")
        if line.startswith("Maximum resident set size"):
            out["rss_kb"] = int(value)
        elif line.startswith("Elapsed (wall clock)"):
            secs = 0.0
            for part in value.split(":"):
                secs = secs * 60 + float(part)
            out["wall_s"] = round(secs, 3)
        elif line.startswith("User time"):
            out["user_s"] = float(value)
        elif line.startswith("System time"):
            out["sys_s"] = float(value)
        elif line.startswith("Exit status"):
            out["exit_status"] = int(value)
        elif line.startswith("Command terminated by signal"):
            out["signal"] = int(line.split()[-1])
    return out


def last_line(text):
    lines = [l.strip() for l in text.replace("\r", "\n").splitlines() if l.strip()]
    return lines[-1] if lines else ""


def run_timed(label, cmd, logs, timeout, wrap=None):
    """Run cmd under /usr/bin/time -v (wrap(timed_cmd) may put e.g. xvfb-run around it).

    Returns a record: ok, rc, wall_s, rss_kb, ..., stdout, stderr tail, error (when not ok)."""
    tfile = os.path.join(logs, label + ".time")
    timed = ["/usr/bin/time", "-v", "-o", tfile] + cmd
    full = wrap(timed) if wrap else timed
    rec = {"label": label, "command": shlex.join(full)}
    if os.path.exists(tfile):
        os.remove(tfile)
    t0 = time.perf_counter()
    stdout = stderr = ""
    try:
        proc = subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                errors="replace", start_new_session=True)
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
            rc = proc.returncode
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)   # the whole session: xvfb-run, Xvfb, time, the command
            stdout, stderr = proc.communicate()
            rc = None
            rec["error"] = "timeout after %d s" % timeout
    except OSError as exc:
        rc = None
        rec["error"] = "cannot start: %s" % exc
    rec["outer_wall_s"] = round(time.perf_counter() - t0, 3)
    with open(os.path.join(logs, label + ".stdout"), "w") as f:
        f.write(stdout)
    with open(os.path.join(logs, label + ".stderr"), "w") as f:
        f.write(stderr)
    tv = {}
    if os.path.isfile(tfile):
        with open(tfile, errors="replace") as f:
            tv = parse_time_v(f.read())
    rec.update(tv)
    rec["rc"] = rc
    rec["stdout"] = stdout
    rec["stderr_tail"] = "\n".join(stderr.replace("\r", "\n").splitlines()[-5:])
    rec["stderr_log"] = os.path.join(logs, label + ".stderr")
    rec["ok"] = rc == 0 and "error" not in rec and tv.get("exit_status", 0) == 0 and "signal" not in tv
    if not rec["ok"] and "error" not in rec:
        why = last_line(stderr) or "no stderr"
        if "signal" in tv:
            rec["error"] = "killed by signal %d%s; last stderr: %s" % (
                tv["signal"], " (SIGKILL: out of memory?)" if tv["signal"] == 9 else "", why)
        else:
            rec["error"] = "exit %s: %s" % (tv.get("exit_status", rc), why)
    return rec


# --------------------------------------------------------------------------
# The four measurements
# --------------------------------------------------------------------------

def keylight_render(args, vol, r, logs):
    png = os.path.join(args.out, "images", "%s-r%d-keylight.png" % (vol["stem"], r))
    rec = run_timed("%s-r%d-render" % (vol["stem"], r),
                    [args.keylight, "render", vol["scene"], "-o", png, "--threads", str(args.threads)],
                    logs, args.timeout)
    if rec["ok"]:
        with open(rec["stderr_log"], errors="replace") as f:
            m = RENDER_RE.search(f.read())
        if m:
            grid_ms = float(m.group(3)) if m.group(3) else 0.0
            rec.update({"read_ms": float(m.group(1)), "classify_ms": float(m.group(2)) + grid_ms,
                        "extinction_grid_ms": grid_ms if m.group(3) else None,
                        "light_volumes_ms": float(m.group(4)), "ray_cast_ms": float(m.group(5))})
            rec["frame_ms"] = rec["light_volumes_ms"] + rec["ray_cast_ms"]
            rec["first_image_ms"] = rec["read_ms"] + rec["classify_ms"] + rec["frame_ms"]
        else:
            rec["ok"], rec["error"] = False, "no timing line on stderr: " + last_line(rec["stderr_tail"])
    return rec


def vtk_render(args, vol, r, logs):
    png = os.path.join(args.out, "images", "%s-r%d-vtk.png" % (vol["stem"], r))
    cmd = [PY, PEER, "--volume", vol["volume"], "--tf", vol["tf"], "--size", str(vol["image"]),
           "--repeats", str(args.vtk_repeats), "--threads", str(args.threads),
           "--sample-step", repr(vol["sample_step"]), "--png", png]
    if vol.get("camera"):
        cmd += ["--camera-json", vol["camera"]]
    rec = run_timed("%s-r%d-vtk" % (vol["stem"], r), cmd, logs, args.timeout,
                    wrap=lambda timed: ["xvfb-run", "-a"] + timed)
    if rec["ok"]:
        try:
            peer = json.loads(last_line(rec["stdout"]))
            rec["peer"] = peer
            rec["read_s"] = peer["read_s"]
            rec["first_render_s"] = peer["first_render_s"]
            rec["render_median_s"] = peer["render_median_s"]
            rec["first_image_s"] = peer["read_s"] + peer["first_render_s"]
        except (ValueError, KeyError) as exc:
            rec["ok"], rec["error"] = False, "bad peer output (%s): %s" % (exc, last_line(rec["stdout"]))
    return rec


def keylight_plan(args, vol, r, logs):
    rig = os.path.join(args.out, "rigs", "%s-r%d-rig.json" % (vol["stem"], r))
    rec = run_timed("%s-r%d-plan" % (vol["stem"], r),
                    [args.keylight, "plan", vol["scene"], "-o", rig, "--threads", str(args.threads)],
                    logs, args.timeout)
    if rec["ok"]:
        m = PLAN_RE.search(rec["stdout"])
        if m:
            rec.update({"mode": m.group(1), "key_s": float(m.group(2)), "fill_s": float(m.group(3)),
                        "detail_s": float(m.group(4)), "plan_total_s": float(m.group(5))})
            lv = PLAN_LV_RE.search(rec["stdout"])
            if lv:
                rec["planner_light_volume"], rec["scene_light_volume"] = int(lv.group(1)), int(lv.group(2))
        else:
            rec["ok"], rec["error"] = False, "no 'time (...)' line on stdout: " + last_line(rec["stdout"])
    return rec


def keylight_animate(args, vol, r, logs):
    out_dir = os.path.join(args.out, "animate", "%s-r%d" % (vol["stem"], r))
    shutil.rmtree(out_dir, ignore_errors=True)       # no cache reuse between rounds
    rec = run_timed("%s-r%d-animate" % (vol["stem"], r),
                    [args.keylight, "animate", vol["orbit_scene"], "-o", out_dir, "--frame", args.frames,
                     "--no-video", "--threads", str(args.threads)], logs, args.timeout)
    shutil.rmtree(os.path.join(out_dir, "cache"), ignore_errors=True)
    if rec["ok"]:
        m = ANIM_RE.search(rec["stdout"])
        if m:
            rec.update({"slices_s": float(m.group(1)), "slices_computed": int(m.group(2)),
                        "path_s": float(m.group(3)), "accessories_s": float(m.group(4)),
                        "frames_s": float(m.group(5)), "frames_rendered": int(m.group(6)),
                        "animate_total_s": float(m.group(7))})
        else:
            rec["ok"], rec["error"] = False, "no 'time:' line on stdout: " + last_line(rec["stdout"])
    return rec


# --------------------------------------------------------------------------
# Volumes, summaries, report
# --------------------------------------------------------------------------

def find_volumes(args):
    suffix = "" if args.encoding == "raw" else "-gzip"
    found, missing = [], []
    for size in [int(s) for s in args.sizes.split(",") if s]:
        for name in [n for n in args.names.split(",") if n]:
            pat = os.path.join(args.volumes, "%s_%dx*x*_uint*%s.nrrd" % (name, size, suffix))
            hits = sorted(p for p in glob.glob(pat) if re.fullmatch(
                r"%s_%dx\d+x\d+_uint(8|16)%s\.nrrd" % (re.escape(name), size, re.escape(suffix)), os.path.basename(p)))
            if not hits:
                missing.append(pat)
                continue
            path = hits[0]
            stem = os.path.basename(path)[:-len(".nrrd")]
            base = path[:-len(".nrrd")]
            vol = {"name": name, "size_class": size, "stem": stem, "volume": os.path.abspath(path),
                   "bytes": os.path.getsize(path), "scene": base + ".json", "orbit_scene": base + "-orbit.json",
                   "camera": base + "-camera.json" if os.path.isfile(base + "-camera.json") else None}
            try:
                with open(vol["scene"]) as f:
                    scene = json.load(f)
                vol["tf"] = scene["transfer_function"]
                vol["image"] = int(scene.get("image", {}).get("width", 512))
                vol["sample_step"] = float(scene.get("sample_step", 0.5))
                vol["light_volume"] = int(scene.get("light_volume", {}).get("resolution", 128))
            except (OSError, ValueError, KeyError, TypeError) as exc:
                vol["setup_error"] = "bad or missing scene %s: %s (run make_large_volumes.py)" % (vol["scene"], exc)
            vol["dims"] = stem.split("_")[-2]
            found.append(vol)
    return found, missing


def med(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def summarise(vol):
    runs = vol["runs"]
    s = {}

    def ok(kind):
        return [x for x in runs.get(kind, []) if x["ok"]]

    def count(kind):
        return "%d/%d" % (len(ok(kind)), len(runs.get(kind, [])))

    for kind, fields in (("render", ["read_ms", "classify_ms", "light_volumes_ms", "ray_cast_ms", "frame_ms",
                                     "first_image_ms", "wall_s", "rss_kb"]),
                         ("vtk", ["read_s", "first_render_s", "first_image_s", "render_median_s", "wall_s", "rss_kb"]),
                         ("plan", ["key_s", "fill_s", "detail_s", "plan_total_s", "wall_s", "rss_kb"]),
                         ("animate", ["slices_s", "path_s", "accessories_s", "frames_s", "animate_total_s",
                                      "wall_s", "rss_kb"])):
        if kind not in runs:
            continue
        s[kind] = {f: med([x.get(f) for x in ok(kind)]) for f in fields}
        s[kind]["ok"] = count(kind)
        errors = [x["error"] for x in runs[kind] if not x["ok"]]
        if errors:
            s[kind]["errors"] = errors
    # Paired per-round ratios, ours / VTK.
    pairs = [(a, b) for a, b in zip(runs.get("render", []), runs.get("vtk", [])) if a["ok"] and b["ok"]]
    if pairs:
        ratio = {"frame": [a["frame_ms"] / 1e3 / b["render_median_s"] for a, b in pairs],
                 "first_image": [a["first_image_ms"] / 1e3 / b["first_image_s"] for a, b in pairs],
                 "wall": [a["wall_s"] / b["wall_s"] for a, b in pairs if a.get("wall_s") and b.get("wall_s")],
                 "rss": [a["rss_kb"] / b["rss_kb"] for a, b in pairs if a.get("rss_kb") and b.get("rss_kb")]}
        s["ratios_per_round"] = {k: [round(v, 4) for v in vals] for k, vals in ratio.items()}
        s["ratios"] = {k: med(vals) for k, vals in ratio.items()}
    return s


def fmt(v, scale=1.0, digits=1):
    return "-" if v is None else ("%.*f" % (digits, v * scale))


def gib(kb):
    return None if kb is None else kb / 2**20


def report(results):
    lines = ["Command: `%s`" % results["command"], "",
             "Machine: %s, %d CPUs; keylight: `%s`; %s" % (results["machine"], results["cpus"], results["keylight"],
                                                            results["started"]), ""]
    lines += ["| volume | dims | ours: read / classify / light volumes / ray cast (ms) | ours first image (s) "
              "| ours wall (s) | ours RSS (GiB) | VTK read / first render (s) | VTK render median (s) | VTK wall (s) "
              "| VTK RSS (GiB) | frame ours/VTK | first image ours/VTK | RSS ours/VTK | ok (ours, VTK) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for vol in results["volumes"]:
        s = vol.get("summary", {})
        k, v, q = s.get("render", {}), s.get("vtk", {}), s.get("ratios", {})
        if vol.get("setup_error"):
            lines.append("| %s | %s | failed: %s |" % (vol["name"], vol["dims"], vol["setup_error"]))
            continue
        lines.append("| %s | %s | %s / %s / %s / %s | %s | %s | %s | %s / %s | %s | %s | %s | %s | %s | %s | %s, %s |" % (
            vol["name"], vol["dims"], fmt(k.get("read_ms"), 1, 0), fmt(k.get("classify_ms"), 1, 0),
            fmt(k.get("light_volumes_ms"), 1, 0), fmt(k.get("ray_cast_ms"), 1, 0), fmt(k.get("first_image_ms"), 1e-3, 2),
            fmt(k.get("wall_s"), 1, 2), fmt(gib(k.get("rss_kb")), 1, 2), fmt(v.get("read_s"), 1, 2),
            fmt(v.get("first_render_s"), 1, 2), fmt(v.get("render_median_s"), 1, 3), fmt(v.get("wall_s"), 1, 2),
            fmt(gib(v.get("rss_kb")), 1, 2), fmt(q.get("frame"), 1, 2), fmt(q.get("first_image"), 1, 2),
            fmt(q.get("rss"), 1, 2), k.get("ok", "-"), v.get("ok", "skipped")))
    lines += ["", "| volume | dims | plan: key / fill / detail / total (s) | plan wall (s) | plan RSS (GiB) "
              "| animate %s: slices / accessories / frames / total (s) | animate wall (s) | animate RSS (GiB) "
              "| ok (plan, animate) |" % results["frames"],
              "|---|---|---|---|---|---|---|---|---|"]
    for vol in results["volumes"]:
        if vol.get("setup_error"):
            continue
        s = vol.get("summary", {})
        p, a = s.get("plan", {}), s.get("animate", {})
        lines.append("| %s | %s | %s / %s / %s / %s | %s | %s | %s / %s / %s / %s | %s | %s | %s, %s |" % (
            vol["name"], vol["dims"], fmt(p.get("key_s"), 1, 2), fmt(p.get("fill_s"), 1, 2),
            fmt(p.get("detail_s"), 1, 2), fmt(p.get("plan_total_s"), 1, 2), fmt(p.get("wall_s"), 1, 1),
            fmt(gib(p.get("rss_kb")), 1, 2), fmt(a.get("slices_s"), 1, 1), fmt(a.get("accessories_s"), 1, 1),
            fmt(a.get("frames_s"), 1, 1), fmt(a.get("animate_total_s"), 1, 1), fmt(a.get("wall_s"), 1, 1),
            fmt(gib(a.get("rss_kb")), 1, 2), p.get("ok", "skipped"), a.get("ok", "skipped")))
    failures = []
    for vol in results["volumes"]:
        for kind, recs in vol.get("runs", {}).items():
            for x in recs:
                if not x["ok"]:
                    failures.append("- %s %s: %s" % (vol["stem"], x["label"], x.get("error")))
    if failures:
        lines += ["", "Failed runs:"] + failures
    if results.get("missing"):
        lines += ["", "Missing volumes (not run):"] + ["- %s" % m for m in results["missing"]]
    lines += ["", "Times are medians over rounds; ratios are medians of the per-round ratios (ours / VTK). "
              "frame = ours light volumes + ray cast vs VTK's median render (first excluded); first image = "
              "ours read + classify + light volumes + ray cast vs VTK read + first render; RSS = peak resident "
              "set (GNU time -v) of keylight and of the peer's Python process."]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--volumes", default="bench-out/large", help="folder written by make_large_volumes.py")
    ap.add_argument("--keylight", default="build/planner/cli/keylight")
    ap.add_argument("--sizes", default="512,1024")
    ap.add_argument("--names", default="engine,chest_ct_lidc")
    ap.add_argument("--repeats", type=int, default=3, help="rounds per volume")
    ap.add_argument("--out", default="bench-out/large")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--vtk-repeats", type=int, default=3, help="timed VTK renders per peer run (after the first)")
    ap.add_argument("--frames", default="0-7", help="animate --frame range (default 0-7: 8 frames)")
    ap.add_argument("--encoding", choices=["raw", "gzip"], default="raw", help="which volume files to use")
    ap.add_argument("--skip-vtk", action="store_true")
    ap.add_argument("--skip-plan", action="store_true")
    ap.add_argument("--skip-animate", action="store_true")
    ap.add_argument("--timeout", type=int, default=3600, help="seconds per command")
    args = ap.parse_args()
    args.keylight = os.path.abspath(args.keylight)
    for sub in ("logs", "images", "rigs", "animate"):
        os.makedirs(os.path.join(args.out, sub), exist_ok=True)
    logs = os.path.join(args.out, "logs")

    command = shlex.join([PY if sys.executable == PY else sys.executable] + sys.argv)
    vols, missing = find_volumes(args)
    for pat in missing:
        print("run_large_volumes: no volume matches %s (run make_large_volumes.py)" % pat, file=sys.stderr)
    results = {"command": command, "cwd": os.getcwd(), "machine": platform.processor() or platform.machine(),
               "cpus": os.cpu_count(), "keylight": args.keylight, "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
               "threads": args.threads, "frames": args.frames, "vtk_repeats": args.vtk_repeats,
               "missing": missing, "volumes": vols}
    if os.path.isfile(args.keylight):
        st = os.stat(args.keylight)
        results["keylight_size"], results["keylight_mtime"] = st.st_size, time.ctime(st.st_mtime)
    results_path = os.path.join(args.out, "results.json")

    def save():
        with open(results_path + ".tmp", "w") as f:
            json.dump(results, f, indent=1)
        os.replace(results_path + ".tmp", results_path)

    steps = [("render", keylight_render)]
    if not args.skip_vtk:
        steps.append(("vtk", vtk_render))
    if not args.skip_plan:
        steps.append(("plan", keylight_plan))
    if not args.skip_animate:
        steps.append(("animate", keylight_animate))
    for vol in vols:
        vol["runs"] = {kind: [] for kind, _ in steps}
        if vol.get("setup_error"):
            print("%s: %s" % (vol["stem"], vol["setup_error"]), file=sys.stderr)
            save()
            continue
        for r in range(args.repeats):
            for kind, fn in steps:
                print("%s round %d/%d: %s ..." % (vol["stem"], r + 1, args.repeats, kind), file=sys.stderr, flush=True)
                rec = fn(args, vol, r, logs)
                rec["round"] = r
                vol["runs"][kind].append(rec)
                print("  %s: %s" % ("ok" if rec["ok"] else "FAILED", rec.get("error", "wall %s s, RSS %.2f GiB" % (
                    rec.get("wall_s"), (rec.get("rss_kb") or 0) / 2**20))), file=sys.stderr, flush=True)
                vol["summary"] = summarise(vol)
                save()
    results["finished"] = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    save()
    print(report(results))


if __name__ == "__main__":
    main()
