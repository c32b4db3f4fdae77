#!/usr/bin/env bash
# The paper's Fig. 2 for our results: headless renders of one animated pose at several triangle
# counts, side by side, in docs/fig2_MODEL.png. Usage: [DISTANCE=radii] scripts/fig2_strip.sh [MODEL.glb [CLIP [TRIS...]]]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
model=${1:-assets/hand.glb}
clip=${2:-curl}
shift $(( $# > 2 ? 2 : $# ))
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(5520 2800 1500 550 275)
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPM_BUILD_VIEWER=ON >/dev/null
cmake --build build --target pmbuild pmview >/dev/null
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
./build/pm/tools/pmbuild -i "$model" -o "$tmp/pm.glb" -q
shots=()
for n in "${counts[@]}"; do
  # 30 frames at 30 per second: the pose one second into the clip.
  ./build/viewer/pmview --headless "$tmp/pm.glb" --clip "$clip" --frames 30 --lod "tris:$n" --distance "${DISTANCE:-2.2}" \
    --size 320x400 --wireframe --screenshot "$tmp/$n.png" >/dev/null
  shots+=("$tmp/$n.png")
done
name=$(basename "$model" .glb)
python3 scripts/png_strip.py "docs/fig2_$name.png" "${shots[@]}"
echo "docs/fig2_$name.png: ${counts[*]} triangles, clip '$clip' at 1 s"
