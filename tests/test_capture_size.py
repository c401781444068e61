"""A finer capture buys accuracy, not lights (issue #35): the adaptive default's light count
is set by the level, not by the capture's resolution (refine.default_budget), and a capture
of more than refine.COARSE_TEXELS texels is split on a sample and every texel follows the
splits (real bpy, Cycles)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.core import refine
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake

EEVEE_MAX_LIGHTS = 4096


@pytest.mark.parametrize("light_model", ["SPOT", "AREA"])
def test_the_same_level_gets_as_many_lights_at_rsm_256_and_512(addon, light_model):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.small_level(scene)
    bpy.context.view_layer.update()
    counts, texels = [], []
    for resolution in (256, 512):
        report = bake(bpy.context, BakeSettings(resolution=resolution, mode="adaptive",
                                                light_model=light_model))
        counts.append(report.lights)
        texels.append(report.texels)
        assert report.lights == len(emit.generated_lights(scene)) <= EEVEE_MAX_LIGHTS
        np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-6)
    # Four times the texels, above the sample size: before, four times the lights.
    assert texels[1] > 3.5 * texels[0] and texels[1] > refine.COARSE_TEXELS
    assert abs(counts[1] - counts[0]) <= 0.15 * counts[0]
    assert counts[0] > 50

