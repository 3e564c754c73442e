#!/usr/bin/env bash
# Blender's check of the exports (issue 19), outside CI (bpy is a 950 MB wheel): exports the
# demo log with the mannequin (and each avatar given), imports the .glb and the .bvh in
# Blender 4.5 (bpy from PyPI, headless) and compares bone positions with nemo's to 1 mm.
# Usage: scripts/blender_check.sh [AVATAR.glb ...]
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ! -x .cache/bpy/bin/python ]]; then
  python3 -m venv .cache/bpy
  .cache/bpy/bin/pip install --quiet "bpy==4.5.*"
fi
check() {
  local dir=$1; shift
  cargo run --release -q -p nemo-avatar --example export_check -- "$dir" "$@"
  .cache/bpy/bin/python scripts/blender_check.py "$dir"
}
check .cache/blender-check/mannequin
for a in "$@"; do check ".cache/blender-check/$(basename "$a" .glb)" "$a"; done
