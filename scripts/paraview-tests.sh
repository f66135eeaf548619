#!/usr/bin/env bash
# The checks against ParaView itself: installs Debian's ParaView (5.11, pvpython) and Xvfb,
# builds, and runs the ctest label "paraview" (tests/paraview/: real state files read back
# camera for camera, and the exported pvpython script run in ParaView). CI runs it after
# scripts/test.sh; docs/file-formats.md says how long it takes.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
scripts/install-deps.sh --paraview
scripts/build.sh  # configures again, so that CMake finds pvpython and xvfb-run
ctest --test-dir build --output-on-failure --timeout 600 -L paraview
echo "paraview-tests.sh: $(( $(date +%s) - start )) s including the install"
