#!/usr/bin/env bash
# The export to ParaView, run in ParaView itself (ctest label "paraview"; scripts/
# paraview-tests.sh runs it): a state ParaView saved is animated by Keylight, exported with
# `keylight export-paraview`, and the script is run by pvpython; its frames must show the
# volume where Keylight's frames show it.
#
#   paraview_export.sh KEYLIGHT PVPYTHON WORK_DIR
set -euo pipefail
# One X server (Xvfb) for every pvpython run of the script, started here unless there is a
# display already.
if [[ -z "${DISPLAY:-}" ]]; then exec xvfb-run -a bash "$0" "$@"; fi
keylight=$1 pvpython=$2 work=$3

source "$(dirname "$0")/pvpython_retry.sh"
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work" && mkdir -p "$work"
python3 "$here/write_test_volume.py" "$work/ball.nrrd"
pv "$here/make_states.py" "$work/ball.nrrd" "$work" 12 spline_sequence
"$keylight" animate "$work/spline_sequence.pvsm" -o "$work/out" --fps 12 --frame 0-3 --key-n 3 --view-size 32 \
  --no-video -q > /dev/null
"$keylight" export-paraview "$work/out/lightpath.json" -o "$work/lights.py"
start=$(date +%s.%N)
pv "$work/lights.py" --output "$work/paraview_frames"
echo "pvpython lights.py: 4 frames in $(python3 -c 'import sys; print(round(float(sys.argv[2]) - float(sys.argv[1]), 1))' "$start" "$(date +%s.%N)") s"
pv "$here/check_frames.py" "$work/paraview_frames" "$work/out/frames" 4 64 48
