#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, clang, ASan + UBSan) in build-fuzz/ and runs each for
# SECONDS (default 60) on a corpus seeded from assets/ and the bad-input catalogue: fuzz_import
# (bytes in memory), fuzz_container (the reader and LodState), fuzz_gltf_files (.gltf with external
# URIs in a sandbox folder), fuzz_view (pmview's load path and its LOD updates), fuzz_manifest
# (pmbuild's batch manifest reader) and fuzz_stream (the streaming reader, seeded with a tiny
# streamable container and its stream section, each behind the byte that seeds the chunk sizes).
# A crash leaves its input in build-fuzz/artifacts/ and fails the script: add it to tests/data/bad/
# (named after what it reproduces, with a row in tests/bad_input_test.cpp) once fixed.
# Usage: bash scripts/fuzz.sh [SECONDS]
# The runs are reproducible: a fixed seed, a fresh corpus from the seeds, and a fixed number of
# executions (PM_FUZZ_RUNS, default 100000) within the SECONDS cap, so CI meets what a developer
# ran before submitting.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
seconds=${1:-60}
jobs=${PM_JOBS:-2}
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DPM_FUZZ=ON \
  -DPM_BUILD_TOOLS=OFF -DPM_BUILD_TESTS=OFF -DPM_BUILD_BENCH=OFF -DPM_BUILD_VIEWER=OFF -DPM_INSTALL=OFF >/dev/null
targets="fuzz_import fuzz_container fuzz_gltf_files fuzz_view fuzz_manifest fuzz_stream"
cmake --build build-fuzz -j "$jobs" --target $targets
mkdir -p build-fuzz/artifacts
status=0
for target in $targets; do
  corpus=build-fuzz/corpus/$target
  rm -rf "$corpus"
  mkdir -p "$corpus"
  # Seeds (copied: libFuzzer writes new inputs into the first corpus folder).
  cp -n tests/data/bad/* tests/data/odd/* "$corpus"/ 2>/dev/null || true
  [ "$target" = fuzz_import ] && cp -n assets/*.glb "$corpus"/
  [ "$target" = fuzz_view ] && cp -n assets/*.glb "$corpus"/
  if [ "$target" = fuzz_manifest ]; then
    # The damaged manifests of the catalogue, and a sound one.
    rm -f "$corpus"/*
    cp tests/data/bad/manifest_*.json "$corpus"/
    printf '{\n "hand.glb": {\n  "builder": "pmbuild 0.1.0, container format 2.0",\n  "input": "in/hand.glb",\n  "options": "frames=30"\n }\n}\n' >"$corpus/seed_valid.json"
  fi
  if [ "$target" = fuzz_stream ]; then
    rm -f "$corpus"/*
    for seed in tests/fuzz/seeds/stream_tiny.glb tests/fuzz/seeds/stream_tiny.section; do
      { printf '\x07'; cat "$seed"; } >"$corpus/$(basename "$seed")"
    done
  fi
  if [ "$target" = fuzz_gltf_files ]; then
    # .gltf only, plus one seed per file the sandbox holds (see tests/fuzz/fuzz_gltf_files.cpp).
    rm -f "$corpus"/*.glb
    for name in a.bin sub/b.bin link_in.bin link_out.bin pipe.bin dir ../secret.bin sub/../a.bin %61.bin; do
      sed "s|missing.bin|$name|" tests/data/bad/gltf_uri_missing.gltf >"$corpus/seed_$(echo "$name" | tr -c 'a-z0-9' _).gltf"
    done
  fi
  echo "== $target: ${seconds}s on $(ls "$corpus" | wc -l) inputs"
  if ! ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
      "build-fuzz/tests/fuzz/$target" "$corpus" -seed=1 -runs="${PM_FUZZ_RUNS:-100000}" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 \
      -artifact_prefix=build-fuzz/artifacts/"$target"- -print_final_stats=1 2>build-fuzz/$target.log; then
    status=1
    tail -60 build-fuzz/$target.log
  fi
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb|^#[0-9]+.*DONE" build-fuzz/$target.log || true
done
exit $status
