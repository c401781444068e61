"""The bake from start to finish: the one function behind the button, the modal operator
and the headless command."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import bpy
import numpy as np

from . import capture, clustering, emit
from .errors import BakeError
from .matching import MatchLimits, limits_for_level
from .rsm import ReflectiveShadowMap, texture_smoothed_flux

TEXTURE_SMOOTHING_FRACTION = 0.25
TEXTURE_COLOR_RANGE = 5.0
"""The colour test sees each texel's flux averaged with its neighbours within
TEXTURE_SMOOTHING_FRACTION of the distance limit whose colour direction differs by less than
TEXTURE_COLOR_RANGE colour limits (rsm.texture_smoothed_flux): continuous texture variation
does not split lights by colour, distinct colours still do. The lights' flux is the texels'
own, unsmoothed."""

StageProgress = Callable[[str, float], None]
"""Called with a stage name ('capture', 'cluster', 'emit') and the fraction of the whole bake
done, 0..1. It may raise BakeCancelled to stop the bake before anything is emitted."""


@dataclass(frozen=True)
class BakeSettings:
    """What a bake does. sun_name '' bakes every sun that renders."""

    sun_name: str = ""
    engine: str = "CYCLES"
    resolution: int = 256
    mode: str = "thesis"
    limits: MatchLimits = field(default_factory=MatchLimits)

    def validated(self) -> "BakeSettings":
        if self.engine not in capture.ENGINES:
            raise BakeError(f"unknown engine {self.engine!r}: use CYCLES or EEVEE")
        if self.mode not in clustering.MODES:
            raise BakeError(f"unknown mode {self.mode!r}: use thesis or texel")
        # Blender renders no fewer than 4 pixels a side.
        if not 4 <= self.resolution <= 8192:
            raise BakeError(f"resolution {self.resolution} is out of range 4..8192")
        return self

    def as_dict(self) -> dict:
        return asdict(self)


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

    @property
    def flux_relative_error(self) -> float:
        """Largest per-channel |lights - texels| / texels (0 where a channel has no flux)."""
        texels, lights = np.array(self.flux_texels_w), np.array(self.flux_lights_w)
        return float(np.max(np.abs(lights - texels) / np.where(texels > 0, texels, 1.0)))

    def summary(self) -> str:
        return (f"Baked {self.lights} lights from {self.texels} texels "
                f"in {self.seconds['total']:.2f} s")

    def as_dict(self) -> dict:
        return asdict(self)


def _report_progress(progress: StageProgress | None, stage: str, fraction: float) -> None:
    if progress is not None:
        progress(stage, fraction)


def cluster_rsm(rsm: ReflectiveShadowMap, settings: BakeSettings,
                progress: clustering.ProgressCallback | None = None
                ) -> tuple[clustering.AggregateLights, MatchLimits]:
    """Lights of one RSM in world space, and the matching limits used (limits_for_level).

    Clusters relative to the RSM's own render origin: the positions are then exactly those
    the renderer produced, so a level far from the origin clusters as it would at the origin.
    """
    limits = limits_for_level(settings.limits, rsm.texel_size_m, rsm.level_size_m)
    local_m = rsm.positions_m - rsm.origin_m
    try:
        match_flux = rsm.flux_w
        if settings.mode == "thesis" and rsm.pixel_index is not None:
            radius = int(min(round(TEXTURE_SMOOTHING_FRACTION * limits.distance_m
                                   / rsm.texel_size_m), rsm.resolution))
            match_flux = texture_smoothed_flux(rsm.flux_w, rsm.normals, rsm.pixel_index,
                                               rsm.image_shape, radius,
                                               TEXTURE_COLOR_RANGE * limits.color)
        labels = clustering.cluster(local_m, rsm.normals, match_flux, rsm.surface_area_m2,
                                    settings.mode, limits, progress).labels
    except ValueError as error:
        raise BakeError(f"cannot cluster the texels of sun '{rsm.sun_name}': {error}") from error
    except MemoryError as error:
        raise BakeError(f"not enough memory to cluster {rsm.texel_count} texels: "
                        "lower the resolution") from error
    # The lights carry the texels' own flux: smoothing only steered the colour test.
    lights = clustering.aggregate(labels, local_m, rsm.normals, rsm.flux_w, rsm.surface_area_m2)
    return (clustering.AggregateLights(
        positions_m=lights.positions_m + rsm.origin_m, directions=lights.directions,
        flux_w=lights.flux_w, texel_count=lights.texel_count, area_m2=lights.area_m2,
        labels=lights.labels), limits)


def bake(context: bpy.types.Context, settings: BakeSettings,
         progress: StageProgress | None = None) -> BakeReport:
    """Capture, cluster and emit for the context's scene and view layer.

    Raises BakeError (a user-facing message) or BakeCancelled; either way nothing was emitted
    and the previous bake's lights are intact.
    """
    started = time.perf_counter()
    settings = settings.validated()
    scene, view_layer = context.scene, context.view_layer
    depsgraph = context.evaluated_depsgraph_get()
    suns = capture.find_suns(view_layer, depsgraph, settings.sun_name)
    for sun in suns:
        sun.check()
    # A dark sun adds nothing: it is skipped, and the bake fails only if every sun is dark.
    lit_suns = [sun for sun in suns if not sun.is_dark]
    if not lit_suns:
        names = ", ".join(f"'{sun.name}'" for sun in suns)
        raise BakeError(f"nothing is lit: sun {names} has zero strength or a black colour"
                        if len(suns) == 1 else
                        f"nothing is lit: every sun ({names}) has zero strength or a black colour")
    corners = capture.lit_geometry_corners(view_layer, depsgraph)
    if len(corners) == 0:
        raise BakeError("nothing for the sun to light: the scene has no geometry that renders")
    # Every generated light reaches across the whole level: EEVEE must not cut it off early.
    reach_m = float(np.linalg.norm(np.ptp(corners, axis=0))) or 1.0

    seconds = {"capture": 0.0, "cluster": 0.0, "emit": 0.0}
    batches = []
    sun_figures = [{"sun": sun.name, "texels": 0, "lights": 0, "skipped": "dark"}
                   for sun in suns if sun.is_dark]
    flux_texels = np.zeros(3)
    texels = 0
    for index, sun in enumerate(lit_suns):
        base = index / len(lit_suns)
        _report_progress(progress, "capture", 0.8 * base)
        tick = time.perf_counter()
        try:
            rsm = capture.capture(scene, view_layer, corners, sun, settings.resolution,
                                  settings.engine)
        except MemoryError as error:
            raise BakeError(f"not enough memory to capture {settings.resolution}² texels: "
                            "lower the resolution") from error
        seconds["capture"] += time.perf_counter() - tick
        _report_progress(progress, "cluster", 0.8 * (base + 0.4 / len(lit_suns)))
        tick = time.perf_counter()

        def cluster_progress(fraction, base=base):
            _report_progress(progress, "cluster",
                             0.8 * (base + (0.4 + 0.6 * fraction) / len(lit_suns)))

        lights, limits = cluster_rsm(rsm, settings, cluster_progress)
        seconds["cluster"] += time.perf_counter() - tick
        batches.append(emit.LightBatch(sun=bpy.data.objects[sun.key], lights=lights,
                                       offset_m=rsm.texel_size_m, reach_m=reach_m))
        flux_texels += rsm.total_flux_w
        texels += rsm.texel_count
        sun_figures.append({"sun": sun.name, "texels": rsm.texel_count, "lights": lights.count,
                            "texel_size_m": rsm.texel_size_m,
                            "flux_texels_w": rsm.total_flux_w.tolist(),
                            "flux_lights_w": lights.flux_w.sum(axis=0).tolist(),
                            "limits": asdict(limits)})
    if texels == 0:
        raise BakeError("nothing is lit: the sun's view holds no surface that reflects light")

    _report_progress(progress, "emit", 0.9)
    tick = time.perf_counter()
    created = emit.emit(scene, batches)
    seconds["emit"] = time.perf_counter() - tick
    seconds["total"] = time.perf_counter() - started
    return BakeReport(
        lights=len(created), texels=texels, flux_texels_w=flux_texels.tolist(),
        flux_lights_w=emit.emitted_flux_w(created).tolist(), seconds=seconds,
        settings=settings.as_dict(), suns=sun_figures, blender_version=bpy.app.version_string)
