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
