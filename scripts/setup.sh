#!/usr/bin/env bash
# Installs what mocap needs from Debian 12's packages, and nothing else. Idempotent: packages
# already present are left alone, and apt is not touched at all when nothing is missing.
set -euo pipefail
packages=(cmake ninja-build g++ pkg-config libembree-dev libtbb-dev libeigen3-dev libopencv-dev libfmt-dev
          doctest-dev libtomlplusplus-dev libcli11-dev librandom123-dev
          libtinyobjloader-dev nlohmann-json3-dev libtinygltf-dev blender python3-numpy clang libclang-rt-14-dev libopenmpi-dev openmpi-bin
          graphviz clang-format)
# (blender and python3-numpy, which its glTF importer needs, are the test client for motion.bvh
# and motion.glb; clang and its runtime build the sanitize preset and its libFuzzer harnesses;
# OpenMPI lets mocap-eval run a suite across machines: docs/cluster.md.)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
