# Run by pvpython: the state for docs/images/paraview/round-trip.png. The shared engine CT
# with its reference transfer function, a camera animation of three keyframes (5 frames),
# saved as a state; each frame is also saved as ParaView shows it with its default light
# kit, the look a ParaView user starts from.
#
#   pvpython figure_state.py DATA_DIR OUT_DIR

import json
import os
import sys

from paraview import servermanager
from paraview.simple import (CameraKeyFrame, GetActiveViewOrCreate, GetAnimationScene, GetCameraTrack,
                             GetColorTransferFunction, GetOpacityTransferFunction, OpenDataFile, Render,
                             SaveScreenshot, SaveState, Show)

data_dir, out_dir = sys.argv[1], sys.argv[2]
preset = json.load(open(os.path.join(data_dir, 'tf', 'engine.json')))
preset = preset[0] if isinstance(preset, list) else preset

reader = OpenDataFile(os.path.join(data_dir, 'engine_256x256x110_uint8.nrrd'))
view = GetActiveViewOrCreate('RenderView')
view.ViewSize = [384, 384]
view.OrientationAxesVisibility = 0
display = Show(reader, view)
display.SetRepresentationType('Volume')
array = display.ColorArrayName[1]
lut = GetColorTransferFunction(array)
lut.AutomaticRescaleRangeMode = 'Never'
lut.ColorSpace = preset['ColorSpace']
lut.RGBPoints = preset['RGBPoints']
opacity = GetOpacityTransferFunction(array)
opacity.Points = preset['Points']
Render(view)

scene = GetAnimationScene()
cue = GetCameraTrack(view=view)
keys = []
for time, position in [(0.0, [-300, -450, 300]), (0.5, [550, -250, 250]), (1.0, [450, 500, 150])]:
    k = CameraKeyFrame(KeyTime=time, Position=position, FocalPoint=[127.5, 127.5, 54.5], ViewUp=[0, 0, 1],
                       ViewAngle=30)
    servermanager.ProxyManager().RegisterProxy('animation', 'KeyFrame%s' % k.GetGlobalIDAsString(), k)
    keys.append(k)
cue.KeyFrames = keys
cue.Interpolation = 'Spline'
scene.PlayMode = 'Sequence'
scene.NumberOfFrames = 5
os.makedirs(os.path.join(out_dir, 'lightkit'), exist_ok=True)
for k in range(5):
    scene.AnimationTime = k / 4.0
    SaveScreenshot(os.path.join(out_dir, 'lightkit', '%04d.png' % k), view, ImageResolution=[384, 384])
scene.AnimationTime = 0.0
SaveState(os.path.join(out_dir, 'engine.pvsm'))
