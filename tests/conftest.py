"""Shared fixtures: the add-on registered once per session, a fresh empty file per test."""

from __future__ import annotations

import bpy
import pytest

import indirect_spotlights


@pytest.fixture(scope="session")
def addon():
    indirect_spotlights.register()
    yield indirect_spotlights
    indirect_spotlights.unregister()


@pytest.fixture
def empty_scene(addon):
    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene
