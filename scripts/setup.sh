#!/usr/bin/env bash
# One command for a fresh machine: the .venv (pinned bpy, OpenEXR, test tools), the checkout
# importable as the package `indirect_spotlights`, then the demo bake (skip it: --no-demo).
#
# CI also tests the other ends of the supported range, each in its own venv:
#   bash scripts/setup.sh --no-demo --bpy 4.2   -> .venv-4.2 (Python 3.11, requirements-4.2.txt)
#   bash scripts/setup.sh --no-demo --bpy 5.3   -> .venv-5.3 (Python 3.13, requirements-5.3.txt)
set -euo pipefail
cd "$(dirname "$0")/.."
demo=1
flavour=""
while [ $# -gt 0 ]; do
  case "$1" in
    --no-demo) demo=0 ;;
    --bpy) flavour="$2"; shift ;;
    *) echo "setup: unknown option $1 (use --no-demo, --bpy 4.2|5.3)" >&2; exit 2 ;;
  esac
  shift
done
case "$flavour" in
  "") venv=.venv; requirements=requirements.txt; want=3.11 ;;
  4.2) venv=.venv-4.2; requirements=requirements-4.2.txt; want=3.11 ;;
  5.3) venv=.venv-5.3; requirements=requirements-5.3.txt; want=3.13 ;;
  *) echo "setup: unknown --bpy $flavour (use 4.2 or 5.3)" >&2; exit 2 ;;
esac

find_python() {
  # PYTHON wins; then pythonX.Y on PATH; then a pyenv install of X.Y (whose shim on PATH
  # refuses to run unless that version is selected).
  if [ -n "${PYTHON:-}" ] && [ -z "$flavour" ]; then echo "$PYTHON"; return; fi
  if "python$want" -c "" 2>/dev/null; then echo "python$want"; return; fi
  if command -v pyenv >/dev/null; then
    local candidate
    for candidate in "$(pyenv root)"/versions/"$want"*/bin/python"$want"; do
      if [ -x "$candidate" ]; then echo "$candidate"; return; fi
    done
  fi
  return 1
}
if ! python=$(find_python); then
  echo "setup: Python $want not found; $requirements needs it (set PYTHON=...)" >&2
  exit 1
fi
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$requirements"
# The package is the checkout itself, under its product name whatever the folder is called.
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
mkdir -p "$venv/src"
ln -sfn "$PWD" "$venv/src/indirect_spotlights"
echo "$PWD/$venv/src" > "$site/indirect_spotlights.pth"
"$venv/bin/python" -c 'import indirect_spotlights, bpy, OpenEXR; print("setup: bpy", bpy.app.version_string)'
if [ "$demo" = 1 ]; then
  "$venv/bin/python" scripts/demo.py
fi
