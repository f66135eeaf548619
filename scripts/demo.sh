#!/usr/bin/env bash
# Fresh machine to the main job on the bundled default scene: installs the Debian
# packages, builds, renders scenes/engine.json (the shared engine CT) under each baseline
# light rig, plans a rig for it (key, fill and detail lights) and renders that with the
# lights drawn over the image, into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
mkdir -p out/demo
for preset in headlight lightkit four butterfly; do
  build/planner/cli/keylight render scenes/engine.json --preset "$preset" -o "out/demo/engine-$preset.png"
done
build/planner/cli/keylight plan scenes/engine.json -o out/demo/engine-rig.json \
  --landscape out/demo/engine-key-landscape.png --slice out/demo/engine-key-slice
build/planner/cli/keylight render scenes/engine.json --rig out/demo/engine-rig.json --overlay \
  -o out/demo/engine-planned.png --exr out/demo/engine-planned.exr
echo "demo: images in out/demo/"
