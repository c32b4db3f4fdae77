#!/usr/bin/env bash
# Progressive transmission, measured (docs/streaming.md): six models streamed, beside an MSFT_lod
# chain and a plain download.
#   bash scripts/stream_bench.sh [OUT_DIR] [RATE_BYTES_PER_S]   (defaults: build-test/streaming, 1 MB/s)
# Uses build-test/ (scripts/test.sh builds it); writes OUT_DIR/streaming.{json,png}.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
out=${1:-build-test/streaming}
rate=${2:-1000000}
bench=build-test/bench/pm_stream_bench
subdivide=build-test/bench/pm_subdivide
for tool in "$bench" "$subdivide"; do
  [ -x "$tool" ] || { echo "stream_bench.sh: $tool is missing: build it first (bash scripts/test.sh)" >&2; exit 1; }
done
mkdir -p "$out"
[ -s "$out/wuson60k.glb" ] || "$subdivide" Testwuson 2 "$out/wuson60k.glb" >/dev/null
"$bench" "$out" "$rate" assets/hand.glb assets/robot.glb tests/data/models/Fox.glb tests/data/models/BCN_Epileptic.glb \
  tests/data/models/Testwuson.glb "$out/wuson60k.glb"
