"""Shared fixtures: the add-on registered once per session, a fresh empty file per test."""

from __future__ import annotations

import pytest

import indirect_spotlights


@pytest.fixture(scope="session")
def addon():
    # bpy is imported here, not at module level, so the NumPy-core tests run without it.
    indirect_spotlights.register()
    yield indirect_spotlights
    indirect_spotlights.unregister()


@pytest.fixture
def empty_scene(addon):
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene


_exit_status = [0]


def pytest_sessionfinish(session, exitstatus):
    _exit_status[0] = int(exitstatus)


def pytest_unconfigure(config):
    # The bpy 4.2 module segfaults at interpreter exit once the add-on's properties were
    # registered (see bake/versions.py); end the run here, after the summary, with its status.
    import sys

    if "bpy" in sys.modules:
        from indirect_spotlights.bake.versions import exit_code_for_bpy_module

        exit_code_for_bpy_module(_exit_status[0])
