"""An adaptive bake weighs the thesis clustering of the same capture and ships whichever has
the lower estimated error (bake/core/choice.py), through real Blender."""

from __future__ import annotations

import bpy
import pytest

import builders
from indirect_spotlights.bake.blender import emit, pipeline
from indirect_spotlights.bake.core import solve
from indirect_spotlights.bake.core.settings import BakeSettings


def _choice(report) -> dict:
    found = [d for d in report.decisions if d["effect"] == "clustering"]
    assert len(found) == 1, report.decisions
    return found[0]


@pytest.mark.parametrize("light_model", ["SPOT", "AREA"])
def test_the_bake_ships_the_clustering_its_estimate_says_is_better(empty_scene, light_model):
    builders.small_level(empty_scene)
    report = pipeline.bake(bpy.context, BakeSettings(resolution=48, mode="adaptive",
                                                     light_model=light_model))
    figures = _choice(report)["figures"]
    errors = {"adaptive": figures["estimated_error_adaptive"],
              "thesis": figures["estimated_error_thesis"]}
    thesis_wins = errors["thesis"] < figures["margin"] * errors["adaptive"]
    assert figures["chosen"] == ("thesis" if thesis_wins else "adaptive")
    assert report.lights == figures[f"lights_{figures['chosen']}"]
    assert report.estimated_error == pytest.approx(errors[figures["chosen"]], abs=1e-4)
    assert len(emit.generated_lights(empty_scene)) == report.lights


def test_the_thesis_clustering_ships_where_its_estimate_is_lower(empty_scene, monkeypatch):
    builders.small_level(empty_scene)
    thesis = pipeline.bake(bpy.context, BakeSettings(resolution=48, mode="thesis"))
    thesis_lights = sorted((tuple(round(v, 4) for v in ob.location), round(ob.data.energy, 4))
                           for ob in emit.generated_lights(empty_scene))
    measured = iter([0.5, 0.1])  # the adaptive lights' estimate, then the thesis's
    real = solve.refine.estimated_error

    def estimated(*args, **kwargs):
        real(*args, **kwargs)
        return next(measured)

    monkeypatch.setattr(solve.refine, "estimated_error", estimated)
    report = pipeline.bake(bpy.context, BakeSettings(resolution=48, mode="adaptive"))
    decision = _choice(report)
    assert decision["figures"]["chosen"] == "thesis"
    assert decision["decided"].startswith("the thesis clustering")
    assert "50%" in decision["why"] and "10%" in decision["why"]
    shipped = sorted((tuple(round(v, 4) for v in ob.location), round(ob.data.energy, 4))
                     for ob in emit.generated_lights(empty_scene))
    assert shipped == thesis_lights
    assert report.estimated_error == pytest.approx(0.1)


def test_without_the_choice_the_adaptive_lights_ship(empty_scene):
    builders.small_level(empty_scene)
    report = pipeline.bake(bpy.context, BakeSettings(
        fixed_effects=frozenset({"choice"}), resolution=48, mode="adaptive"))
    assert not [d for d in report.decisions if d["effect"] == "clustering"]
    assert report.settings["mode"] == "adaptive"
