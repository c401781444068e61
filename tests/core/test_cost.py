"""The next-step cost estimate (bake/core/cost.py), by hand. No bpy."""

import pytest

from indirect_spotlights.bake.core.cost import next_resolution_step


def test_thesis_mode_quadruples_texels_and_keeps_the_light_count():
    step = next_resolution_step(256, texels=40000, lights=24, capture_s=0.1, cluster_s=0.5,
                                emit_s=0.01, mode="thesis")
    assert (step.resolution, step.texels, step.lights) == (512, 160000, 24)
    assert step.seconds == pytest.approx(4 * 0.6 + 0.01)


def test_texel_mode_quadruples_the_lights_and_their_emission():
    step = next_resolution_step(64, texels=2500, lights=2500, capture_s=0.02, cluster_s=0.0,
                                emit_s=0.2, mode="texel")
    assert (step.resolution, step.texels, step.lights) == (128, 10000, 10000)
    assert step.seconds == pytest.approx(0.08 + 0.8)


def test_nonsense_input_is_refused():
    with pytest.raises(ValueError):
        next_resolution_step(0, texels=1, lights=1, capture_s=0, cluster_s=0, emit_s=0,
                             mode="thesis")
