#!/usr/bin/env bash
# The comparison of issue 4: every method on each real model (and the multi-part robot of
# scripts/make_robot.py, scored whole) at 50/25/10/5% of the triangles,
# scored over held-out animation frames, random poses and the bind pose; writes docs/compare.md,
# docs/compare.json, docs/compare.png and docs/compare_random.png. Extra arguments go to pmeval.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
# The figures come from the build scripts/test.sh makes (-O2), as the corpus gate's do:
# other flags move the last digits.
cmake -S . -B build-test -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g" >/dev/null
cmake --build build-test --target pmeval
./build-test/eval/pmeval --compare assets/hand.glb tests/data/models/Fox.glb tests/data/models/BCN_Epileptic.glb \
  tests/data/models/Testwuson.glb assets/robot.glb --out-dir docs "$@"
