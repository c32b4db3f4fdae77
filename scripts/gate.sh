#!/usr/bin/env bash
# The quality gate over a corpus (pmeval --gate, docs/quality.md): docs/compare's models, every
# animated skinned model of Debian's assimp-testmodels that the asset zoo builds, and Testwuson
# subdivided to 60k triangles, scored at 50, 25, 10 and 5% of the triangles.
#   bash scripts/gate.sh [OUT_DIR]   score skelpm on the corpus with this build and gate it against
#                                    docs/gate_reference.json (exit 1 on a fail)
#   bash scripts/gate.sh --reference rescore the corpus with skelpm and the tools compared against
#                                    (meshopt, OpenMesh, gltfpack) and rewrite docs/gate_reference.json
# Uses the binaries of build-test/ (scripts/test.sh builds them); PMEVAL and PM_SUBDIVIDE override.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
reference=0
out=build-test/gate
if [ "${1:-}" = "--reference" ]; then reference=1; shift; fi
[ $# -gt 0 ] && out=$1
pmeval=${PMEVAL:-build-test/eval/pmeval}
subdivide=${PM_SUBDIVIDE:-build-test/bench/pm_subdivide}
for tool in "$pmeval" "$subdivide"; do
  [ -x "$tool" ] || { echo "gate.sh: $tool is missing: build it first (bash scripts/test.sh)" >&2; exit 1; }
done
models=$out/models
mkdir -p "$models"
corpus=(assets/hand.glb tests/data/models/Fox.glb tests/data/models/BCN_Epileptic.glb tests/data/models/Testwuson.glb
        assets/robot.glb)
# The asset zoo's assimp models that are skinned and animated (the rest have no clip to hold out,
# or a single triangle).
for rel in BVH/01_01.bvh BVH/01_03.bvh BVH/Boxing_Toes.bvh CSM/ThomasFechten.csm FBX/animation_with_skeleton.fbx \
           FBX/huesitos.fbx SMD/WusonSMD.smd SMD/holy_grailref.smd; do
  src=/usr/share/assimp/models/$rel
  [ -f "$src" ] || { echo "gate.sh: $src is missing (Debian assimp-testmodels)" >&2; exit 1; }
  glb=$models/$(basename "${rel%.*}").glb
  [ -s "$glb" ] || assimp export "$src" "$glb" -fglb2 >/dev/null
  corpus+=("$glb")
done
[ -s "$models/wuson60k.glb" ] || "$subdivide" Testwuson 2 "$models/wuson60k.glb" >/dev/null
corpus+=("$models/wuson60k.glb")
if [ $reference = 1 ]; then
  "$pmeval" --compare "${corpus[@]}" --methods skelpm,meshopt,openmesh,gltfpack --out-dir "$out/reference" -q
  cp "$out/reference/compare.json" docs/gate_reference.json
  echo "gate.sh: wrote docs/gate_reference.json (${#corpus[@]} models)"
else
  "$pmeval" --compare "${corpus[@]}" --methods skelpm --out-dir "$out/new" -q
  "$pmeval" --gate docs/gate_reference.json "$out/new/compare.json"
fi
