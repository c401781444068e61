"""The table of settings (bake/core/setting_table.py) is the one place a setting is defined:
the core's defaults and validation and the command's options are made from it."""

from __future__ import annotations

import dataclasses
import math

import pytest

from indirect_spotlights import cli
from indirect_spotlights.bake.core import setting_table
from indirect_spotlights.bake.core.errors import BakeInputError
from indirect_spotlights.bake.core.matching import MatchLimits
from indirect_spotlights.bake.core.settings import BakeSettings

_NOT_SETTINGS = {"limits", "fixed_effects"}  # a group of rows, and Live's/benchmarks' own


def test_every_bake_setting_is_a_row_with_the_core_default():
    fields = {f.name for f in dataclasses.fields(BakeSettings)} - _NOT_SETTINGS
    fields |= {f.name for f in dataclasses.fields(MatchLimits)}
    assert {entry.name for entry in setting_table.BAKE} == fields
    settings = BakeSettings()
    for entry in setting_table.BAKE:
        owner = settings.limits if entry.group == "limits" else settings
        assert getattr(owner, entry.name) == entry.default, entry.name


def test_the_core_bakes_what_the_button_bakes_by_default():
    # The panel's default is the adaptive mode; the core's default is the same.
    assert BakeSettings().mode == "adaptive" and BakeSettings().shadows == "AUTO"
    assert BakeSettings().validated() == BakeSettings()


def _sentences(text: str) -> int:
    return sum(text.count(mark) for mark in (". ", "? ", "! "))


def _tooltips():
    for entry in setting_table.BAKE + setting_table.EVALUATE:
        yield entry.name, entry.tooltip
        for choice in entry.choices:
            yield f"{entry.name}={choice.value}", choice.tooltip


@pytest.mark.parametrize("name,tooltip", list(_tooltips()))
def test_each_tooltip_is_one_short_sentence(name, tooltip):
    assert tooltip[0].isupper() or tooltip[0].isdigit(), name
    assert not tooltip.endswith("."), name  # Blender adds the full stop
    assert _sentences(tooltip) == 0 and len(tooltip) <= 160, (name, len(tooltip))
    for jargon in ("NumPy", "flux", "Lambertian", "thesis", "RSM", "sample "):
        assert jargon not in tooltip, (name, jargon)


@pytest.mark.parametrize("entry", [e for e in setting_table.BAKE + setting_table.EVALUATE
                                   if e.low is not None], ids=lambda e: e.name)
def test_a_value_outside_the_range_is_refused_with_the_setting_s_label(entry):
    assert entry.problem(entry.default) is None
    below = entry.low - (1 if isinstance(entry.default, int) else 1e-3 * max(entry.low, 1))
    problem = entry.problem(below)
    assert problem.startswith(entry.label) and "out of range" in problem
    if entry.high is not None:
        assert "out of range" in entry.problem(entry.high * 2 + 1)
    if isinstance(entry.default, float):
        assert "finite" in entry.problem(math.nan) and "finite" in entry.problem(math.inf)


@pytest.mark.parametrize("change,words", [
    ({"resolution": 3}, "Resolution 3 is out of range 4..8192"),
    ({"mode": "fast"}, "Mode: unknown choice 'fast', use adaptive, thesis or texel"),
    ({"light_budget": 10**7}, "Light Budget 10000000 is out of range 0..1000000"),
    ({"error_target": 0.995}, "Error Target 0.995 is out of range 0..0.99"),
    ({"fixed_effects": frozenset({"colours"})}, "unknown fixed effect colours"),
])
def test_the_core_validates_from_the_table(change, words):
    with pytest.raises(BakeInputError, match=words):
        dataclasses.replace(BakeSettings(), **change).validated()


def test_a_tiny_limit_is_refused_before_it_reaches_the_texel_grid():
    limits = dataclasses.replace(MatchLimits(), distance_m=1e-320)
    with pytest.raises(BakeInputError, match=r"Distance \S+ is out of range 1e-06 or more"):
        BakeSettings(limits=limits).validated()


def test_live_s_draft_mode_is_the_core_s_own():
    assert BakeSettings(mode="draft").validated().mode == "draft"
    assert "draft" not in setting_table.MODE.values


def test_the_command_offers_every_row_with_its_tooltip():
    parser = cli.build_parser()
    commands = parser._subparsers._group_actions[0].choices  # argparse keeps them here
    for command, table in (("bake", setting_table.BAKE),
                           ("evaluate", setting_table.EVALUATE)):
        text = commands[command].format_help()
        for entry in table:
            if entry.flag:
                assert entry.flag in text, (command, entry.flag)
    bake = commands["bake"].parse_args(["level.blend", "--output", "x.blend", "--budget", "7",
                                        "--shadows", "on", "--no-diffuse-only"])
    assert (bake.light_budget, bake.shadows, bake.diffuse_only) == (7, "on", False)
    assert bake.resolution is None  # not given: the scene's stored setting stays
    evaluate = commands["evaluate"].parse_args([])
    for entry in setting_table.EVALUATE:
        assert getattr(evaluate, entry.name) == entry.default
