#!/usr/bin/env bash
# The whole test suite: set up, build (asserts on), run every test with ctest.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
bash scripts/setup.sh
# RelWithDebInfo without NDEBUG: optimised, but asserts stay on in tests.
cmake -S . -B build-test -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g" >/dev/null
cmake --build build-test
ctest --test-dir build-test --output-on-failure -j2
