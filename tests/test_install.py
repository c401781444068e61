"""The shipped product: scripts/build.py's zips, installed the way Blender installs them.

The install runs in a fresh interpreter that cannot see the development OpenEXR (-I -S and a
view of the venv's site-packages without it), so the bake can only read its EXR through the
OpenEXR wheel bundled in the zip; the zip without OpenEXR installs too, and its bake says in
one line that OpenEXR is missing.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
import zipfile

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MANIFEST = os.path.join(REPO, "blender_manifest.toml")
PLATFORMS = ("windows_x64", "macos_arm64", "macos_x64", "linux_x64")
WHEEL_TAGS = {"windows_x64": "win_amd64", "macos_arm64": "macosx_11_0_arm64",
              "macos_x64": "macosx_10_15_x86_64", "linux_x64": "manylinux_2_28_x86_64"}


def _stem():
    with open(MANIFEST, "rb") as handle:
        manifest = tomllib.load(handle)
    return f"{manifest['id']}-{manifest['version']}"


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    """Run the build command once; returns its output folder."""
    out = tmp_path_factory.mktemp("dist")
    with open(MANIFEST, encoding="utf-8") as handle:
        before = handle.read()
    result = subprocess.run([sys.executable, os.path.join(REPO, "scripts", "build.py"),
                             "--split-platforms", "--output-dir", str(out)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    with open(MANIFEST, encoding="utf-8") as handle:
        assert handle.read() == before, "the committed manifest must already list the wheels"
    return out


def test_build_bundles_openexr_for_every_platform_and_python(dist):
    names = set(zipfile.ZipFile(dist / f"{_stem()}.zip").namelist())
    wheels = {name for name in names if name.endswith(".whl")}
    expected = {f"wheels/openexr-3.5.3-{tag}-{tag}-{WHEEL_TAGS[plat]}.whl"
                for tag in ("cp311", "cp313") for plat in PLATFORMS}
    assert wheels == expected
    assert not any("numpy" in name for name in names), "Blender ships numpy"
    assert {"blender_manifest.toml", "__init__.py", "bake/core/clustering.py", "operators/bake.py",
            "ui/panel.py", "properties/__init__.py", "properties/preset_figures.json",
            "cli/__init__.py"} <= names
    assert not any(name.startswith(("tests/", ".venv", ".git/", "out/", "dist/", "scripts/"))
                   for name in names)
    for plat in PLATFORMS:
        archive = zipfile.ZipFile(dist / f"{_stem()}-{plat}.zip")
        split_wheels = {name for name in archive.namelist() if name.endswith(".whl")}
        assert split_wheels == {w for w in expected if w.endswith(WHEEL_TAGS[plat] + ".whl")}
        generated = tomllib.loads(archive.read("blender_manifest.toml").decode())
        assert generated["build"]["generated"]["platforms"] == [plat.replace("_", "-")]


def test_wheels_are_git_ignored():
    result = subprocess.run(["git", "-C", REPO, "check-ignore", "-q",
                             "wheels/openexr-3.5.3-cp311-cp311-win_amd64.whl"])
    assert result.returncode == 0
    tracked = subprocess.run(["git", "-C", REPO, "ls-files", "*.whl"], capture_output=True,
                             text=True).stdout
    assert tracked == ""


_INSTALL_AND_BAKE = textwrap.dedent("""
    import json, os, sys
    zip_path, repo_dir, tests_dir = sys.argv[1:4]
    try:
        import OpenEXR
        raise SystemExit("the development OpenEXR is visible: " + OpenEXR.__file__)
    except ImportError:
        pass
    import bpy
    sys.path.append(tests_dir)
    import builders
    bpy.context.preferences.extensions.repos.new(
        name="Install Test", module="install_test", custom_directory=repo_dir, source="USER")
    result = bpy.ops.extensions.package_install_files(
        filepath=zip_path, repo="install_test", enable_on_install=True)
    assert result == {"FINISHED"}, result
    package = "bl_ext.install_test.indirect_spotlights"
    assert package in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.plane(scene, size=2.0, rgb=(0.5, 0.25, 0.1))
    builders.sun(scene, strength=3.0)
    scene.indirect_spotlights.resolution = 16
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    lights = [ob for ob in scene.objects if ob.type == "LIGHT" and ob.indirect_spotlight.generated]
    flux = [sum(ob.indirect_spotlight.flux_w[c] for ob in lights) for c in range(3)]

    import OpenEXR
    print(json.dumps({
        "openexr": OpenEXR.__file__,
        "extensions_local": bpy.utils.user_resource("EXTENSIONS", path=".local"),
        "package": sys.modules[package].__file__,
        "checkout_imported": "indirect_spotlights" in sys.modules,
        "lights": len(lights), "flux_w": flux, "python": list(sys.version_info[:2]),
    }))
    versions = sys.modules[package + ".bake.blender.versions"]
    raise SystemExit(versions.exit_code_for_bpy_module(0))
""")


def _blender_platform():
    machine = {"x86_64": "x64", "amd64": "x64", "arm64": "arm64", "aarch64": "arm64"}[
        platform.machine().lower()]
    system = {"linux": "linux", "darwin": "macos", "win32": "windows"}[sys.platform]
    return f"{system}_{machine}"


def _install_and_run(script, archive, tmp_path):
    """Run script (argv: zip, repository folder, tests folder) in a fresh interpreter that sees
    a view of the venv's packages (bpy, numpy, ...) without OpenEXR and without the .pth that
    makes this checkout importable."""
    view = tmp_path / "site"
    view.mkdir()
    site = sysconfig.get_paths()["purelib"]
    for entry in os.listdir(site):
        if entry.lower().startswith(("openexr", "imath")) or entry.endswith(".pth"):
            continue
        os.symlink(os.path.join(site, entry), view / entry)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "blender"))
    bootstrap = f"import sys; sys.path.insert(0, {str(view)!r}); exec(sys.argv.pop(1))"
    return subprocess.run(
        [sys.executable, "-I", "-S", "-c", bootstrap, script, str(archive),
         str(tmp_path / "repo"), os.path.dirname(os.path.abspath(__file__))],
        capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)


def test_installed_zip_bakes_with_the_bundled_openexr(dist, tmp_path):
    archive = dist / f"{_stem()}-{_blender_platform()}.zip"
    result = _install_and_run(_INSTALL_AND_BAKE, archive, tmp_path)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    local = os.path.realpath(report["extensions_local"])
    assert os.path.realpath(report["openexr"]).startswith(local + os.sep), report
    tag = "cpython-{}{}".format(*report["python"])
    assert tag in os.path.basename(report["openexr"]), report
    assert os.path.realpath(report["package"]).startswith(str(tmp_path / "repo")), report
    assert not report["checkout_imported"]
    # A 2 m x 2 m plane of albedo (0.5, 0.25, 0.1) under a sun of 3 W/m² reflects 4 m² x 3 x
    # albedo W (all of it seen by the 16-texel map, which covers the plane exactly).
    assert report["lights"] >= 1
    assert report["flux_w"] == pytest.approx([6.0, 3.0, 1.2], rel=1e-3)


def test_zip_without_openexr_installs_and_its_bake_says_openexr_is_missing(dist, tmp_path):
    # What a Linux arm64 or Windows arm64 user gets before installing OpenEXR: the zip installs
    # (its manifest names no platform), and the bake stops with one line, no traceback.
    script = _INSTALL_AND_BAKE.replace(
        'assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}',
        'try:\n'
        '    bpy.ops.indirect_spotlights.bake()\n'
        'except RuntimeError as error:\n'
        '    print(json.dumps({"error": str(error), "lights": len(scene.objects)}))\n'
        '    versions = sys.modules[package + ".bake.blender.versions"]\n'
        '    raise SystemExit(versions.exit_code_for_bpy_module(0))\n'
        'raise SystemExit("the bake finished without OpenEXR")')
    assert script != _INSTALL_AND_BAKE
    archive = dist / f"{_stem()}-without_openexr.zip"
    assert not [name for name in zipfile.ZipFile(archive).namelist() if name.endswith(".whl")]
    result = _install_and_run(script, archive, tmp_path)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    # bpy.ops raises the operator's ERROR report as "Error: <message>\n".
    message = report["error"].strip()
    assert message.startswith("Error: OpenEXR, which reads the bake's renders, is missing"), message
    assert "\n" not in message and "pip install OpenEXR" in message, message
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    assert report["lights"] == 2, report  # the plane and the sun: no light was made
