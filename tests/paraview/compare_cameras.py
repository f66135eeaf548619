# Compares the cameras of a Keylight light path (keylight animate STATE.pvsm) with the
# cameras ParaView's AnimationScene produced for the same state (make_states.py).
#
#   python3 compare_cameras.py OUT/lightpath.json CASE.cameras.json [TOLERANCE]
#
# Positions and focal points are compared relative to the scene's size (the largest
# coordinate), view angles relative to themselves, and view-ups after orthogonalising
# ParaView's against its view direction (vtkCamera keeps the view-up it was given; the
# image is the same). Frames outside the camera cue's span are left out: there ParaView
# leaves the camera as it was, and Keylight holds the nearest key. Exit status 1 when a
# frame differs by more than TOLERANCE (1e-6).

import json
import math
import sys


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def normalised(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def orthogonal_up(camera):
    view = normalised(sub(camera['FocalPoint'], camera['Position']))
    up = camera['ViewUp']
    d = sum(u * v for u, v in zip(up, view))
    return normalised([u - d * v for u, v in zip(up, view)])


def main():
    path = json.load(open(sys.argv[1]))
    reference = json.load(open(sys.argv[2]))['cameras']
    tolerance = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-6
    frames = path['frames']
    if len(frames) != len(reference):
        print('%s: %d frames, ParaView played %d' % (sys.argv[1], len(frames), len(reference)))
        return 1
    worst, worst_frame, compared = 0.0, 0, 0
    for k, (frame, pv) in enumerate(zip(frames, reference)):
        if not pv.get('in_cue', True):
            continue
        compared += 1
        kl = frame['camera']
        scale = max(abs(x) for x in pv['Position'] + pv['FocalPoint'])
        errors = [abs(a - b) / scale for a, b in zip(kl['Position'], pv['Position'])]
        errors += [abs(a - b) / scale for a, b in zip(kl['FocalPoint'], pv['FocalPoint'])]
        errors += [abs(a - b) for a, b in zip(orthogonal_up(kl), orthogonal_up(pv))]
        errors.append(abs(kl['ViewAngle'] - pv['ViewAngle']) / pv['ViewAngle'])
        if max(errors) > worst:
            worst, worst_frame = max(errors), k
    print('%s: %d frames (%d inside the camera cue), largest relative difference from ParaView %.3g (frame %d)' %
          (sys.argv[2], len(frames), compared, worst, worst_frame))
    return 0 if worst <= tolerance and compared > 0 else 1


if __name__ == '__main__':
    sys.exit(main())
