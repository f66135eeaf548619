# Run by pvpython: checks the frames the exported script rendered in ParaView against
# Keylight's own frames of the same light path.
#
#   pvpython check_frames.py PARAVIEW_FRAMES_DIR KEYLIGHT_FRAMES_DIR COUNT WIDTH HEIGHT
#
# Each of the COUNT frames must exist in both folders at WIDTH x HEIGHT, and the volume
# must cover the same pixels in both (intersection over union of the pixels that differ
# from the corner pixel, the background, at least 0.8): the same camera looks at the same
# volume. Shading is not compared: ParaView has no multidirectional occlusion.

import os
import sys

import numpy
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOImage import vtkPNGReader


def read(path):
    reader = vtkPNGReader()
    reader.SetFileName(path)
    reader.Update()
    image = reader.GetOutput()
    w, h, _ = image.GetDimensions()
    pixels = vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3].astype(int)
    return w, h, pixels


def covered(pixels):
    return numpy.abs(pixels - pixels[0, 0]).max(axis=2) > 8


paraview_dir, keylight_dir, count, width, height = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:6])
names = sorted(n for n in os.listdir(paraview_dir) if n.endswith('.png'))
if len(names) != count:
    sys.exit('check_frames.py: %d frames in %s, expected %d' % (len(names), paraview_dir, count))
for name in names:
    pw, ph, paraview = read(os.path.join(paraview_dir, name))
    kw, kh, keylight = read(os.path.join(keylight_dir, name))
    if (pw, ph) != (width, height) or (kw, kh) != (width, height):
        sys.exit('check_frames.py: %s is %dx%d in ParaView and %dx%d in Keylight, expected %dx%d' %
                 (name, pw, ph, kw, kh, width, height))
    a, b = covered(paraview), covered(keylight)
    iou = (a & b).sum() / max(1, (a | b).sum())
    print('%s: volume covers %d pixels in ParaView, %d in Keylight, intersection over union %.3f' %
          (name, a.sum(), b.sum(), iou))
    if a.sum() == 0 or iou < 0.8:
        sys.exit('check_frames.py: %s: ParaView and Keylight do not show the volume in the same place' % name)
