#!/usr/bin/env bash
# Installs the Debian 12 packages the build and tests need, only those missing.
# Safe to run repeatedly; needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libglm-dev libtbb-dev libcli11-dev nlohmann-json3-dev libopenexr-dev libpng-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libvulkan-dev glslc mesa-vulkan-drivers   # Vulkan backend: headers, shader compiler, lavapipe for the tests
  python3 python3-numpy blender
  libhwy-dev                                # Highway: the portable SIMD layer of the CPU rasterizer
  xvfb xauth x11-utils                      # the viewport tests drive Blender's real UI on a virtual display
  clang libfuzzer-14-dev llvm               # fuzz targets (libFuzzer) and the sanitizer builds' symbolizer
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
