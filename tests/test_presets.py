"""The presets' tooltips: built at import from properties/preset_figures.json, the figures
benchmarks/accuracy_sweep.py --write-docs measured in the same run as the README's."""

from __future__ import annotations

import json
import os

import bpy

from indirect_spotlights.properties import presets


def _shipped() -> dict:
    with open(presets.FIGURES_PATH, encoding="utf-8") as stream:
        return json.load(stream)


def test_the_shipped_figures_are_of_todays_presets_from_a_committed_run():
    figures = _shipped()
    assert figures["commit"] and "+" not in figures["commit"], "measured on uncommitted code"
    assert figures["command"].startswith("benchmarks/accuracy_sweep.py")
    scene = figures["tooltip_scene"]
    assert set(figures["presets"]) == set(presets.PRESETS)
    for name, values in presets.PRESETS.items():
        measured = figures["presets"][name]
        assert measured["resolution"] == values[0], f"{name} was measured at another resolution"
        for model, _ in presets.LIGHTS_FOR:
            found = measured[model][scene]
            assert found["bake_s"] > 0 and found["lights"] > 0 and 0 < found["error"] < 1


def test_the_panels_tooltips_are_built_from_the_shipped_figures(addon):
    figures = _shipped()
    scene = figures["tooltip_scene"]
    rna = bpy.types.Scene.bl_rna.properties["indirect_spotlights"].fixed_type
    shown = {item.identifier: item.description
             for item in rna.properties["preset"].enum_items}
    assert shown == {name: description for name, _, description in presets.ITEMS}
    for name in presets.PRESETS:
        assert figures["commit"] in shown[name]
        for model, label in presets.LIGHTS_FOR:
            found = figures["presets"][name][model][scene]
            assert (f"{label} {found['bake_s']:.1f} s, {found['lights']:,} lights, error "
                    f"{found['error']:.0%}") in shown[name]


def test_tooltips_follow_the_figures_given_and_leave_out_what_is_missing():
    figures = {"commit": "abc1234", "cpu_cores": 2, "tooltip_scene": "cornell",
               "scene_labels": {"cornell": "Cornell box"},
               "presets": {"DRAFT": {"resolution": 128,
                                     "SPOT": {"cornell": {"bake_s": 0.42, "lights": 1234,
                                                          "error": 0.137}}}}}
    descriptions = {name: text for name, _, text in presets.items(figures)}
    assert descriptions["DRAFT"].endswith(
        "; measured in Adaptive mode on the Cornell box (2 CPU cores, commit abc1234): Game "
        "Engine 0.4 s, "
        "1,234 lights, error 14%")
    assert "measured" not in descriptions["HIGH"]
    assert descriptions["HIGH"].endswith("not closer to Cycles on every level")
    for text in descriptions.values():  # one sentence each (issue #37)
        assert ". " not in text and not text.endswith(".")
    assert presets.items({}) == presets.items(presets.load_figures("/nonexistent.json"))


def test_the_readme_and_the_curve_table_come_from_the_tooltips_run():
    figures = _shipped()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, "README.md"), encoding="utf-8") as stream:
        readme = stream.read()
    block = readme.split("<!-- accuracy_sweep: begin -->")[1].split("<!-- accuracy_sweep: end")[0]
    with open(os.path.join(root, "docs", "curve.md"), encoding="utf-8") as stream:
        table = stream.read()
    for text in (block, table):
        assert f"commit {figures['commit']}," in text and f"{figures['command']}" in text
    scene = figures["tooltip_scene"]
    for name in presets.PRESETS:
        pair = [figures["presets"][name][model][scene] for model, _ in presets.LIGHTS_FOR]
        assert " / ".join(f"{found['bake_s']:.1f} s {found['error']:.0%}"
                          for found in pair) in block
