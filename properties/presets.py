"""Bake quality presets: resolution and matching limits together.

The figures shown with each preset (its tooltip) come from preset_figures.json, which
`benchmarks/accuracy_sweep.py --write-docs` writes from the same run as the README's figures
and docs/curve.md: the preset in the default mode (adaptive) for each Lights For choice,
on the Cornell box, with the commit it was measured at.
"""

from __future__ import annotations

import json
import os

from ..bake.core import setting_table

PRESETS = {
    # name: (resolution, distance_m, direction, color, depth_m)
    "DRAFT": (128, 1.5, 0.15, 0.15, 0.15),
    "MEDIUM": (256, 1.0, 0.1, 0.1, 0.1),  # the thesis's limits
    "HIGH": (512, 0.5, 0.05, 0.05, 0.05),
}

FIGURES_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "preset_figures.json")
LIGHTS_FOR = tuple((choice.value, choice.label) for choice in setting_table.LIGHT_MODEL.choices)
"""The light models as the panel's Lights For names them, in its order."""


def load_figures(path: str = FIGURES_PATH) -> dict:
    """The measured figures (benchmarks/curve_report.preset_figures), {} if the file is
    missing or unreadable: the tooltips then leave the figures out."""
    try:
        with open(path, encoding="utf-8") as stream:
            return json.load(stream)
    except (OSError, ValueError):
        return {}


def typical(name: str, figures: dict) -> str:
    """The measured figures of one preset as its tooltip shows them ('' without any)."""
    scene = figures.get("tooltip_scene")
    measured = figures.get("presets", {}).get(name, {})
    parts = []
    for model, label in LIGHTS_FOR:
        found = measured.get(model, {}).get(scene)
        if found:
            parts.append(f"{label} {found['bake_s']:.1f} s, {found['lights']:,} lights, "
                         f"error {found['error']:.0%}")
    if not parts:
        return ""
    where = figures.get("scene_labels", {}).get(scene, scene)
    return (f"measured in Adaptive mode on the {where} ({figures.get('cpu_cores', '?')} CPU "
            f"cores, commit {figures.get('commit', '?')}): " + "; ".join(parts))


def items(figures: dict) -> list[tuple[str, str, str]]:
    """The Preset menu's items; each preset's tooltip, one sentence: what it sets, then its
    figures. High is finer, not better everywhere: on the suite it came out worse than
    Medium on some levels (README, Accuracy and cost), so it says so."""
    does = (("DRAFT", "Draft", "Quick look: the sun's view at 128 texels, loose matching"),
            ("MEDIUM", "Medium", "The default: the sun's view at 256 texels, the method's "
                                 "own matching"),
            ("HIGH", "High", "Finer and slower: 512 texels, tight matching, not closer to "
                             "Cycles on every level"))
    return [(name, label, "; ".join(part for part in (text, typical(name, figures)) if part))
            for name, label, text in does] + [
        ("CUSTOM", "Custom", "Your own resolution and matching limits")]


FIGURES = load_figures()
ITEMS = items(FIGURES)

_FIELDS = ("resolution", "distance_m", "direction", "color", "depth_m")
_applying = False  # while a preset writes its fields, their updates must not switch to Custom


def apply(settings) -> None:
    """Set the settings' resolution and limits from their preset (Custom changes nothing)."""
    global _applying
    values = PRESETS.get(settings.preset)
    if values is None:
        return
    _applying = True
    try:
        for name, value in zip(_FIELDS, values):
            if abs(getattr(settings, name) - value) > 1e-6:
                setattr(settings, name, value)
    finally:
        _applying = False


def matches(settings) -> bool:
    """Whether the settings still hold their preset's values (always, while one applies)."""
    if _applying:
        return True
    values = PRESETS.get(settings.preset)
    return values is None or all(abs(getattr(settings, name) - value) <= 1e-6
                                 for name, value in zip(_FIELDS, values))
