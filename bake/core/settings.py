"""What a bake is asked to do (BakeSettings) and what it did (BakeReport). No bpy here: the
panel's properties, the command line and the tests all build the same settings."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from . import bounce, clustering, estimate, light_models
from .decisions import Decision
from .errors import BakeInputError
from .matching import MatchLimits

ENGINES = ("CYCLES", "EEVEE")
"""The renderers that capture the sun's view (bake/blender/capture.py)."""
SHADOW_MODES = ("ON", "OFF", "AUTO")
MODES = clustering.MODES + ("adaptive",)
"""thesis and texel (clustering.py), adaptive: error-driven splitting to a light budget
(refine.py)."""


@dataclass(frozen=True)
class BakeSettings:
    """What a bake does. sun_name '' bakes every sun that renders.

    The defaults here are the thesis method's, the reference the core's tests and the
    benchmarks are written against. What the panel and the command line bake by default is
    the scene's settings' (properties/: adaptive spots)."""

    sun_name: str = ""
    engine: str = "CYCLES"
    resolution: int = 256
    mode: str = "thesis"
    limits: MatchLimits = field(default_factory=MatchLimits)
    bounce_intensity: float = 1.0
    light_budget: int = 0
    shadows: str = "AUTO"
    max_bounces: int = 1
    """Bounces of sun light the bake may simulate; 1 is the sun's first bounce only. Each
    further bounce is simulated only when its estimated light on the receivers exceeds
    bounce_threshold of the first bounce's (bake/blender/bounce_capture.py)."""
    bounce_threshold: float = bounce.DEFAULT_THRESHOLD
    drop_outside: bool = False
    """Drop sun-lit texels that can light nothing inside the level (scene_decisions)."""
    light_model: str = "SPOT"
    diffuse_only: bool = True
    """Keep the generated lights out of glossy reflections and volumes (bake/blender/emit.py
    _reach): diffuse bounce light makes no sharp highlight on a glossy floor."""
    error_target: float = 0.0
    """adaptive mode: stop splitting once the estimated error is at most this fraction
    (0: spend the whole light budget)."""
    volume_name: str = ""
    """The object whose bounds frame the sun's view (a bake volume: framing.py); '' frames
    the bulk of the level and leaves out strays far from it."""

    def validated(self) -> "BakeSettings":
        """These settings, or a BakeInputError saying which one is out of range."""
        problem = next(_problems(self), None)
        if problem is not None:
            raise BakeInputError(problem)
        return self

    def as_dict(self) -> dict:
        return asdict(self)


def _problems(settings: BakeSettings):
    """A message for each setting out of its range, in the order the panel shows them."""
    s = settings
    if s.engine not in ENGINES:
        yield f"unknown engine {s.engine!r}: use CYCLES or EEVEE"
    if s.mode not in MODES:
        yield f"unknown mode {s.mode!r}: use thesis, texel or adaptive"
    if s.light_model not in light_models.LIGHT_MODELS:
        yield (f"unknown light model {s.light_model!r}: use "
               f"{', '.join(light_models.LIGHT_MODELS)}")
    if not (np.isfinite(s.error_target) and 0.0 <= s.error_target < 1.0):
        yield f"error target {s.error_target} must be a fraction in 0..1"
    yield from _limit_problems(s.limits)
    # Blender renders no fewer than 4 pixels a side.
    if not 4 <= s.resolution <= 8192:
        yield f"resolution {s.resolution} is out of range 4..8192"
    if not (np.isfinite(s.bounce_intensity) and s.bounce_intensity >= 0.0):
        yield f"bounce intensity {s.bounce_intensity} must be 0 or more"
    if s.light_budget < 0:
        yield f"light budget {s.light_budget} must be 0 (none) or more"
    if s.shadows not in SHADOW_MODES:
        yield f"unknown shadow mode {s.shadows!r}: use ON, OFF or AUTO"
    if not 1 <= s.max_bounces <= bounce.MAX_BOUNCES:
        yield f"max bounces {s.max_bounces} is out of range 1..{bounce.MAX_BOUNCES}"
    if not (np.isfinite(s.bounce_threshold) and 0.0 <= s.bounce_threshold <= 1.0):
        yield f"bounce threshold {s.bounce_threshold} must be 0..1"


_LIMIT_RANGES = (("distance_m", "distance", np.inf), ("direction", "direction", 2.0),
                 ("color", "colour", 2.0), ("depth_m", "plane depth", np.inf))
"""Each matching limit's field, name and largest meaningful value: direction is 1 - n.n'
and colour |c - c'| of unit vectors, neither more than 2; the metre limits any finite
length. Every limit is more than 0."""


def _limit_problems(limits: MatchLimits):
    for field_name, name, high in _LIMIT_RANGES:
        value = getattr(limits, field_name)
        if not (np.isfinite(value) and 0.0 < value <= high):
            yield (f"{name} limit {value:g} is out of range: it must be more than 0"
                   + (f" and at most {high:g}" if np.isfinite(high) else " and finite"))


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

    @property
    def flux_relative_error(self) -> float:
        """Largest per-channel |lights - texels| / texels (0 where a channel has no flux)."""
        texels, lights = np.array(self.flux_texels_w), np.array(self.flux_lights_w)
        return float(np.max(np.abs(lights - texels) / np.where(texels > 0, texels, 1.0)))

    def summary(self) -> str:
        kept = f", kept {self.kept_lights} edited" if self.kept_lights else ""
        return (f"Baked {self.lights} lights from {self.texels} texels "
                f"in {self.seconds['total']:.2f} s{kept}; estimated error "
                f"{estimate.range_text(*self.estimated_range)} (against one light per texel "
                f"{100.0 * self.estimated_error:.1f}%)")

    def decision_lines(self) -> list[str]:
        return [Decision(**decision).line() for decision in self.decisions]

    def as_dict(self) -> dict:
        return asdict(self)
