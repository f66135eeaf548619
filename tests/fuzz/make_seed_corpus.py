#!/usr/bin/env python3
"""Seed corpora for the fuzz targets (scripts/fuzz.sh), one folder per target, made from
the shared data (the volumes' real headers, each with a small block of its real samples, as
raw and gzip NRRD and as MetaImage; the reference transfer functions), the bundled scenes,
and a tiny run of keylight itself (a rig, a light path, a search volume)."""
import argparse
import gzip
import json
import pathlib
import re
import subprocess
import tempfile

SMALL = (8, 8, 8)


def nrrd_parts(path):
    blob = path.read_bytes()
    end = blob.index(b"\n\n") + 2
    header = blob[:end].decode("latin-1")
    data = blob[end:]
    if re.search(r"^encoding: *(gzip|gz)", header, re.M):
        data = gzip.decompress(data)
    return header, data


def type_size(header):
    kind = re.search(r"^type: *(.+)$", header, re.M).group(1).strip()
    return {"uint8": 1, "unsigned char": 1, "int8": 1, "uint16": 2, "unsigned short": 2, "int16": 2, "short": 2,
            "float": 4}.get(kind, 1), kind


def volume_seeds(data_dir, out):
    for k, path in enumerate(sorted(data_dir.glob("*.nrrd"))):
        header, data = nrrd_parts(path)
        size, kind = type_size(header)
        small = re.sub(r"^sizes: .*$", "sizes: %d %d %d" % SMALL, header, flags=re.M)
        count = SMALL[0] * SMALL[1] * SMALL[2] * size
        middle = len(data) // 2
        block = data[middle:middle + count]
        raw = re.sub(r"^encoding: .*$", "encoding: raw", small, flags=re.M)
        (out / ("%s-raw" % path.stem)).write_bytes(b"\x00" + raw.encode("latin-1") + block)
        (out / ("%s-gzip" % path.stem)).write_bytes(b"\x00" + small.encode("latin-1") + gzip.compress(block))
        met = {"uint8": "MET_UCHAR", "int8": "MET_CHAR", "uint16": "MET_USHORT", "int16": "MET_SHORT",
               "float": "MET_FLOAT"}.get(kind, "MET_UCHAR")
        mhd = ("ObjectType = Image\nNDims = 3\nDimSize = %d %d %d\nElementSpacing = 1 1 1\nOffset = 0 0 0\n"
               "ElementType = %s\nElementDataFile = LOCAL\n" % (*SMALL, met))
        (out / ("%s-mha" % path.stem)).write_bytes(b"\x03" + mhd.encode() + block)


def tiny_run(keylight, out_dirs):
    with tempfile.TemporaryDirectory() as tmp:
        t = pathlib.Path(tmp)
        n = 12
        data = bytes(200 if (x - 5.5) ** 2 + (y - 5.5) ** 2 + (z - 5.5) ** 2 < 16 else 0
                     for z in range(n) for y in range(n) for x in range(n))
        (t / "ball.nrrd").write_bytes(b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 12 12 12\nencoding: raw\n\n" + data)
        (t / "tf.json").write_text(json.dumps({"RGBPoints": [0, 1, 1, 1, 200, 0.9, 0.8, 0.7],
                                               "Points": [0, 0, 0.5, 0, 200, 0.9, 0.5, 0]}))
        orbit = {"type": "orbit", "FocalPoint": [5.5, 5.5, 5.5], "Distance": 50, "AzimuthSweep": 20, "Duration": 0.4}
        (t / "scene.json").write_text(json.dumps({"volume": "ball.nrrd", "transfer_function": "tf.json",
                                                  "image": {"width": 24, "height": 24},
                                                  "light_volume": {"resolution": 12}, "camera_path": orbit}))
        subprocess.run([str(keylight), "plan", str(t / "scene.json"), "-o", str(t / "rig.json"), "-q",
                        "--key-n", "4", "--view-size", "24"], check=True)
        subprocess.run([str(keylight), "animate", str(t / "scene.json"), "-o", str(t / "anim"), "--fps", "5",
                        "--key-n", "4", "--accessory-n", "3", "--view-size", "24", "--no-render", "-q"], check=True)
        (out_dirs["rig"] / "planned").write_bytes((t / "rig.json").read_bytes())
        (out_dirs["light_path"] / "animate").write_bytes((t / "anim" / "lightpath.json").read_bytes())
        (out_dirs["search_volume"] / "animate").write_bytes((t / "anim" / "search_volume.json").read_bytes() +
                                                           b"\x00" + (t / "anim" / "search_volume.raw").read_bytes())
        (out_dirs["scene"] / "tiny").write_bytes((t / "scene.json").read_bytes())
        (out_dirs["camera_path"] / "orbit").write_text(json.dumps(orbit))


def paraview_state_seed():
    """A ParaView state in the layout ParaView 5.11 saves: a volume and a camera cue."""
    def prop(name, *values):
        return '<Property name="%s">%s</Property>' % (
            name, "".join('<Element index="%d" value="%s"/>' % (i, v) for i, v in enumerate(values)))

    def refs(name, *ids):
        return '<Property name="%s">%s</Property>' % (name, "".join('<Proxy value="%d"/>' % i for i in ids))

    def proxy(group, kind, pid, *props):
        return '<Proxy group="%s" type="%s" id="%d">%s</Proxy>' % (group, kind, pid, "".join(props))

    keys = [proxy("animation_keyframes", "CameraKeyFrame", 100 + k, prop("KeyTime", t),
                  prop("Position", x, -400, 50), prop("FocalPoint", 0, 0, 0), prop("ViewUp", 0, 0, 1),
                  prop("ViewAngle", 30)) for k, (t, x) in enumerate([(0, 0), (0.4, 300), (1, -100)])]
    return ("<GenericParaViewApplication><ServerManagerState version=\"5.11.0\">" +
            proxy("animation", "AnimationScene", 1, refs("Cues", 2), prop("PlayMode", 0),
                  prop("NumberOfFrames", 12), prop("StartTime", 0), prop("EndTime", 1)) +
            proxy("animation", "CameraAnimationCue", 2, refs("AnimatedProxy", 10), refs("KeyFrames", 100, 101, 102),
                  prop("Mode", 0), prop("Interpolation", 1)) + "".join(keys) +
            proxy("views", "RenderView", 10, prop("CameraPosition", 0, -500, 0), prop("CameraFocalPoint", 0, 0, 0),
                  prop("CameraViewUp", 0, 0, 1), prop("ViewSize", 64, 48), prop("Background", 0.1, 0.1, 0.1),
                  refs("Representations", 20)) +
            proxy("representations", "UniformGridRepresentation", 20, refs("Input", 30), prop("Representation", "Volume"),
                  refs("LookupTable", 40), refs("ScalarOpacityFunction", 41)) +
            proxy("sources", "NrrdReader", 30, prop("FileName", "missing.nrrd")) +
            proxy("lookup_tables", "PVLookupTable", 40, prop("RGBPoints", 0, 0, 0, 0, 255, 1, 1, 1), prop("ColorSpace", 2)) +
            proxy("piecewise_functions", "PiecewiseFunction", 41, prop("Points", 0, 0, 0.5, 0, 255, 1, 0.5, 0)) +
            "</ServerManagerState></GenericParaViewApplication>")


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--keylight", required=True)
    a = p.parse_args()
    data_dir, out = pathlib.Path(a.data), pathlib.Path(a.out)
    repo = pathlib.Path(__file__).resolve().parents[2]
    dirs = {t: out / t for t in ["volume", "search_volume", "scene", "transfer_function", "rig", "camera_path",
                                 "light_path", "paraview_state"]}
    for d in dirs.values():
        d.mkdir(parents=True, exist_ok=True)
    volume_seeds(data_dir, dirs["volume"])
    for tf in sorted((data_dir / "tf").glob("*.json")):
        (dirs["transfer_function"] / tf.stem).write_bytes(tf.read_bytes())
    for scene in sorted((repo / "scenes").glob("*.json")):
        (dirs["scene"] / scene.stem).write_bytes(scene.read_bytes())
        path = json.loads(scene.read_text()).get("camera_path")
        if isinstance(path, dict):
            (dirs["camera_path"] / scene.stem).write_text(json.dumps(path))
    (dirs["camera_path"] / "keyframes").write_text(json.dumps({"type": "keyframes", "keyframes": [
        {"KeyTime": 0, "Position": [0, -500, 100], "FocalPoint": [0, 0, 0], "ViewUp": [0, 0, 1], "ViewAngle": 30},
        {"KeyTime": 2, "Position": [500, 0, 100], "FocalPoint": [0, 0, 0], "ViewUp": [0, 0, 1], "ViewAngle": 30}]}))
    (dirs["paraview_state"] / "state").write_text(paraview_state_seed())
    # The same state with its volume missing, so that the fuzzer reaches the camera cue.
    (dirs["paraview_state"] / "no_volume").write_text(paraview_state_seed().replace(
        'refs("Representations", 20)', '').replace('<Proxy value="20"/>', ''))
    tiny_run(pathlib.Path(a.keylight), dirs)
    for t, d in dirs.items():
        print("%s: %d seeds" % (t, len(list(d.iterdir()))))


if __name__ == "__main__":
    main()
