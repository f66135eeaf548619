#!/usr/bin/env bash
# Fresh machine to the main job on the bundled default scene: installs the Debian
# packages (with ffmpeg for the video), builds, and animates scenes/engine-orbit.json (a
# full orbit of the shared engine CT): per-frame key-light slices, the smooth key-light
# path, fill and detail lights per frame, the rendered frames, the trajectory plot and
# animation.mp4, into out/demo/orbit/. Then, for one view of the same engine
# (scenes/engine.json): the four baseline rigs, a planned rig with its key-light
# landscape, and that rig rendered with its lights drawn over the image, into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --demo
scripts/build.sh
keylight=build/planner/cli/keylight
mkdir -p out/demo
$keylight animate scenes/engine-orbit.json -o out/demo/orbit --fps 12
for preset in headlight lightkit four butterfly; do
  $keylight render scenes/engine.json --preset "$preset" -o "out/demo/engine-$preset.png"
done
$keylight plan scenes/engine.json -o out/demo/engine-rig.json \
  --landscape out/demo/engine-key-landscape.png --slice out/demo/engine-key-slice
$keylight render scenes/engine.json --rig out/demo/engine-rig.json --overlay \
  -o out/demo/engine-planned.png --exr out/demo/engine-planned.exr
echo "demo: animation in out/demo/orbit/ (frames/, lightpath.json, lightpath.png, animation.mp4), stills in out/demo/"
