#!/usr/bin/python3
"""Make large test volumes (about 512^3 and 1024^3) from the shared data, with scenes.

Trilinear upsampling of engine_256x256x110_uint8.nrrd and chest_ct_lidc_256x256x133_uint8.nrrd
that keeps the physical extent: output voxel i sits at input coordinate i (n_in - 1) / (n_out - 1),
and the new spacing is the old extent / (n_out - 1). Sizes: x and y times size/256, z times
2 size/256 (engine 512x512x440 and 1024x1024x880, chest 512x512x532 and 1024x1024x1064). A
volume above --max-bytes has its z size cut to fit (it says so).

It works slab by slab along z: each input slice is upsampled in x and y once (bilinear, numpy),
the two around an output slice are blended in z, and the output slice is appended to the file,
so memory stays at a few output slices (well under 100 MB for 1024^3).

The output keeps the source's sample type (uint8, or uint16 for cthead). Writes into --out
(default bench-out/large), for each volume NAME_XxYxZ_TYPE:
  NAME_XxYxZ_uint8.nrrd          single-file NRRD, encoding raw (header + raw bytes)
  NAME_XxYxZ_uint8-gzip.nrrd     the same voxels gzip-encoded (only with --gzip)
  NAME_XxYxZ_uint8.json          scene for `keylight render` / `keylight plan` (absolute paths)
  NAME_XxYxZ_uint8-orbit.json    scene with an orbit camera_path for `keylight animate --frame 0-7`
  (and -gzip.json / -gzip-orbit.json for the gzip variant)
  volumes.json                   manifest: dims, spacing, files, byte counts

    /usr/bin/python3 tests/bench/make_large_volumes.py [--data ../shared/data] [--out bench-out/large]
        [--sizes 512,1024] [--volumes engine,chest_ct_lidc] [--gzip] [--gzip-level 6] [--force]
"""
import argparse
import gzip
import json
import math
import os
import sys
import time
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import vtk_peer  # noqa: E402  (its numpy NRRD reader; VTK itself is not imported)

SOURCES = {
    "engine": "engine_256x256x110_uint8.nrrd",
    "chest_ct_lidc": "chest_ct_lidc_256x256x133_uint8.nrrd",
    "cthead": "cthead_256x256x113_uint16.nrrd",   # the uint16 case
}
# The sample types the output keeps (the source's), with their NRRD names and ranges.
TYPES = {"uint8": (np.uint8, 255), "uint16": (np.uint16, 65535)}

# Scene settings (docs/file-formats.md "Scene"); the camera as in scenes/engine.json.
IMAGE = 1024
LIGHT_VOLUME = 256
APERTURE = 60
SAMPLE_STEP = 0.5
AZIMUTH, ELEVATION, VIEW_ANGLE = 30.0, 25.0, 30.0
BACKGROUND = [0.08, 0.08, 0.1]
ORBIT_DURATION = 8.0        # s; `animate --frame 0-7` at the default 30 fps takes its first 8 frames


def lerp_weights(n_in, n_out):
    """Index i0 and weight w with out[i] = (1 - w) in[i0] + w in[i0 + 1], extent preserved."""
    if n_out == 1 or n_in == 1:
        return np.zeros(n_out, dtype=np.int64), np.zeros(n_out, dtype=np.float32)
    u = np.arange(n_out, dtype=np.float64) * ((n_in - 1) / (n_out - 1))
    i0 = np.minimum(np.floor(u).astype(np.int64), n_in - 2)
    return i0, (u - i0).astype(np.float32)


class SliceUpsampler:
    """Bilinear x/y upsampling of one input z-slice, with the last two results kept."""

    def __init__(self, vol, ny_out, nx_out):
        self.vol = vol                       # [z][y][x], input dtype
        self.iy, self.wy = lerp_weights(vol.shape[1], ny_out)
        self.ix, self.wx = lerp_weights(vol.shape[2], nx_out)
        self.iy1 = np.minimum(self.iy + 1, vol.shape[1] - 1)
        self.ix1 = np.minimum(self.ix + 1, vol.shape[2] - 1)
        self.cache = {}

    def get(self, k):
        if k not in self.cache:
            s = self.vol[k].astype(np.float32)
            wy = self.wy[:, None]
            rows = s[self.iy] * (1.0 - wy) + s[self.iy1] * wy              # (ny_out, nx_in)
            self.cache[k] = rows[:, self.ix] * (1.0 - self.wx) + rows[:, self.ix1] * self.wx
            for old in [key for key in self.cache if key < k - 1]:
                del self.cache[old]
        return self.cache[k]


def nrrd_header(dims, spacing, encoding, comment, type_name="uint8"):
    lines = ["NRRD0004", "# " + comment, "type: " + type_name, "dimension: 3",
             "sizes: %d %d %d" % tuple(dims),
             "spacings: %s" % " ".join(repr(float(s)) for s in spacing),
             "kinds: domain domain domain", "endian: little", "encoding: " + encoding]
    return ("\n".join(lines) + "\n\n").encode("ascii")


def output_dims(name, in_dims, size, max_bytes, item_bytes=1):
    f = size / 256.0
    nx, ny = int(round(in_dims[0] * f)), int(round(in_dims[1] * f))
    nz = int(round(in_dims[2] * 2 * f))
    note = ""
    if nx * ny * nz * item_bytes > max_bytes:
        nz_fit = max_bytes // (nx * ny * item_bytes)
        note = "%s at %d: %dx%dx%d is %.2f GiB > --max-bytes %.2f GiB, z cut to %d" % (
            name, size, nx, ny, nz, nx * ny * nz / 2**30, max_bytes / 2**30, nz_fit)
        nz = int(nz_fit)
    return (nx, ny, nz), note


def auto_camera(dims, spacing):
    """frameVolume(volume, 30, 30, 25, 0.9) of render/src/scene.cpp, as a camera object."""
    ext = [(n - 1) * s for n, s in zip(dims, spacing)]
    centre = [0.5 * e for e in ext]
    radius = 0.5 * math.sqrt(sum(e * e for e in ext))
    distance = radius / math.sin(math.radians(0.5 * VIEW_ANGLE * 0.9))
    az, el = math.radians(AZIMUTH), math.radians(ELEVATION)
    frm = [math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)]
    return {"Position": [c + distance * d for c, d in zip(centre, frm)], "FocalPoint": centre,
            "ViewUp": [0.0, 0.0, 1.0], "ViewAngle": VIEW_ANGLE}, distance


def write_scenes(stem, volume_path, tf_path, dims, spacing):
    cam, distance = auto_camera(dims, spacing)
    common = {"volume": volume_path, "transfer_function": tf_path,
              "image": {"width": IMAGE, "height": IMAGE}, "sample_step": SAMPLE_STEP,
              "light_volume": {"resolution": LIGHT_VOLUME, "aperture_deg": APERTURE},
              "background": BACKGROUND}
    scene = dict(common)
    scene["camera"] = {"auto": {"azimuth": AZIMUTH, "elevation": ELEVATION, "view_angle": VIEW_ANGLE}}
    scene["lights"] = [{"longitude": 135, "latitude": 45, "intensity": 1.0, "role": "key"}]
    orbit = dict(common)
    orbit["camera_path"] = {"type": "orbit", "FocalPoint": cam["FocalPoint"], "Axis": [0, 0, 1],
                            "Front": [0, -1, 0], "Distance": distance, "Elevation": ELEVATION,
                            "AzimuthStart": AZIMUTH, "AzimuthSweep": 360, "Duration": ORBIT_DURATION,
                            "ViewAngle": VIEW_ANGLE}
    out = {}
    for suffix, doc in (("", scene), ("-orbit", orbit)):
        path = stem + suffix + ".json"
        with open(path + ".tmp", "w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
        os.replace(path + ".tmp", path)
        out["scene" + suffix.replace("-", "_")] = path
    cam_path = stem + "-camera.json"        # the same camera, for vtk_peer.py --camera-json
    with open(cam_path, "w") as f:
        json.dump(cam, f, indent=1)
    out["vtk_camera"] = cam_path
    return out


def upsample(name, src, size, out_dir, want_gzip, gzip_level, force, max_bytes, data_dir):
    vol, spacing_in = vtk_peer.read_nrrd(src)
    type_name = {np.dtype(np.uint8): "uint8", np.dtype(np.uint16): "uint16"}.get(vol.dtype)
    if type_name is None:
        raise SystemExit("%s: expected uint8 or uint16, got %s" % (src, vol.dtype))
    dtype, top = TYPES[type_name]
    vol = vol.astype(vol.dtype.newbyteorder("<"), copy=False)
    in_dims = (vol.shape[2], vol.shape[1], vol.shape[0])
    dims, note = output_dims(name, in_dims, size, max_bytes, np.dtype(dtype).itemsize)
    if note:
        print("make_large_volumes: " + note, file=sys.stderr)
    ext = [(n - 1) * s for n, s in zip(in_dims, spacing_in)]
    spacing = [e / (n - 1) for e, n in zip(ext, dims)]
    stem = os.path.join(out_dir, "%s_%dx%dx%d_%s" % (name, dims[0], dims[1], dims[2], type_name))
    raw_path = stem + ".nrrd"
    gz_path = stem + "-gzip.nrrd"
    comment = ("%s upsampled trilinearly (extent preserved) from %dx%dx%d by tests/bench/make_large_volumes.py"
               % (os.path.basename(src), in_dims[0], in_dims[1], in_dims[2]))
    nbytes = dims[0] * dims[1] * dims[2] * np.dtype(dtype).itemsize
    raw_header = nrrd_header(dims, spacing, "raw", comment, type_name)

    todo_raw = force or not (os.path.isfile(raw_path) and os.path.getsize(raw_path) == len(raw_header) + nbytes)
    todo_gz = want_gzip and (force or not os.path.isfile(gz_path))
    t0 = time.perf_counter()
    if todo_raw or todo_gz:
        iz, wz = lerp_weights(in_dims[2], dims[2])
        up = SliceUpsampler(vol, dims[1], dims[0])
        f_raw = open(raw_path + ".tmp", "wb") if todo_raw else None
        f_gz = None
        if todo_gz:
            f_gz_file = open(gz_path + ".tmp", "wb")
            f_gz_file.write(nrrd_header(dims, spacing, "gzip", comment, type_name))
            f_gz = gzip.GzipFile(fileobj=f_gz_file, mode="wb", compresslevel=gzip_level, mtime=0)
        if f_raw:
            f_raw.write(raw_header)
        for k in range(dims[2]):
            k0 = int(iz[k])
            k1 = min(k0 + 1, in_dims[2] - 1)
            w = float(wz[k])
            a = up.get(k0)
            s = a if w == 0.0 else a * (1.0 - w) + up.get(k1) * w
            out = np.clip(np.rint(s), 0, top).astype(np.dtype(dtype).newbyteorder("<"))
            buf = out.tobytes()
            if f_raw:
                f_raw.write(buf)
            if f_gz:
                f_gz.write(buf)
        if f_raw:
            f_raw.close()
            os.replace(raw_path + ".tmp", raw_path)
        if f_gz:
            f_gz.close()
            f_gz_file.close()
            os.replace(gz_path + ".tmp", gz_path)
    secs = time.perf_counter() - t0

    tf = os.path.abspath(os.path.join(data_dir, "tf", name + ".json"))
    entry = {"name": name, "size_class": size, "source": os.path.abspath(src), "dims": list(dims),
             "spacing": spacing, "extent": ext, "bytes": nbytes, "tf": tf, "note": note,
             "raw": os.path.abspath(raw_path), "seconds": round(secs, 2), "written": bool(todo_raw or todo_gz)}
    entry.update(write_scenes(os.path.abspath(stem), os.path.abspath(raw_path), tf, dims, spacing))
    if want_gzip or os.path.isfile(gz_path):
        entry["gzip"] = os.path.abspath(gz_path)
        entry["gzip_bytes"] = os.path.getsize(gz_path)
        g = write_scenes(os.path.abspath(stem) + "-gzip", os.path.abspath(gz_path), tf, dims, spacing)
        entry.update({"gzip_" + k: v for k, v in g.items()})
    print("%s: %dx%dx%d spacing %s, %.2f GiB, %s in %.1f s" % (
        os.path.basename(raw_path), dims[0], dims[1], dims[2], " ".join("%.5g" % s for s in spacing),
        nbytes / 2**30, "written" if entry["written"] else "kept (exists)", secs), file=sys.stderr)
    return entry


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=os.environ.get("KEYLIGHT_DATA_DIR", os.path.join(REPO, "..", "shared", "data")))
    ap.add_argument("--out", default="bench-out/large")
    ap.add_argument("--sizes", default="512,1024", help="comma-separated size classes (x/y size)")
    ap.add_argument("--volumes", default="engine,chest_ct_lidc")
    ap.add_argument("--gzip", action="store_true", help="also write NAME-gzip.nrrd (gzip encoding)")
    ap.add_argument("--gzip-level", type=int, default=6)
    ap.add_argument("--force", action="store_true", help="rewrite volumes that already exist")
    ap.add_argument("--max-bytes", type=float, default=1.1 * 2**30, help="cut z so a volume stays below this")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    manifest_path = os.path.join(args.out, "volumes.json")
    manifest = {}
    if os.path.isfile(manifest_path):
        try:
            with open(manifest_path) as f:
                manifest = {e["raw"]: e for e in json.load(f)["volumes"]}
        except (OSError, ValueError, KeyError, TypeError):
            manifest = {}
    for size in [int(s) for s in args.sizes.split(",") if s]:
        for name in [v for v in args.volumes.split(",") if v]:
            if name not in SOURCES:
                raise SystemExit("unknown volume %r (have %s)" % (name, ", ".join(SOURCES)))
            src = os.path.join(args.data, SOURCES[name])
            try:
                entry = upsample(name, src, size, args.out, args.gzip, args.gzip_level, args.force,
                                 int(args.max_bytes), args.data)
            except vtk_peer.PeerError as exc:
                raise SystemExit("make_large_volumes: error: %s" % exc)
            manifest[entry["raw"]] = entry
    with open(manifest_path, "w") as f:
        json.dump({"volumes": sorted(manifest.values(), key=lambda e: (e["size_class"], e["name"]))}, f, indent=1)
    print(manifest_path)


if __name__ == "__main__":
    main()
