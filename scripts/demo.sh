#!/usr/bin/env bash
# The main job: set up, build, and build the progressive mesh of the embedded hand asset.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --target pmbuild
mkdir -p out
./build/pm/tools/pmbuild -i assets/hand.glb -o out/hand.pm.glb --lods 0.5,0.25,0.1 --report out/hand.report.json
ls -l out/hand.pm.glb out/hand.report.json
echo "glTF-Validator on out/hand.pm.glb:"
bash scripts/validate_gltf.sh out/hand.pm.glb
