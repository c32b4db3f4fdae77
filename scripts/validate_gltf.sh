#!/usr/bin/env bash
# Runs the Khronos glTF-Validator on one file: prints counts as JSON, exit 0 when it has no errors.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
script="$here/../shared/tools/gltf-validate.js"
[ -f "$script" ] || script="$here/scripts/gltf-validate.js"
GV_DIR="${GV_DIR:-$here/.tools/gltf-validator}" exec node "$script" "$1"
