"""Every current benchmark script answers --help (issue #37, benchmarks/README.md).

A script that no longer imports (a renamed product function, a sibling moved to
benchmarks/archive/) fails here, without a bake: each one parses its arguments before it
registers the add-on or builds a scene, so --help costs only the imports. Modules that other
scripts only import (no __main__ block) and the archive are left out.
"""

from __future__ import annotations

import glob
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAIN_BLOCK = 'if __name__ == "__main__":'


def current_scripts() -> list[str]:
    """The scripts directly in benchmarks/ that can be run, relative to the repository."""
    found = []
    for path in sorted(glob.glob(os.path.join(ROOT, "benchmarks", "*.py"))):
        with open(path, encoding="utf-8") as stream:
            if MAIN_BLOCK in stream.read():
                found.append(os.path.relpath(path, ROOT))
    return found


SCRIPTS = current_scripts()


def test_there_are_scripts_to_check():
    # An empty list would pass the parametrized test below by running nothing.
    assert SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS)
def test_script_answers_help(script):
    done = subprocess.run([sys.executable, script, "--help"], cwd=ROOT, env=dict(os.environ),
                          capture_output=True, text=True, timeout=120)
    output = done.stdout + done.stderr
    assert done.returncode == 0, f"{script} --help exited {done.returncode}:\n{output[-3000:]}"
    assert "usage" in output.lower(), f"{script} --help printed no usage:\n{output[-3000:]}"
