#!/usr/bin/env bash
# Installs the Debian packages Keylight needs to build and test.
# Usage: scripts/install-deps.sh [--bench] [--demo] [--fuzz] [--paraview]
#   --bench adds VTK/Xvfb for the peer benchmark; --demo adds ffmpeg, which `animate` uses
#   (when present) to encode animation.mp4 from the frames; --fuzz adds clang 14 and its
#   libFuzzer runtime (scripts/fuzz.sh); --paraview adds ParaView 5.11 with pvpython and
#   Xvfb, the peer scripts/paraview-tests.sh checks the state reader and the export against.
set -euo pipefail
pkgs=(cmake g++ make pkg-config
      libglm-dev libopenexr-dev libpng-dev libopenimageio-dev libtbb-dev
      nlohmann-json3-dev libcli11-dev libpugixml-dev zlib1g-dev libdeflate-dev libgtest-dev libhwy-dev
      # Debian's CMake configs of OpenImageIO and Imath name files from these two;
      # without them find_package fails ("references the file ... but this file does not exist").
      openimageio-tools python3-imath
      # Cairo draws the render overlay (anti-aliased arrows and text); DejaVu gives its text a font.
      libcairo2-dev fonts-dejavu-core
      # The slice engine's OpenCL backend: the loader and C++ bindings to build it, and
      # PoCL, an OpenCL 3.0 device on this CPU, on which the tests run its kernels.
      ocl-icd-opencl-dev opencl-clhpp-headers pocl-opencl-icd
      # Open MPI, for `mpirun -np N keylight animate` (the tests run two ranks).
      libopenmpi-dev openmpi-bin)
for arg in "$@"; do
  case "$arg" in
    --bench) pkgs+=(python3-vtk9 python3-numpy xvfb xauth) ;;
    --demo) pkgs+=(ffmpeg) ;;
    --fuzz) pkgs+=(clang-14 libclang-rt-14-dev) ;;
    --paraview) pkgs+=(paraview python3-paraview xvfb xauth) ;;
    *) echo "install-deps.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
