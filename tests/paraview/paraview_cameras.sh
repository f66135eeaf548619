#!/usr/bin/env bash
# Keylight's reading of ParaView state files against ParaView itself (ctest label
# "paraview"; scripts/paraview-tests.sh runs it): ParaView builds camera animations and
# saves real states; `keylight animate STATE.pvsm` must sample the cameras ParaView's own
# AnimationScene produces, within 1e-6 relative; and states ParaView saves without a
# camera cue or without a volume must be one-line errors with exit status 1.
#
#   paraview_cameras.sh KEYLIGHT PVPYTHON WORK_DIR
set -euo pipefail
# One X server (Xvfb) for every pvpython run of the script, started here unless there is a
# display already.
if [[ -z "${DISPLAY:-}" ]]; then exec xvfb-run -a bash "$0" "$@"; fi
keylight=$1 pvpython=$2 work=$3

source "$(dirname "$0")/pvpython_retry.sh"
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work" && mkdir -p "$work"
python3 "$here/write_test_volume.py" "$work/ball.nrrd"
fps=12
for case in spline_sequence linear_realtime spline_scene_time; do
  pv "$here/make_states.py" "$work/ball.nrrd" "$work" $fps $case
  # The cameras are what is compared: the cheapest plan that still runs the whole command.
  "$keylight" animate "$work/$case.pvsm" -o "$work/out_$case" --fps $fps --no-render --no-accessories \
    --key-n 2 --view-size 32 -q > /dev/null
  python3 "$here/compare_cameras.py" "$work/out_$case/lightpath.json" "$work/$case.cameras.json"
done

expect_error() {  # CASE TEXT: animate on the state fails with one line holding TEXT
  local case=$1 text=$2 status=0
  pv "$here/make_states.py" "$work/ball.nrrd" "$work" $fps "$case"
  "$keylight" animate "$work/$case.pvsm" -o "$work/out_$case" -q > "$work/$case.out" 2> "$work/$case.err" || status=$?
  if [[ $status -ne 1 || $(wc -l < "$work/$case.err") -ne 1 ]] || ! grep -qF "$text" "$work/$case.err"; then
    echo "$case: expected exit 1 and one line with '$text'; got exit $status:"; cat "$work/$case.err"; exit 1
  fi
  if [[ -e "$work/out_$case/lightpath.json" ]]; then echo "$case: wrote a light path"; exit 1; fi
  echo "$case: $(cat "$work/$case.err")"
}
expect_error no_camera_cue "no camera animation"
expect_error no_volume "the state shows no volume"
expect_error path_based "mode; Keylight reads camera cues in \"Interpolate Camera\" mode"
