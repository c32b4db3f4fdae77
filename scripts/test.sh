#!/usr/bin/env bash
# The whole test suite: set up, build (asserts on), run every test with ctest.
#   bash scripts/test.sh              the suite (build-test/)
#   bash scripts/test.sh --sanitize   also the suite under ASan + UBSan (build-asan/)
#   bash scripts/test.sh --fuzz [S]   also each libFuzzer target for S seconds (default 60)
#   bash scripts/test.sh --all        all three (what CI runs: .ci/run)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
sanitize=0 fuzz=0 fuzz_seconds=60
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitize) sanitize=1 ;;
    --fuzz) fuzz=1; if [[ "${2:-}" =~ ^[0-9]+$ ]]; then fuzz_seconds=$2; shift; fi ;;
    --all) sanitize=1; fuzz=1 ;;
    *) echo "test.sh: unknown option $1 (--sanitize, --fuzz [SECONDS], --all)" >&2; exit 1 ;;
  esac
  shift
done
bash scripts/setup.sh
# RelWithDebInfo without NDEBUG: optimised, but asserts stay on in tests.
cmake -S . -B build-test -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g" >/dev/null
cmake --build build-test
ctest --test-dir build-test --output-on-failure -j2
# The Python package: the wheel built as `pip install .` builds it (the libraries and the module
# only, Release; build-python/ keeps its objects between runs), installed into .tools/venv, then
# its tests (the Dask batch on a 2-process LocalCluster, Blender headless) against build-test's tools.
CMAKE_BUILD_PARALLEL_LEVEL=${CMAKE_BUILD_PARALLEL_LEVEL:-2} \
  .tools/venv/bin/pip wheel . --no-build-isolation --no-deps --quiet --disable-pip-version-check -w build-python/
.tools/venv/bin/pip install --no-deps --force-reinstall --quiet --disable-pip-version-check "$(ls -t build-python/skelpm-*.whl | head -1)"
SKELPM_BUILD_DIR="$here/build-test" .tools/venv/bin/python -m pytest python/tests -q
if [ $sanitize = 1 ]; then
  # Every test under ASan + UBSan (leaks included) except the quality bar (Quality.* and the corpus
  # gate QualityCorpus.*: minutes of
  # multi-model builds and metric sampling that the normal pass already covers, several times
  # slower here), the asset zoo (AssetZoo.*: every skinned assimp test model through pmbuild and the
  # validator, likewise covered by the normal pass) and the package test (a consumer cannot link sanitized static libraries).
  start=$(date +%s)
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DPM_SANITIZE=ON >/dev/null
  cmake --build build-asan
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    LSAN_OPTIONS=suppressions=$here/scripts/lsan.supp \
    ctest --test-dir build-asan --output-on-failure -j2 -E '/(Quality|AssetZoo)\.|^QualityCorpus\.' -LE package
  echo "test.sh: sanitizer pass took $(( $(date +%s) - start )) s"
fi
if [ $fuzz = 1 ]; then
  bash scripts/fuzz.sh "$fuzz_seconds"
fi
