#!/usr/bin/env bash
# One command for a fresh machine: the .venv (pinned bpy, OpenEXR, test tools), the checkout
# importable as the package `indirect_spotlights`, then the demo bake (skip it: --no-demo).
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3.11}
if ! command -v "$python" >/dev/null; then
  echo "setup: $python not found; bpy 4.5 needs Python 3.11 (set PYTHON=...)" >&2
  exit 1
fi
[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
# The package is the checkout itself, under its product name whatever the folder is called.
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
mkdir -p .venv/src
ln -sfn "$PWD" .venv/src/indirect_spotlights
echo "$PWD/.venv/src" > "$site/indirect_spotlights.pth"
.venv/bin/python -c 'import indirect_spotlights, bpy, OpenEXR; print("setup: bpy", bpy.app.version_string)'
if [ "${1:-}" != "--no-demo" ]; then
  .venv/bin/python scripts/demo.py
fi
