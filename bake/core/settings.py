"""What a bake is asked to do (BakeSettings) and what it did (BakeReport). No bpy here: the
panel's properties, the command line and the tests all build the same settings."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from . import estimate, scene_decisions, setting_table
from .decisions import Decision
from .errors import BakeInputError
from .matching import MatchLimits

ENGINES = setting_table.setting("engine").values
"""The renderers that capture the sun's view (bake/blender/capture.py)."""
SHADOW_MODES = setting_table.setting("shadows").values
DRAFT_MODE = "draft"
"""Live's drafts only (bake/blender/live.py: grid_clustering's cubes); no panel or command
offers it."""
MODES = setting_table.MODE.values + (DRAFT_MODE,)
"""adaptive: error-driven splitting to a light budget (refine.py); thesis and texel
(clustering.py); draft."""


def _default(name: str):
    return setting_table.default(name)


@dataclass(frozen=True)
class BakeSettings:
    """What a bake does; every default is the table's (setting_table.BAKE), the same the
    panel's button and the command bake with. sun_name '' bakes every sun that renders."""

    sun_name: str = _default("sun_name")
    engine: str = _default("engine")
    resolution: int = _default("resolution")
    mode: str = _default("mode")
    limits: MatchLimits = field(default_factory=MatchLimits)
    bounce_intensity: float = _default("bounce_intensity")
    light_budget: int = _default("light_budget")
    shadows: str = _default("shadows")
    max_bounces: int = _default("max_bounces")
    """Bounces of sun light the bake may simulate; 1 is the sun's first bounce only. Each
    further bounce is simulated only when its estimated light on the receivers exceeds
    bounce_threshold of the first bounce's (bake/blender/bounce_capture.py)."""
    bounce_threshold: float = _default("bounce_threshold")
    drop_outside: bool = _default("drop_outside")
    """Drop sun-lit texels that can light nothing inside the level (scene_decisions)."""
    light_model: str = _default("light_model")
    diffuse_only: bool = _default("diffuse_only")
    """Keep the generated lights out of glossy reflections and volumes (bake/blender/emit.py
    _reach): diffuse bounce light makes no sharp highlight on a glossy floor."""
    error_target: float = _default("error_target")
    """adaptive mode: stop splitting once the estimated error is at most this fraction
    (0: spend the whole light budget)."""
    volume_name: str = _default("volume_name")
    """The object whose bounds frame the sun's view (a bake volume: framing.py); '' frames
    the bulk of the level and leaves out strays far from it."""
    fixed_effects: frozenset[str] = frozenset()
    """Effects done the thesis's fixed way instead of decided for the level
    (scene_decisions.FIXED_EFFECTS): Live's drafts, the benchmarks' ablations and tests; no
    panel or command offers them."""

    def validated(self) -> "BakeSettings":
        """These settings, or a BakeInputError saying which one is out of range."""
        problem = next(_problems(self), None)
        if problem is not None:
            raise BakeInputError(problem)
        return self

    def is_fixed(self, effect: str) -> bool:
        """Whether this bake does the effect the thesis's fixed way (fixed_effects)."""
        return effect in self.fixed_effects

    def as_dict(self) -> dict:
        figures = asdict(self)
        figures["fixed_effects"] = sorted(self.fixed_effects)
        return figures


def _problems(settings: BakeSettings):
    """A message for each setting out of its range, in the order the panel shows them."""
    values = asdict(settings) | asdict(settings.limits)
    if settings.mode == DRAFT_MODE:
        values.pop("mode")
    yield from setting_table.problems(values, setting_table.BAKE)
    unknown = set(settings.fixed_effects) - set(scene_decisions.FIXED_EFFECTS)
    if unknown:
        yield (f"unknown fixed effect {', '.join(sorted(unknown))}: use "
               f"{', '.join(scene_decisions.FIXED_EFFECTS)}")


@dataclass
class BakeReport:
    """Figures of one finished bake. Flux in W per RGB channel, times in seconds."""

    lights: int
    texels: int
    flux_texels_w: list[float]
    flux_lights_w: list[float]
    seconds: dict[str, float]
    settings: dict
    suns: list[dict]
    blender_version: str
    kept_lights: int = 0
    decisions: list[dict] = field(default_factory=list)
    """What the bake decided to simulate and why: Decision.as_dict() each."""
    estimated_error: float = 0.0
    """Estimated relative L1 against one Lambertian light per texel where the bounce light
    lands (refine.estimated_error, no rendering, no shadows), flux-weighted over the suns."""
    estimated_range: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """[low, high]: the error the bake shows, estimate.shown_range of estimated_error: what
    renders measured against that estimate."""
    camera_error: float | None = None
    """The relative error where the scene's camera looks, with shadows on both sides
    (seen_error.camera_error), flux-weighted over the suns; None without a camera."""
    camera: str = ""
    """The camera whose view camera_error judges ('' without one)."""
    camera_range: list[float] | None = None
    """[low, high], the range shown for camera_error (seen_error.shown_range); low 0 where
    the figure only says the error is under high."""

    @property
    def flux_relative_error(self) -> float:
        """Largest per-channel |lights - texels| / texels (0 where a channel has no flux)."""
        texels, lights = np.array(self.flux_texels_w), np.array(self.flux_lights_w)
        return float(np.max(np.abs(lights - texels) / np.where(texels > 0, texels, 1.0)))

    def summary(self) -> str:
        kept = f", kept {self.kept_lights} edited" if self.kept_lights else ""
        head = (f"Baked {self.lights} lights from {self.texels} texels "
                f"in {self.seconds['total']:.2f} s{kept}; ")
        if self.camera_error is not None and self.camera_range is not None:
            low, high = self.camera_range
            said = (f"under {100.0 * high:.0f}%" if low <= 0.0
                    else f"about {100.0 * self.camera_error:.0f}% "
                         f"({estimate.range_text(low, high)})")
            return f"{head}error from camera '{self.camera}' {said}"
        return (f"{head}estimated error {estimate.range_text(*self.estimated_range)} "
                f"(against one light per texel {100.0 * self.estimated_error:.1f}%)")

    def decision_lines(self) -> list[str]:
        return [Decision(**decision).line() for decision in self.decisions]

    def as_dict(self) -> dict:
        return asdict(self)
