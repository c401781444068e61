"""The extension as Blender's own tool sees it, and clean register/unregister."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BLENDER_EXT = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli",
                           "blender_ext.py")


def _ext(*args):
    return subprocess.run([sys.executable, BLENDER_EXT, *args], capture_output=True, text=True,
                          timeout=120)


def test_manifest_validates_and_builds(tmp_path):
    result = _ext("validate", REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    result = _ext("build", "--source-dir", REPO, "--output-dir", str(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    archive = tmp_path / "indirect_spotlights-0.1.0.zip"
    names = set(zipfile.ZipFile(archive).namelist())
    assert {"blender_manifest.toml", "__init__.py", "bake/clustering.py", "operators/bake.py",
            "ui/panel.py", "properties/__init__.py", "cli/__init__.py"} <= names
    assert not any(name.startswith(("tests/", ".venv/", ".git/", "out/")) for name in names)


def test_register_then_unregister_leaves_nothing():
    script = textwrap.dedent("""
        import bpy, indirect_spotlights
        def snapshot():
            return (set(dir(bpy.types)), hasattr(bpy.types.Scene, "indirect_spotlights"),
                    hasattr(bpy.types.Object, "indirect_spotlight"),
                    set(dir(bpy.ops.indirect_spotlights)))
        before = snapshot()
        indirect_spotlights.register()
        during = snapshot()
        assert during[1] and during[2], "properties missing"
        assert {"bake", "clear"} <= during[3], during[3]
        assert "VIEW3D_PT_indirect_spotlights" in during[0]
        indirect_spotlights.unregister()
        assert snapshot() == before, "unregister left something behind"
        indirect_spotlights.register()   # and it can come back
        indirect_spotlights.unregister()
        print("clean")
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert "clean" in result.stdout
