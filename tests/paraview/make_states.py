# Run by pvpython (ParaView 5.9-5.12): builds camera animations in ParaView itself, saves
# each as a state file, and records the camera ParaView's own AnimationScene produces at
# every frame, for Keylight's reader to be compared with.
#
#   pvpython make_states.py VOLUME.nrrd OUT_DIR FPS CASE
#
# Writes OUT_DIR/CASE.pvsm and OUT_DIR/CASE.cameras.json, CASE one of those below. Each
# case runs in a fresh ParaView: changing a camera cue's interpolation after ParaView has
# interpolated with it can leave the next camera uninitialised (seen in 5.11), which would
# make the reference, not the reader, wrong.

import json
import math
import os
import sys

from paraview import servermanager
from paraview.simple import (CameraKeyFrame, GetActiveViewOrCreate, GetAnimationScene, GetCameraTrack,
                             GetColorTransferFunction, GetOpacityTransferFunction, OpenDataFile, SaveState, Show)

volume_file, out_dir, fps, case = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]

reader = OpenDataFile(volume_file)
view = GetActiveViewOrCreate('RenderView')
view.ViewSize = [64, 48]
display = Show(reader, view)
display.SetRepresentationType('Volume')
array = display.ColorArrayName[1]
lut = GetColorTransferFunction(array)
lut.RGBPoints = [0.0, 0.1, 0.1, 0.6, 100.0, 0.9, 0.7, 0.3, 255.0, 1.0, 1.0, 0.9]
lut.ColorSpace = 'Lab'
opacity = GetOpacityTransferFunction(array)
opacity.Points = [0.0, 0.0, 0.5, 0.0, 60.0, 0.0, 0.5, 0.0, 200.0, 0.6, 0.4, 0.2, 255.0, 0.9, 0.5, 0.0]
display.ScalarOpacityUnitDistance = 3.0

scene = GetAnimationScene()
cue = GetCameraTrack(view=view)


def keyframe(time, position, focal, up, angle):
    k = CameraKeyFrame(KeyTime=time, Position=position, FocalPoint=focal, ViewUp=up, ViewAngle=angle)
    # ParaView's GUI registers each keyframe it makes (pqAnimationCue); a state saves only
    # registered proxies, so the script does the same.
    servermanager.ProxyManager().RegisterProxy('animation', 'KeyFrame%s' % k.GetGlobalIDAsString(), k)
    return k


def record(name, scene_times):
    cameras = []
    start, end = scene.StartTime, scene.EndTime
    for t in scene_times:
        # ParaView 5.11 leaves the camera undefined on the tick that enters a cue from
        # before its start (zero position, view angle 1e-8: seen here); a tick just before
        # t first makes the tick at t an ordinary one.
        scene.AnimationTime = t - 1e-9
        scene.AnimationTime = t
        c = view.GetActiveCamera()
        # Outside the cue's span ParaView leaves the camera as it was; Keylight holds the
        # nearest key there, so those frames are not compared.
        fraction = (t - start) / (end - start)
        in_cue = cue.StartTime - 1e-12 <= fraction <= cue.EndTime + 1e-12
        cameras.append({'Position': list(c.GetPosition()), 'FocalPoint': list(c.GetFocalPoint()),
                        'ViewUp': list(c.GetViewUp()), 'ViewAngle': c.GetViewAngle(), 'in_cue': in_cue})
    scene.AnimationTime = scene_times[0]
    SaveState(os.path.join(out_dir, name + '.pvsm'))
    with open(os.path.join(out_dir, name + '.cameras.json'), 'w') as f:
        json.dump({'fps': fps, 'cameras': cameras}, f, indent=1)


if case == 'no_volume':
    # The reader shown as an outline: a state with a camera cue but no volume.
    display.SetRepresentationType('Outline')
if case == 'no_camera_cue':
    SaveState(os.path.join(out_dir, case + '.pvsm'))
    sys.exit(0)

# Four uneven keys: the eye circles and rises, the focal point drifts, the camera rolls,
# the view angle narrows.
cue.Mode = 'Interpolate Camera'
cue.KeyFrames = [keyframe(0.0, [24, -160, 30], [24, 24, 24], [0, 0, 1], 30.0),
                 keyframe(0.2, [180, 10, 60], [26, 24, 22], [0.2, 0, 1], 28.0),
                 keyframe(0.65, [30, 190, 90], [30, 26, 24], [0, -0.3, 1], 24.0),
                 keyframe(1.0, [-150, 40, 10], [24, 24, 24], [0, 0, 1], 32.0)]

if case == 'spline_sequence':
    # ParaView's default spline, a Sequence of 25 frames over scene time 0..1.
    cue.Interpolation = 'Spline'
    scene.PlayMode = 'Sequence'
    scene.StartTime, scene.EndTime = 0.0, 1.0
    scene.NumberOfFrames = 25
    record(case, [k / 24.0 for k in range(25)])
elif case == 'linear_realtime':
    # Linear, the cue covering 0.1..0.9 of a scene whose time runs 2..6, in Real Time
    # mode (2 s): Keylight samples it at FPS, ParaView is asked for the same scene times.
    cue.Interpolation = 'Linear'
    cue.StartTime, cue.EndTime = 0.1, 0.9
    scene.PlayMode = 'Real Time'
    scene.StartTime, scene.EndTime = 2.0, 6.0
    scene.Duration = 2
    frames = int(math.floor(2.0 * fps + 1e-9)) + 1
    record(case, [2.0 + 4.0 * min(k / fps, 2.0) / 2.0 for k in range(frames)])
elif case == 'spline_scene_time':
    # The spline in a Sequence of 9 frames over scene time 0..10.
    cue.Interpolation = 'Spline'
    scene.PlayMode = 'Sequence'
    scene.StartTime, scene.EndTime = 0.0, 10.0
    scene.NumberOfFrames = 9
    record(case, [10.0 * k / 8.0 for k in range(9)])
elif case in ('no_volume', 'path_based'):
    if case == 'path_based':
        cue.Mode = 'Path-based'
    scene.NumberOfFrames = 5
    SaveState(os.path.join(out_dir, case + '.pvsm'))
else:
    sys.exit('make_states.py: unknown case ' + case)
