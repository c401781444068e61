"""The error a bake shows against the error Cycles renders: on the Cornell box and on a room
lit through one window (the self-estimate's worst case), for thesis clusters, adaptive spots
and adaptive area lights, the measured error lies in the range the bake shows, or outside it
by no more than the ground truth's own noise. Tiny renders (RSM 48, 48 px, 32 samples):
the figures at larger sizes are in docs/adaptive.md, "The self-estimate"."""

from __future__ import annotations

import bpy
import pytest

from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.evaluation.evaluate import EvaluateSettings, evaluate
from indirect_spotlights.demo import cornell_box, scenes

MODES = {"thesis": {"mode": "thesis"}, "adaptive spot": {"mode": "adaptive"},
         "adaptive area": {"mode": "adaptive", "light_model": "AREA"}}
LEVELS = {"cornell": cornell_box.build, "window-lit room": scenes.build_interior}


@pytest.mark.parametrize("level", LEVELS)
def test_the_shown_error_range_holds_the_rendered_error(addon, level):
    LEVELS[level]()
    found = {}
    for mode, options in MODES.items():
        result = evaluate(bpy.context, EvaluateSettings(
            bake=BakeSettings(resolution=48, **options), image_px=48, truth_samples=32,
            light_samples=32, eevee=False, texel_resolution=0, light_noise=False))
        low, high = result.baked.report.estimated_range
        noise = result.truth.noise.block_relative_l1
        found[mode] = (low, result.error, high, noise)
        assert low < result.baked.report.estimated_error < high
    for mode, (low, measured, high, noise) in found.items():
        assert low - noise <= measured <= high + noise, (mode, found)
