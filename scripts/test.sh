#!/usr/bin/env bash
# Fresh machine to green tests: installs the Debian packages, builds, runs the suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
# The checks against ParaView itself (label "paraview") have their own script,
# scripts/paraview-tests.sh, which installs ParaView first.
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 300 -LE paraview
