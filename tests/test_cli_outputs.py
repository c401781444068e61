"""Where the command line writes: never over its input, never through a link or into a
device, each file replaced whole (a temporary file beside it, renamed into place), no
.blend1 left behind, and `--json -` as one JSON line on stdout."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import stat
import subprocess
import sys

import bpy
import pytest

import builders
from indirect_spotlights import cli


@pytest.fixture
def level_file(addon, tmp_path):
    """builders.small_level saved as tmp_path/level.blend; its path."""
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene)
    path = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def _digest(path: str) -> str:
    with open(path, "rb") as stream:
        return hashlib.sha256(stream.read()).hexdigest()


def _generated_lights(path: str) -> list:
    bpy.ops.wm.open_mainfile(filepath=path)
    return [ob for ob in bpy.context.scene.objects if ob.indirect_spotlight.generated]


_REFUSED = {
    # case: (the options after the input, the words of the one error line)
    "output is the input": (["--output", "{input}"], "is the input file"),
    "output is a hard link to the input": (["--output", "{hard_link}"], "is the input file"),
    "json is the input": (["--output", "{new}", "--json", "{input}"], "is the input file"),
    "json is the input, in place": (["--in-place", "--json", "{input}"], "is the input file"),
    "json is the output": (["--output", "{new}", "--json", "{new}"], "is the output .blend"),
    "output is a symbolic link": (["--output", "{symlink}"], "is a symbolic link"),
    "json is a symbolic link": (["--output", "{new}", "--json", "{symlink}"],
                                "is a symbolic link"),
    "output is a pipe": (["--output", "{pipe}"], "is not a regular file"),
    "json is a pipe": (["--output", "{new}", "--json", "{pipe}"], "is not a regular file"),
}


@pytest.mark.parametrize("case", list(_REFUSED))
def test_an_output_that_would_destroy_a_file_is_refused(level_file, tmp_path, capsys, case):
    """Exit 2 and one line, before baking; the input, the link, the file it points to and
    the pipe are as they were, and nothing else appears in the folder."""
    options, words = _REFUSED[case]
    other = tmp_path / "other.blend"
    other.write_bytes(b"the file the link points to")
    paths = {"input": level_file, "new": str(tmp_path / "new.blend"),
             "hard_link": str(tmp_path / "hard_link.blend"),
             "symlink": str(tmp_path / "symlink"), "pipe": str(tmp_path / "pipe")}
    os.link(level_file, paths["hard_link"])
    os.symlink(other, paths["symlink"])
    os.mkfifo(paths["pipe"])
    # A reader on the pipe, so that writing into it cannot block (it must not be written).
    reader = os.open(paths["pipe"], os.O_RDONLY | os.O_NONBLOCK)
    before = sorted(os.listdir(tmp_path)), _digest(level_file), _digest(other)
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        argv = ["bake", level_file, "--resolution", "32", "--quiet",
                *(option.format(**paths) for option in options)]
        assert cli.run(argv, open_file=True) == cli.EXIT_USAGE
        try:
            written = os.read(reader, 1 << 16)
        except BlockingIOError:
            written = b""
    finally:
        os.close(reader)
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(lines) == 1 and words in lines[0], lines
    assert (sorted(os.listdir(tmp_path)), _digest(level_file), _digest(other)) == before
    assert os.path.islink(paths["symlink"]) and stat.S_ISFIFO(os.stat(paths["pipe"]).st_mode)
    assert written == b""
    # The command's signal handlers are gone again.
    assert {number: signal.getsignal(number) for number in handlers} == handlers


def test_in_place_through_a_link_leaves_no_backup_and_keeps_the_link(level_file, tmp_path):
    """--in-place on a symbolic link to the level: the level behind the link is baked, the
    link stays a link, and no .blend1 (nor a temporary file) is left, though Blender's Save
    Versions preference asks for one."""
    assert bpy.context.preferences.filepaths.save_version > 0
    link = str(tmp_path / "link.blend")
    os.symlink(level_file, link)
    assert cli.run(["bake", link, "--in-place", "--resolution", "32", "--quiet"],
                   open_file=True) == cli.EXIT_OK
    assert sorted(os.listdir(tmp_path)) == ["level.blend", "link.blend"]
    assert os.path.islink(link) and os.readlink(link) == level_file
    assert len(_generated_lights(level_file)) > 0


def test_the_old_files_stay_until_the_new_ones_are_whole(level_file, tmp_path):
    """While Blender writes the baked file (its save_post handler), the output and the
    report still hold the previous bake's bytes; afterwards both are the new ones, the
    output with the old file's permissions, and no temporary file is left."""
    output, report = str(tmp_path / "baked.blend"), str(tmp_path / "report.json")
    with open(output, "wb") as stream:
        stream.write(b"the previous bake")
    with open(report, "w", encoding="utf-8") as stream:
        stream.write('{"previous": true}')
    os.chmod(output, 0o640)
    during = []

    @bpy.app.handlers.persistent  # the command opens the level: handlers stay
    def save_post(*_args):
        during.append((_digest(output), _digest(report)))

    old = _digest(output), _digest(report)
    bpy.app.handlers.save_post.append(save_post)
    try:
        assert cli.run(["bake", level_file, "--output", output, "--json", report,
                        "--resolution", "32", "--quiet"], open_file=True) == cli.EXIT_OK
    finally:
        bpy.app.handlers.save_post.remove(save_post)
    assert during == [old]
    with open(report, encoding="utf-8") as stream:
        assert json.load(stream)["output"] == output
    assert stat.S_IMODE(os.stat(output).st_mode) == 0o640
    assert sorted(os.listdir(tmp_path)) == ["baked.blend", "level.blend", "report.json"]
    assert len(_generated_lights(output)) > 0


def test_json_dash_prints_one_json_line_and_nothing_else_on_stdout(level_file, tmp_path):
    output = str(tmp_path / "baked.blend")
    result = subprocess.run(
        [sys.executable, "-m", "indirect_spotlights", "bake", level_file, "--output", output,
         "--json", "-", "--resolution", "32"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 1, result.stdout
    report = json.loads(lines[0])
    assert report["output"] == output and report["lights"] > 0
    assert "Read blend" in result.stderr  # Blender's own lines went to stderr
    assert sorted(os.listdir(tmp_path)) == ["baked.blend", "level.blend"]  # no file "-"


def test_a_folder_as_input_is_named_a_folder(addon, tmp_path, capsys):
    assert cli.run(["bake", str(tmp_path), "--output", str(tmp_path / "o.blend")],
                   open_file=True) == cli.EXIT_USAGE
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert lines == [f"indirect_spotlights: error: {tmp_path} is a folder, not a .blend file"]


def test_the_report_counts_the_lights_in_the_file(addon, tmp_path):
    """A level of two suns, baked, two lights marked Keep, re-baked for one sun: the
    report's lights are the new ones, its lights_in_file every generated light the baked
    file holds (the new, the kept, and whatever a bake of one sun leaves to the other)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene)
    builders.sun(bpy.context.scene, direction=(-0.3, 0.2, -0.9), name="Low Sun")
    level = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=level)
    first, report = str(tmp_path / "first.blend"), str(tmp_path / "report.json")
    assert cli.run(["bake", level, "--output", first, "--resolution", "32", "--quiet"],
                   open_file=True) == cli.EXIT_OK
    lights = _generated_lights(first)
    for ob in lights[:2]:
        ob.indirect_spotlight.keep = True
    bpy.ops.wm.save_mainfile()
    second = str(tmp_path / "second.blend")
    assert cli.run(["bake", first, "--output", second, "--json", report, "--resolution", "32",
                    "--sun", "Sun", "--quiet"], open_file=True) == cli.EXIT_OK
    with open(report, encoding="utf-8") as stream:
        figures = json.load(stream)
    assert figures["kept_lights"] == 2
    assert figures["lights_in_file"] == len(_generated_lights(second))
    assert figures["lights_in_file"] >= figures["lights"] + 2


def test_evaluate_never_writes_its_figures_over_the_input(level_file, tmp_path, capsys):
    """evaluate's --json naming the level (a camera is there, so the evaluation could run):
    refused with exit 2, the level unchanged."""
    builders.camera(bpy.context.scene)
    bpy.ops.wm.save_mainfile()
    before = _digest(level_file)
    assert cli.run(["evaluate", level_file, "--json", level_file, "--resolution", "32",
                    "--size", "8", "--samples", "1", "--no-eevee", "--texel-resolution", "0"],
                   open_file=True) == cli.EXIT_USAGE
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(lines) == 1 and "is the input file" in lines[0], lines
    assert _digest(level_file) == before


def _level_linking_its_sun(tmp_path) -> tuple[str, str]:
    """A library holding the sun, and a level that links it: (level, library) paths."""
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.sun(bpy.context.scene, direction=(0.3, 0.2, -1.0), name="Linked Sun")
    library = str(tmp_path / "sun_library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=library)
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.plane(bpy.context.scene, size=8.0, rgb=(0.8, 0.8, 0.8))
    with bpy.data.libraries.load(library, link=True) as (source, linked):
        linked.objects = ["Linked Sun"]
    for ob in linked.objects:
        bpy.context.scene.collection.objects.link(ob)
    level = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=level)
    return level, library


@pytest.mark.parametrize("option", ["--output", "--json"])
def test_a_library_the_level_links_is_never_written(addon, tmp_path, capsys, option):
    # Issue #36: --output naming the linked library replaced it, and the next bake found no
    # sun. Refused before the bake, the library as it was.
    level, library = _level_linking_its_sun(tmp_path)
    before = _digest(library)
    argv = ["bake", level, "--resolution", "16"]
    argv += (["--output", library] if option == "--output"
             else ["--output", str(tmp_path / "baked.blend"), "--json", library])
    assert cli.run(argv, open_file=True) == cli.EXIT_USAGE
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(lines) == 1 and "is the library 'sun_library.blend'" in lines[0], lines
    assert _digest(library) == before and not os.path.exists(tmp_path / "baked.blend")


def test_a_path_whose_bytes_are_not_utf8_is_refused_in_one_line(level_file, tmp_path, capsys):
    # Issue #36: a 0xff byte in the input's name was exit 1 with "'utf-8' codec can't
    # decode byte 0xff". Blender reads paths as UTF-8; the shell hands such bytes on as
    # they are (os.fsdecode's surrogates).
    import shutil

    odd = os.fsdecode(os.fsencode(str(tmp_path)) + b"/lev\xffel.blend")
    shutil.copyfile(level_file, odd)
    assert cli.run(["bake", odd, "--output", str(tmp_path / "baked.blend")],
                   open_file=True) == cli.EXIT_USAGE
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(lines) == 1 and "not UTF-8" in lines[0] and "lev\\xffel" in lines[0], lines
    assert cli.run(["bake", level_file, "--output", odd + ".out.blend"],
                   open_file=True) == cli.EXIT_USAGE
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(lines) == 1 and "--output" in lines[0] and "not UTF-8" in lines[0], lines
    assert not os.path.exists(tmp_path / "baked.blend")
