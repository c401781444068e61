"""The one table of the bake's and the evaluation's settings: each setting's default, range,
choices, label, tooltip and command-line option, written once.

Everything else is made from it: BakeSettings' and EvaluateSettings' defaults and their
validation (settings.py, bake/evaluation/evaluate.py), the scene's properties behind the
N-panel (properties/), the Evaluate dialog (operators/evaluate.py) and the options of the
`bake` and `evaluate` commands (cli/). No bpy here.

Words (one for one thing, everywhere a user reads): a *texel* is one pixel of the sun's view
of the level (as a lightmap's texel); *render samples* are Cycles' or EEVEE's samples per
pixel; *bounce lights* are the generated lights. Tooltips are one sentence each, without a
closing full stop (Blender adds it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import light_models
from .bounce import DEFAULT_THRESHOLD, MAX_BOUNCES


@dataclass(frozen=True)
class Choice:
    """One choice of a setting: its value in the core, its word in the panel and its
    tooltip; on the command line it is the value in lower case."""

    value: str
    label: str
    tooltip: str

    @property
    def word(self) -> str:
        return self.value.lower()


@dataclass(frozen=True)
class Setting:
    """One setting.

    name : the field of BakeSettings (limits: of MatchLimits) or EvaluateSettings.
    default : its value where nobody set it: what the button, the command and the core bake.
    low, high : the accepted range, inclusive (None: unbounded; numbers must be finite).
    soft_high : where the panel's slider stops (you may type more).
    unit : "m" for lengths, "factor" for a fraction shown as a slider, "" otherwise.
    flag : the command-line option ("" for none); group: "limits" for the matching limits.
    """

    name: str
    label: str
    tooltip: str
    default: object
    low: float | None = None
    high: float | None = None
    soft_high: float | None = None
    choices: tuple[Choice, ...] = ()
    unit: str = ""
    flag: str = ""
    group: str = ""

    @property
    def values(self) -> tuple[str, ...]:
        return tuple(choice.value for choice in self.choices)

    def problem(self, value) -> str | None:
        """Why value is not a valid value of this setting, or None."""
        if self.choices:
            if value in self.values:
                return None
            names = [choice.word for choice in self.choices]
            return (f"{self.label}: unknown choice {value!r}, use "
                    f"{', '.join(names[:-1])} or {names[-1]}")
        if value is None and self.default is None:
            return None
        if isinstance(self.default, (bool, str)):
            return None
        low = -math.inf if self.low is None else self.low
        high = math.inf if self.high is None else self.high
        if isinstance(value, float):
            if not math.isfinite(value):
                return f"{self.label} {value} must be a finite number"
            # A bound stored in a Blender property is a float32: within one step of it is in.
            low, high = low - _FLOAT32_STEP * abs(low), high + _FLOAT32_STEP * abs(high)
        if low <= value <= high:
            return None
        return f"{self.label} {_number(value)} is out of range {_range_text(self.low, self.high)}"


_FLOAT32_STEP = 2.0**-23
"""The relative step of a float32 (Blender's float properties) next to 1."""


def _number(value) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def _range_text(low, high) -> str:
    if high is None:
        return f"{_number(low)} or more"
    return f"{_number(low)}..{_number(high)}"


MIN_LIMIT = 1e-6
"""The smallest matching limit: below it (1e-6 m, 1 - cos of 0.08 degrees) every texel is
its own light, and a number like 1e-320 would underflow the texel grid's arithmetic."""


MODE = Setting(
    "mode", "Mode", "How the bounce light becomes lights", "adaptive", choices=(
        Choice("adaptive", "Adaptive", "Adds lights where the bounce light is least "
                                       "faithful until the light budget (if 0, 2% of the texels "
                                       "a 256 capture has) is spent"),
        Choice("thesis", "Clustered", "Groups neighbouring surfaces that face the same way and "
                                      "share a color into few lights, the method this add-on "
                                      "started from"),
        Choice("texel", "Per Texel", "One light for every texel: the most faithful, and tens "
                                     "of thousands of lights")),
    flag="--mode")

LIGHT_MODEL = Setting(
    "light_model", "Lights For", "Where the bounce lights will be used: spot lights for a "
    "game engine, area lights for Blender's renders", light_models.SPOT, choices=(
        Choice(light_models.SPOT, "Game Engine", "Spot lights just off their surfaces, which export to "
                                      "glTF and game engines"),
        Choice(light_models.AREA, "Blender Renders", "Area lights as large as their surfaces, the "
                                          "closest to Cycles' own bounce (glTF has no area "
                                          "lights)")),
    flag="--light-model")

BAKE = (
    Setting("sun_name", "Sun", "The sun lamp whose light bounces; empty bakes every sun that "
            "renders", "", flag="--sun"),
    Setting("volume_name", "Bake Volume", "Only what lies inside this empty or box (hidden "
            "from renders) gets bounce lights; empty bakes the whole level but far-off strays",
            "", flag="--volume"),
    Setting("engine", "Capture Engine", "The renderer that captures the sun's view of the "
            "level", "CYCLES", choices=(
                Choice("CYCLES", "Cycles", "Exact positions, fast on the CPU"),
                Choice("EEVEE", "EEVEE", "The engine artists preview in, positions from "
                                         "depth")), flag="--engine"),
    Setting("resolution", "Resolution", "Texels along the longer side of the sun's view: "
            "finer finds smaller surfaces and makes more lights, and bake time grows with its "
            "square", 256, low=4, high=8192, soft_high=2048, flag="--resolution"),
    MODE,
    LIGHT_MODEL,
    Setting("diffuse_only", "Diffuse Only", "Bounce lights light only diffuse surfaces: no "
            "sharp highlights on glossy floors, no glow in fog", True, flag="--diffuse-only"),
    Setting("error_target", "Error Target", "Adaptive mode: stop adding lights once the "
            "estimated error is this low, or spend the whole budget at 0", 0.0, low=0.0,
            high=0.99, unit="factor", flag="--error-target"),
    Setting("distance_m", "Distance", "Surfaces farther apart than this never share a light, "
            "kept by the bake between 8 texels and half the level's size", 1.0, low=MIN_LIMIT,
            unit="m", flag="--distance", group="limits"),
    Setting("direction", "Direction (1 - cos)", "1 - cos of the largest angle between "
            "surfaces that share a light (the panel shows the angle)", 0.1, low=MIN_LIMIT,
            high=2.0, flag="--direction", group="limits"),
    Setting("color", "Color", "Surfaces whose colors differ more than this never share a "
            "light, which keeps color bleeding distinct", 0.1, low=MIN_LIMIT, high=2.0,
            flag="--color", group="limits"),
    Setting("depth_m", "Depth", "Surfaces offset more than this along the way they face never "
            "share a light, which keeps steps and shelves apart", 0.1, low=MIN_LIMIT,
            unit="m", flag="--depth", group="limits"),
    Setting("bounce_intensity", "Bounce Intensity", "Brightens or dims every bounce light at "
            "once, with no re-bake", 1.0, low=0.0, soft_high=4.0, flag="--intensity"),
    Setting("light_budget", "Light Budget", "Most bounce lights in the scene, kept ones "
            "included, or 0 for no limit (Adaptive: 2% of the texels of a 256 capture)", 0, low=0,
            high=1_000_000, soft_high=4096, flag="--budget"),
    Setting("shadows", "Shadows", "Which bounce lights cast shadows", "AUTO", choices=(
        Choice("ON", "On", "Every bounce light casts shadows: slowest, no leaks"),
        Choice("OFF", "Off", "No bounce light casts shadows: fastest, light leaks through "
                             "walls"),
        Choice("AUTO", "Automatic", "Shadows only for the lights whose light would otherwise "
                                    "pass through walls, pillars or floors")),
        flag="--shadows"),
    Setting("max_bounces", "Max Bounces", "How many times sunlight bounces, each further "
            "bounce simulated only where it adds more than the threshold", 1, low=1,
            high=MAX_BOUNCES, flag="--max-bounces"),
    Setting("bounce_threshold", "Bounce Threshold", "Simulate a further bounce only where its "
            "estimated light exceeds this share of the first bounce's",
            DEFAULT_THRESHOLD, low=0.0, high=1.0, unit="factor",
            flag="--bounce-threshold"),
    Setting("drop_outside", "Drop Outside", "Leave out sunlit surfaces that can light nothing "
            "inside the level, such as a roof's top under open sky, and their light", False,
            flag="--drop-outside"),
)
"""The bake's settings, in the order the panel shows them."""

EVALUATE = (
    Setting("image_px", "Image Size", "Pixels along the longer side of the camera images",
            128, low=8, high=4096, soft_high=1024, flag="--size"),
    Setting("samples", "Render Samples", "Cycles render samples per pixel of the ground truth "
            "and of the lights", 256, low=1, high=65536, soft_high=4096, flag="--samples"),
    Setting("eevee_samples", "EEVEE Samples", "EEVEE render samples per pixel of the lights",
            16, low=1, high=65536, flag="--eevee-samples"),
    Setting("eevee_max_lights", "EEVEE Light Limit", "Skip the EEVEE render of bakes with "
            "more lights (4,096 is EEVEE's own limit)", 4096, low=0, high=1_000_000,
            flag="--eevee-max-lights"),
    Setting("texel_resolution", "Reference Resolution", "Resolution of the one light per "
            "texel reference, or 0 to skip it (default: the bake's own)", None, low=0,
            high=8192, flag="--texel-resolution"),
    Setting("bounces", "Bounces", "Bounces of the ground truth and the bake's max bounces",
            1, low=1, high=8, flag="--bounces"),
)
"""The evaluation's settings. texel_resolution None: the bake's own resolution."""

_BY_NAME = {setting.name: setting for setting in BAKE + EVALUATE}


def setting(name: str) -> Setting:
    """The setting of this name (KeyError if there is none)."""
    return _BY_NAME[name]


def default(name: str):
    return _BY_NAME[name].default


def problems(values: dict, table: tuple[Setting, ...]):
    """A message for each value out of its setting's range, in the table's order; names the
    table lacks are not checked."""
    for entry in table:
        if entry.name in values:
            problem = entry.problem(values[entry.name])
            if problem is not None:
                yield problem
