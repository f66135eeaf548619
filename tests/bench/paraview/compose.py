# Run by pvpython: puts frames side by side, one row per frame, one column per folder.
#
#   pvpython compose.py OUT.png FRAMES FOLDER...      (FRAMES: comma-separated numbers)

import sys

import numpy
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkIOImage import vtkPNGReader, vtkPNGWriter


def read(path):
    reader = vtkPNGReader()
    reader.SetFileName(path)
    reader.Update()
    image = reader.GetOutput()
    w, h, _ = image.GetDimensions()
    return vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]


out, frames, folders = sys.argv[1], [int(f) for f in sys.argv[2].split(',')], sys.argv[3:]
gap = 4
rows = []
for f in frames:
    tiles = [read('%s/%04d.png' % (folder, f)) for folder in folders]
    row = tiles[0]
    for t in tiles[1:]:
        row = numpy.concatenate([row, numpy.full((t.shape[0], gap, 3), 255, numpy.uint8), t], axis=1)
    rows.append(row)
sheet = rows[0]
for r in rows[1:]:
    sheet = numpy.concatenate([numpy.full((gap, r.shape[1], 3), 255, numpy.uint8), sheet], axis=0)
    sheet = numpy.concatenate([r, sheet], axis=0)  # VTK images run bottom to top
image = vtkImageData()
image.SetDimensions(sheet.shape[1], sheet.shape[0], 1)
image.GetPointData().SetScalars(numpy_to_vtk(numpy.ascontiguousarray(sheet).reshape(-1, 3)))
writer = vtkPNGWriter()
writer.SetFileName(out)
writer.SetInputData(image)
writer.Write()
