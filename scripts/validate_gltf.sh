#!/usr/bin/env bash
# Runs the Khronos glTF-Validator on one file: prints counts as JSON, exit 0 when it has no errors.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
GV_DIR="${GV_DIR:-$here/.tools/gltf-validator}" exec node "$here/scripts/gltf-validate.js" "$1"
