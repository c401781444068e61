"""An adaptive bake of a closed hall lit through small windows, on sunlit ground: the
light of the floor inside must come from lights inside (issue #18)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.bake.core.settings import BakeSettings

import builders


@pytest.fixture
def hall(empty_scene):
    builders.closed_hall(empty_scene)
    bpy.context.view_layer.update()
    return empty_scene


def _flux_inside_w(scene) -> float:
    """The summed flux (W, channels together) of the generated lights inside the hall."""
    (x0, x1), (y0, y1), (z0, z1) = builders.CLOSED_HALL_INSIDE
    total = 0.0
    for ob in emit.generated_lights(scene):
        x, y, z = ob.matrix_world.translation
        if x0 < x < x1 and y0 < y < y1 and z0 < z < z1:
            total += sum(ob.indirect_spotlight.flux_w)
    return total


@pytest.mark.parametrize("model", ["SPOT", "AREA"])
def test_the_sunlit_floor_inside_is_lit_from_inside(hall, model):
    bake(bpy.context, BakeSettings(resolution=64, mode="texel"))
    inside_w = _flux_inside_w(hall)
    assert inside_w > 0.0
    report = bake(bpy.context, BakeSettings(resolution=64, mode="adaptive", light_model=model))
    assert report.lights <= np.ceil(0.02 * report.texels)
    # The lights inside carry the floor's light and no more: splits by spread alone kept
    # texels of the floor inside and of the ground or the roof outside in one cluster, and
    # its light inside carried 7% more than the floor reflects.
    assert _flux_inside_w(hall) == pytest.approx(inside_w, rel=0.03)
