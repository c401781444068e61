"""Bake quality presets: resolution and matching limits together.

The typical figures shown with each preset are measurements, reproduced by
`.venv/bin/python benchmarks/presets.py` (docs/performance.md): bake time of the Cornell box
and light count of the 12 m procedural level on the reference machine (2 CPU cores).
"""

from __future__ import annotations

PRESETS = {
    # name: (resolution, distance_m, direction, color, depth_m)
    "DRAFT": (128, 1.5, 0.15, 0.15, 0.15),
    "MEDIUM": (256, 1.0, 0.1, 0.1, 0.1),  # the thesis's limits
    "HIGH": (512, 0.5, 0.05, 0.05, 0.05),
}

# Measured with benchmarks/presets.py (bpy 4.5, 2 cores); see docs/performance.md.
# Seconds: the whole bake, then capture to lights (the self-estimate follows the lights).
# Error: `evaluate` on the Cornell box (docs/performance.md: 96 px, 128 samples, no EEVEE),
# 4x4-block relative L1 against Cycles' one-bounce ground truth (its noise: 3.3%).
# They were measured in the Clustered mode, and say so: the adaptive default's figures at
# the presets' resolutions are not measured yet (docs/levels.md has RSM 128 and 256).
TYPICAL = {
    "DRAFT": "Clustered: Cornell box 0.5 s (lights in 0.05 s), error 35%; 12 m level ~70 "
             "lights",
    "MEDIUM": "Clustered: Cornell box 0.8 s (lights in 0.19 s), error 27%; 12 m level ~160 "
              "lights",
    "HIGH": "Clustered: Cornell box 1.4 s (lights in 0.78 s), error 12%; 12 m level ~500 "
            "lights",
}

# Tooltips: what each preset does for the picture, then its measured figures.
ITEMS = [
    ("DRAFT", "Draft", f"Quick look: coarse sampling, loose matching, fewest lights. "
                       f"{TYPICAL['DRAFT']}"),
    ("MEDIUM", "Medium", f"Balanced: the method's own matching, a moderate light count. "
                         f"{TYPICAL['MEDIUM']}"),
    ("HIGH", "High", f"Final: fine sampling, tight matching, the most faithful bounce light. "
                     f"{TYPICAL['HIGH']}"),
    ("CUSTOM", "Custom", "Your own resolution and matching limits"),
]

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
