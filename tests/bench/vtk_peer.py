#!/usr/bin/python3
"""Time VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper) as a speed peer.

Run with Debian's Python (python3-vtk9, numpy) offscreen under Xvfb:

  xvfb-run -a /usr/bin/python3 tests/bench/vtk_peer.py \
      --volume ../shared/data/engine_256x256x110_uint8.nrrd \
      --tf ../shared/data/tf/engine.json --size 512 --repeats 7 --threads 2 \
      [--camera-json cam.json] [--png out.png] [--json result.json]

Prints one JSON line to stdout; see tests/bench/README-vtk-peer.md.
"""

import argparse
import bz2
import json
import math
import os
import statistics
import sys
import time
import zlib

PROG = "vtk_peer"


class PeerError(Exception):
    """A user-facing failure: one line on stderr, exit code 1."""


# --------------------------------------------------------------------------
# NRRD reading (numpy only; Debian's vtkNrrdReader is the MPI-only one)
# --------------------------------------------------------------------------

_NRRD_TYPES = {
    "int8": "i1", "signed char": "i1", "int8_t": "i1",
    "uint8": "u1", "uchar": "u1", "unsigned char": "u1", "uint8_t": "u1",
    "int16": "i2", "short": "i2", "short int": "i2", "signed short": "i2",
    "signed short int": "i2", "int16_t": "i2",
    "uint16": "u2", "ushort": "u2", "unsigned short": "u2",
    "unsigned short int": "u2", "uint16_t": "u2",
    "int32": "i4", "int": "i4", "signed int": "i4", "int32_t": "i4",
    "uint32": "u4", "uint": "u4", "unsigned int": "u4", "uint32_t": "u4",
    "float": "f4", "double": "f8",
}


def _parse_space_directions(text, path):
    """'(1,0,0) (0,1,0) (0,0,2)' -> [1, 1, 2]; 'none' axes are skipped."""
    spacing = []
    for tok in text.replace(") (", ")\t(").split():
        tok = tok.strip()
        if tok == "none":
            continue
        if not (tok.startswith("(") and tok.endswith(")")):
            raise PeerError("bad 'space directions' in NRRD header of %s: %r" % (path, text))
        try:
            vec = [float(v) for v in tok[1:-1].split(",")]
        except ValueError:
            raise PeerError("bad 'space directions' in NRRD header of %s: %r" % (path, text))
        spacing.append(math.sqrt(sum(v * v for v in vec)))
    return spacing


def _read_header(f, path):
    """Read the text header up to the first blank line; return (header text, data offset)."""
    head = b""
    while True:
        chunk = f.read(65536)
        head += chunk
        end = None
        for sep in (b"\n\n", b"\r\n\r\n"):
            pos = head.find(sep)
            if pos >= 0 and (end is None or pos < end[0]):
                end = (pos, len(sep))
        if end is not None:
            break
        if not chunk or len(head) > (1 << 24):
            raise PeerError("bad NRRD header in %s: no blank line ends the header" % path)
    try:
        header = head[:end[0]].decode("ascii")
    except UnicodeDecodeError:
        raise PeerError("bad NRRD header in %s: not ASCII text" % path)
    return header, end[0] + end[1]


def read_nrrd(path):
    """Return (array[z][y][x], spacing (sx, sy, sz)) for a single-file 3-D NRRD.

    Large files are streamed: raw data is read straight into the array, gzip data is
    decompressed chunk by chunk into it, so the peak is about one copy of the voxels."""
    import numpy as np

    if not os.path.isfile(path):
        raise PeerError("volume file not found: %s" % path)
    with open(path, "rb") as f:
        header, data_offset = _read_header(f, path)

    lines = header.replace("\r\n", "\n").split("\n")
    if not lines[0].startswith("NRRD000"):
        raise PeerError("bad NRRD header in %s: missing NRRD000x magic" % path)
    fields = {}
    for line in lines[1:]:
        if not line or line.startswith("#"):
            continue
        if ":=" in line:          # key/value pairs, ignored
            continue
        if ": " not in line:
            raise PeerError("bad NRRD header in %s: cannot parse line %r" % (path, line))
        key, value = line.split(": ", 1)
        fields[key.strip().lower()] = value.strip()

    def need(key):
        if key not in fields:
            raise PeerError("bad NRRD header in %s: missing field '%s'" % (path, key))
        return fields[key]

    ntype = need("type").lower()
    if ntype not in _NRRD_TYPES:
        raise PeerError("bad NRRD header in %s: unsupported type '%s'" % (path, ntype))
    try:
        dimension = int(need("dimension"))
        sizes = [int(s) for s in need("sizes").split()]
    except ValueError:
        raise PeerError("bad NRRD header in %s: non-integer dimension or sizes" % path)
    if dimension != 3 or len(sizes) != 3 or min(sizes) < 1:
        raise PeerError("bad NRRD header in %s: need a 3-D scalar volume, got dimension %d sizes %s"
                        % (path, dimension, sizes))

    if "spacings" in fields:
        try:
            spacing = [float(s) for s in fields["spacings"].split()]
        except ValueError:
            raise PeerError("bad NRRD header in %s: bad spacings %r" % (path, fields["spacings"]))
    elif "space directions" in fields:
        spacing = _parse_space_directions(fields["space directions"], path)
    else:
        spacing = [1.0, 1.0, 1.0]
    if len(spacing) != 3 or not all(math.isfinite(s) and s > 0 for s in spacing):
        raise PeerError("bad NRRD header in %s: spacing must be 3 positive numbers, got %s"
                        % (path, spacing))

    if "data file" in fields or "datafile" in fields:
        raise PeerError("bad NRRD header in %s: detached data files are not supported" % path)

    item = np.dtype(_NRRD_TYPES[ntype])
    endian = fields.get("endian", "little").lower()
    if item.itemsize > 1:
        if endian not in ("little", "big"):
            raise PeerError("bad NRRD header in %s: bad endian '%s'" % (path, endian))
        item = item.newbyteorder("<" if endian == "little" else ">")

    encoding = need("encoding").lower()
    if encoding not in ("raw", "gzip", "gz", "bzip2", "bz2"):
        raise PeerError("bad NRRD header in %s: unsupported encoding '%s' (raw, gzip, bzip2)"
                        % (path, encoding))
    count = sizes[0] * sizes[1] * sizes[2]
    nbytes = count * item.itemsize
    try:
        skip = int(fields.get("byte skip", "0"))
    except ValueError:
        raise PeerError("bad NRRD header in %s: bad byte skip %r" % (path, fields.get("byte skip")))

    arr = np.empty(count, dtype=item)
    buf = memoryview(arr.view(np.uint8))
    with open(path, "rb") as f:
        if encoding == "raw":
            available = os.path.getsize(path) - data_offset
            start = data_offset + (available - nbytes if skip == -1 else skip)
            if start < data_offset or os.path.getsize(path) - start < nbytes:
                raise PeerError("data of %s too short: %d bytes, need %d"
                                % (path, max(0, os.path.getsize(path) - max(start, data_offset)), nbytes))
            f.seek(start)
            got = f.readinto(buf)
            if got != nbytes:
                raise PeerError("data of %s too short: %d bytes, need %d" % (path, got, nbytes))
        else:
            f.seek(data_offset)
            # Decompress in bounded pieces straight into the array (byte skip is not applied
            # to compressed data, as before).
            limit = 1 << 24
            pos = 0
            try:
                if encoding in ("gzip", "gz"):
                    dec = zlib.decompressobj(32 + zlib.MAX_WBITS)   # gzip or zlib framing
                    while pos < nbytes and not dec.eof:
                        data = dec.unconsumed_tail or f.read(1 << 20)
                        if not data:
                            break
                        piece = dec.decompress(data, min(limit, nbytes - pos))
                        buf[pos:pos + len(piece)] = piece
                        pos += len(piece)
                else:
                    dec = bz2.BZ2Decompressor()
                    while pos < nbytes and not dec.eof:
                        data = f.read(1 << 20) if dec.needs_input else b""
                        if dec.needs_input and not data:
                            break
                        piece = dec.decompress(data, min(limit, nbytes - pos))
                        buf[pos:pos + len(piece)] = piece
                        pos += len(piece)
            except (zlib.error, OSError, EOFError, ValueError) as exc:
                raise PeerError("cannot decompress data of %s: %s" % (path, exc))
            if pos < nbytes:
                raise PeerError("data of %s too short: %d bytes, need %d" % (path, pos, nbytes))
    del buf
    if not item.isnative:
        arr = arr.astype(item.newbyteorder("="))   # native order
    # x fastest, then y, then z  ->  C array [z][y][x]
    return arr.reshape(sizes[2], sizes[1], sizes[0]), tuple(spacing)


def make_image_data(arr, spacing):
    import vtk
    from vtk.util import numpy_support

    nz, ny, nx = arr.shape
    # deep=False: VTK uses the numpy buffer (numpy_to_vtk keeps a reference to it), so a
    # large volume is not held twice.
    scalars = numpy_support.numpy_to_vtk(arr.ravel(order="C"), deep=False)
    scalars.SetName("scalars")
    image = vtk.vtkImageData()
    image.SetDimensions(nx, ny, nz)
    image.SetSpacing(*spacing)
    image.SetOrigin(0.0, 0.0, 0.0)
    image.GetPointData().SetScalars(scalars)
    return image


# --------------------------------------------------------------------------
# Transfer function (ParaView preset JSON)
# --------------------------------------------------------------------------

def read_tf(path):
    if not os.path.isfile(path):
        raise PeerError("transfer function file not found: %s" % path)
    try:
        with open(path, "r") as f:
            doc = json.load(f)
    except (OSError, ValueError) as exc:
        raise PeerError("cannot read transfer function %s: %s" % (path, exc))
    if isinstance(doc, list):
        if not doc:
            raise PeerError("bad transfer function %s: empty preset array" % path)
        doc = doc[0]
    if not isinstance(doc, dict):
        raise PeerError("bad transfer function %s: expected a preset object" % path)
    rgb = doc.get("RGBPoints")
    pts = doc.get("Points")
    if not isinstance(rgb, list) or len(rgb) < 4 or len(rgb) % 4:
        raise PeerError("bad transfer function %s: 'RGBPoints' must be x,r,g,b quadruples" % path)
    if not isinstance(pts, list) or len(pts) < 4 or len(pts) % 4:
        raise PeerError("bad transfer function %s: 'Points' must be x,opacity,midpoint,sharpness "
                        "quadruples" % path)
    try:
        rgb = [float(v) for v in rgb]
        pts = [float(v) for v in pts]
    except (TypeError, ValueError):
        raise PeerError("bad transfer function %s: non-numeric point values" % path)
    return doc, rgb, pts


def make_volume_property(doc, rgb, pts):
    import vtk

    ctf = vtk.vtkColorTransferFunction()
    space = str(doc.get("ColorSpace", "RGB")).lower()
    if space == "lab":
        ctf.SetColorSpaceToLab()
    elif space == "hsv":
        ctf.SetColorSpaceToHSV()
    elif space == "diverging":
        ctf.SetColorSpaceToDiverging()
    else:
        ctf.SetColorSpaceToRGB()
    for i in range(0, len(rgb), 4):
        ctf.AddRGBPoint(rgb[i], rgb[i + 1], rgb[i + 2], rgb[i + 3])

    otf = vtk.vtkPiecewiseFunction()
    for i in range(0, len(pts), 4):
        otf.AddPoint(pts[i], pts[i + 1], pts[i + 2], pts[i + 3])

    prop = vtk.vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(1.0)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOn()
    prop.SetAmbient(0.0)
    prop.SetDiffuse(1.0)
    prop.SetSpecular(0.0)
    return prop


# --------------------------------------------------------------------------
# Camera
# --------------------------------------------------------------------------

def default_camera(bounds):
    cx = 0.5 * (bounds[0] + bounds[1])
    cy = 0.5 * (bounds[2] + bounds[3])
    cz = 0.5 * (bounds[4] + bounds[5])
    radius = 0.5 * math.sqrt((bounds[1] - bounds[0]) ** 2 + (bounds[3] - bounds[2]) ** 2
                             + (bounds[5] - bounds[4]) ** 2)
    radius = max(radius, 1e-6)
    distance = 1.1 * radius / math.sin(math.radians(15.0))
    return {"Position": [cx, cy - distance, cz], "FocalPoint": [cx, cy, cz],
            "ViewUp": [0.0, 0.0, 1.0], "ViewAngle": 30.0}


def read_camera(path):
    if not os.path.isfile(path):
        raise PeerError("camera file not found: %s" % path)
    try:
        with open(path, "r") as f:
            doc = json.load(f)
        cam = {}
        for key in ("Position", "FocalPoint", "ViewUp"):
            vec = [float(v) for v in doc[key]]
            if len(vec) != 3:
                raise ValueError("%s needs 3 numbers" % key)
            cam[key] = vec
        cam["ViewAngle"] = float(doc.get("ViewAngle", 30.0))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise PeerError("bad camera file %s: %s" % (path, exc))
    return cam


# --------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------

def positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError("not an integer: %r" % text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be >= 1: %r" % text)
    return value


def parse_args(argv):
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    ap.add_argument("--volume", required=True, help="single-file NRRD volume (raw or gzip)")
    ap.add_argument("--tf", required=True, help="ParaView preset JSON transfer function")
    ap.add_argument("--size", type=positive_int, default=512, help="image width = height")
    ap.add_argument("--repeats", type=positive_int, default=7, help="timed renders")
    ap.add_argument("--threads", type=positive_int, default=2, help="ray-caster threads")
    ap.add_argument("--sample-step", type=float, default=1.0,
                    help="sample distance in units of the smallest spacing (default 1.0)")
    ap.add_argument("--camera-json", help='{"Position":[..],"FocalPoint":[..],"ViewUp":[..],'
                                          '"ViewAngle":30}')
    ap.add_argument("--png", help="write the last rendered image here")
    ap.add_argument("--json", help="also write the result JSON here")
    return ap.parse_args(argv)


def run(args):
    # Validate every input file before importing VTK or decoding anything big.
    for label, path in (("volume", args.volume), ("transfer function", args.tf),
                        ("camera", args.camera_json)):
        if path is not None and not os.path.isfile(path):
            raise PeerError("%s file not found: %s" % (label, path))
    tf_doc, rgb, pts = read_tf(args.tf)
    cam_doc = read_camera(args.camera_json) if args.camera_json else None
    if not (args.sample_step > 0 and math.isfinite(args.sample_step)):
        raise PeerError("--sample-step must be a positive number")
    import vtk

    t_read = time.perf_counter()
    arr, spacing = read_nrrd(args.volume)

    # Keep stdout for the single JSON line: VTK messages go to stderr.
    out_win = vtk.vtkOutputWindow.GetInstance()
    if hasattr(out_win, "SetDisplayModeToAlwaysStdErr"):
        out_win.SetDisplayModeToAlwaysStdErr()

    image = make_image_data(arr, spacing)
    read_s = time.perf_counter() - t_read   # file to vtkImageData
    prop = make_volume_property(tf_doc, rgb, pts)

    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputData(image)
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(args.sample_step * min(spacing))
    mapper.SetImageSampleDistance(1.0)
    if hasattr(mapper, "SetNumberOfThreads"):
        mapper.SetNumberOfThreads(args.threads)
        threads = mapper.GetNumberOfThreads()
    else:
        vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
        threads = args.threads

    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    renderer = vtk.vtkRenderer()
    renderer.SetBackground(0.0, 0.0, 0.0)
    renderer.AddVolume(volume)

    ren_win = vtk.vtkRenderWindow()
    if ren_win.GetClassName() == "vtkXOpenGLRenderWindow" and not os.environ.get("DISPLAY"):
        # Debian's VTK renders offscreen through GLX: it still needs an X server.
        raise PeerError("no X display (DISPLAY unset): run under 'xvfb-run -a /usr/bin/python3 ...'")
    ren_win.SetOffScreenRendering(1)
    ren_win.SetMultiSamples(0)
    ren_win.SetSize(args.size, args.size)
    ren_win.AddRenderer(renderer)

    if cam_doc is None:
        cam_doc = default_camera(image.GetBounds())
    camera = renderer.GetActiveCamera()
    camera.SetPosition(*cam_doc["Position"])
    camera.SetFocalPoint(*cam_doc["FocalPoint"])
    camera.SetViewUp(*cam_doc["ViewUp"])
    camera.SetViewAngle(cam_doc["ViewAngle"])
    camera.OrthogonalizeViewUp()
    renderer.ResetCameraClippingRange()

    # Lights after the camera is set: the light kit's lights follow the camera.
    lightkit = vtk.vtkLightKit()
    lightkit.AddLightsToRenderer(renderer)

    def render_once():
        # Touch the camera so nothing in the pipeline can treat the frame as
        # unchanged; vtkFixedPointVolumeRayCastMapper ray casts on every Render().
        camera.Azimuth(0.0)
        camera.Modified()
        renderer.Modified()
        t0 = time.perf_counter()
        ren_win.Render()
        return time.perf_counter() - t0

    first = render_once()           # builds gradient / normal encodings
    times = [render_once() for _ in range(args.repeats)]
    draw_time = mapper.GetTimeToDraw()   # mapper's own ray-cast time, last frame
    if draw_time <= 0.0:
        print("%s: warning: mapper reports no ray-cast time for the last frame" % PROG,
              file=sys.stderr)

    result = {
        "peer": "vtkFixedPointVolumeRayCastMapper",
        "vtk_version": vtk.vtkVersion.GetVTKVersion(),
        "volume": os.path.basename(args.volume),
        "tf": os.path.basename(args.tf),
        "size": args.size,
        "threads": threads,
        "read_s": round(read_s, 6),
        "first_render_s": round(first, 6),
        "render_median_s": round(statistics.median(times), 6),
        "render_min_s": round(min(times), 6),
        "render_max_s": round(max(times), 6),
        "repeats": args.repeats,
        "render_times_s": [round(t, 6) for t in times],
        "mapper_time_to_draw_s": round(draw_time, 6),
        "sample_distance": mapper.GetSampleDistance(),
        "image_sample_distance": mapper.GetImageSampleDistance(),
    }

    if args.png:
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(ren_win)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.ShouldRerenderOff()     # the last timed frame, not a new one
        grab.Update()
        writer = vtk.vtkPNGWriter()
        writer.SetFileName(args.png)
        writer.SetInputConnection(grab.GetOutputPort())
        writer.Write()
        if not os.path.isfile(args.png):
            raise PeerError("could not write PNG: %s" % args.png)

    line = json.dumps(result)
    if args.json:
        try:
            with open(args.json, "w") as f:
                f.write(line + "\n")
        except OSError as exc:
            raise PeerError("cannot write %s: %s" % (args.json, exc))
    print(line)
    sys.stdout.flush()


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        run(args)
    except PeerError as exc:
        print("%s: error: %s" % (PROG, exc), file=sys.stderr)
        return 1
    except ImportError as exc:
        print("%s: error: %s (run with Debian's /usr/bin/python3, which has python3-vtk9 "
              "and numpy)" % (PROG, exc), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
