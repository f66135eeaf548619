#!/usr/bin/env bash
# docs/images/paraview/round-trip.png: a camera animation made in ParaView, lit three ways
# (docs/file-formats.md, "ParaView export"). Columns: ParaView with its default light
# kit; ParaView with the lights Keylight planned (keylight export-paraview); Keylight's own
# frames. Rows: frames 0, 2 and 4.
#
#   tests/bench/paraview/round_trip_figure.sh [BUILD_DIR] [WORK_DIR]
set -euo pipefail
# One X server (Xvfb) for every pvpython run of the script, started here unless there is a
# display already.
if [[ -z "${DISPLAY:-}" ]]; then exec xvfb-run -a bash "$0" "$@"; fi
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../../.." && pwd)
keylight=${1:-$repo/build}/planner/cli/keylight
work=${2:-$repo/bench-out/paraview-round-trip}
data=${KEYLIGHT_DATA_DIR:-$repo/../shared/data}
rm -rf "$work" && mkdir -p "$work"
pvpython "$here/figure_state.py" "$data" "$work"
"$keylight" animate "$work/engine.pvsm" -o "$work/keylight" --fps 4 --no-video -q
"$keylight" export-paraview "$work/keylight/lightpath.json" -o "$work/lights.py" -q
pvpython "$work/lights.py" --output "$work/paraview_keylight"
mkdir -p "$repo/docs/images/paraview"
pvpython "$here/compose.py" "$repo/docs/images/paraview/round-trip.png" 0,2,4 \
  "$work/lightkit" "$work/paraview_keylight" "$work/keylight/frames"
echo "wrote docs/images/paraview/round-trip.png"
