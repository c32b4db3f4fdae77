#!/usr/bin/env bash
# Installs everything skelpm's build, tests, benchmarks and demo need on Debian 12 (run as root).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
export DEBIAN_FRONTEND=noninteractive
packages=(
  build-essential cmake ninja-build pkg-config git python3
  libglm-dev libtinygltf-dev nlohmann-json3-dev libstb-dev libopenmesh-dev libcli11-dev
  libgtest-dev libbenchmark-dev libmeshoptimizer-dev gltfpack libdraco-dev
  assimp-utils assimp-testmodels
  libglfw3-dev libosmesa6-dev libimgui-dev
  libcurl4-openssl-dev  # pmview http:// URLs (streaming over HTTP)
  xvfb xdotool  # the window test: an X server of its own, driven by keys
  libx11-dev  # and its drag-and-drop helper (viewer/tests/xdnd_drop.c)
  libgl1-mesa-dri  # GLX through llvmpipe under Xvfb
  clang libclang-rt-14-dev
  # The Python package (python/, pyproject.toml) and its tests: the module's headers, pybind11,
  # numpy, Dask's distributed scheduler, pytest, the venv module, and Blender 3.4 for the add-on
  # test (examples/blender; about 140 MB to download, 540 MB installed).
  python3-dev python3-venv pybind11-dev python3-pybind11 python3-numpy python3-distributed python3-dask
  python3-pytest python3-pytest-timeout blender
)
# Node.js and npm for the validator: use the machine's own if it has one (a nodesource build
# conflicts with Debian's npm package).
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# Khronos glTF-Validator (an npm library) for the output checks, kept inside the checkout.
if [ ! -d "$here/.tools/gltf-validator/node_modules/gltf-validator" ]; then
  mkdir -p "$here/.tools/gltf-validator"
  npm install --silent --no-audit --no-fund --prefix "$here/.tools/gltf-validator" gltf-validator >/dev/null
fi
# glTF-Transform's CLI makes the Draco-compressed test inputs (gltfpack makes the meshopt ones).
if [ ! -x "$here/.tools/gltf-transform/node_modules/.bin/gltf-transform" ]; then
  mkdir -p "$here/.tools/gltf-transform"
  npm install --silent --no-audit --no-fund --prefix "$here/.tools/gltf-transform" @gltf-transform/cli >/dev/null
fi
# The Python side: a venv in the checkout over Debian's python3 (its numpy, dask, distributed,
# pybind11 and pytest through --system-site-packages), with scikit-build-core from PyPI (Debian 12
# has none) for `pip install .`. Made once; pip runs only when the pinned version is missing.
venv="$here/.tools/venv"
if [ ! -x "$venv/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
if ! "$venv/bin/python" -c "import importlib.metadata as m, sys; sys.exit(m.version('scikit-build-core') != '1.2.0')" 2>/dev/null; then
  "$venv/bin/pip" install --quiet --disable-pip-version-check "scikit-build-core==1.2.0"
fi
