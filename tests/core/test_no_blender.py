"""The core imports without Blender: every module of bake/core (and the evaluation's maths)
in a fresh interpreter in which bpy, mathutils and OpenEXR cannot be imported."""

import os
import pathlib
import subprocess
import sys

import indirect_spotlights

PACKAGE = pathlib.Path(indirect_spotlights.__file__).parent
PURE = ["bake.evaluation.metrics", "bake.evaluation.png"]

PROBE = """
import importlib, pkgutil, sys
sys.path.insert(0, {here!r})
from conftest import BlenderBlocked
sys.meta_path.insert(0, BlenderBlocked())
import indirect_spotlights.bake.core as core
names = ["indirect_spotlights.bake.core." + m.name for m in pkgutil.iter_modules(core.__path__)]
names += ["indirect_spotlights." + name for name in {pure!r}]
for name in names:
    importlib.import_module(name)
print(len(names))
"""


def test_every_core_module_imports_with_blender_blocked():
    modules = sorted(path.stem for path in (PACKAGE / "bake" / "core").glob("*.py")
                     if path.stem != "__init__")
    assert len(modules) >= 20  # the layout this test guards is there
    here = os.path.dirname(os.path.abspath(__file__))
    result = subprocess.run([sys.executable, "-c", PROBE.format(here=here, pure=PURE)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout.split()[-1]) == len(modules) + len(PURE)


def test_the_blocker_refuses_blender():
    here = os.path.dirname(os.path.abspath(__file__))
    probe = (f"import sys; sys.path.insert(0, {here!r}); from conftest import BlenderBlocked; "
             "sys.meta_path.insert(0, BlenderBlocked()); import mathutils")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode != 0 and "mathutils is blocked" in result.stderr
