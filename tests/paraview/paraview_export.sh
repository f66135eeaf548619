#!/usr/bin/env bash
# The export to ParaView, run in ParaView itself (ctest label "paraview"; scripts/
# paraview-tests.sh runs it): a state ParaView saved is animated by Keylight, exported with
# `keylight export-paraview`, and the script is run by pvpython; its frames must show the
# volume where Keylight's frames show it.
#
#   paraview_export.sh KEYLIGHT PVPYTHON WORK_DIR
set -euo pipefail
keylight=$1 pvpython=$2 work=$3
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work" && mkdir -p "$work"
python3 "$here/write_test_volume.py" "$work/ball.nrrd"
xvfb-run -a "$pvpython" "$here/make_states.py" "$work/ball.nrrd" "$work" 12 spline_sequence
"$keylight" animate "$work/spline_sequence.pvsm" -o "$work/out" --fps 12 --frame 0-3 --key-n 3 --view-size 32 \
  --no-video -q > /dev/null
"$keylight" export-paraview "$work/out/lightpath.json" -o "$work/lights.py"
start=$(date +%s.%N)
xvfb-run -a "$pvpython" "$work/lights.py" --output "$work/paraview_frames"
echo "pvpython lights.py: 4 frames in $(python3 -c 'import sys; print(round(float(sys.argv[2]) - float(sys.argv[1]), 1))' "$start" "$(date +%s.%N)") s"
xvfb-run -a "$pvpython" "$here/check_frames.py" "$work/paraview_frames" "$work/out/frames" 4 64 48
