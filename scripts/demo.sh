#!/usr/bin/env bash
# Fresh machine to the main job on the bundled default scene: installs the Debian
# packages, builds, and renders scenes/engine.json (the shared engine CT) under each
# baseline light rig and an oblique key light, into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
mkdir -p out/demo
for preset in headlight lightkit four butterfly; do
  build/planner/cli/keylight render scenes/engine.json --preset "$preset" -o "out/demo/engine-$preset.png"
done
build/planner/cli/keylight render scenes/engine.json -o out/demo/engine-key.png --exr out/demo/engine-key.exr
echo "demo: images in out/demo/"
