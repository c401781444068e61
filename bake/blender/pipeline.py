"""The bake from start to finish: the one function behind the button, the modal operator
and the headless command.

Per sun: capture its reflective shadow map, leave out the texels of lights the artist kept
or deleted, cull the texels nothing needs, solve the lights (bake/core/solve.py), and
further bounces if asked. Then every sun's lights are emitted in one step, the bake
estimates its own error, and the report says what it did and decided.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable

import bpy
import numpy as np

from ..core import (bounce, clustering, estimate, framing, landing, ownership, prepare, reach,
                    refine, seen, seen_error, threads)
from ..core.decisions import Decision
from ..core.errors import BakeError, BakeInputError
from ..core.settings import BakeReport, BakeSettings
from ..core.solve import Level, SunLights, coarse_grid, solve_steps
from ..core.steps import staged
from ..core.sun_camera import render_origin
from . import bounce_capture, capture, edits, emit, view
from .render_scene import HeldRenderScene
from .surfaces import RenderedSurfaces

StageProgress = Callable[[str, float], None]
"""Called with a stage name ('capture', 'cluster', 'bounce', 'emit') and the fraction of the
whole bake done, 0..1. It may raise BakeCancelled to stop the bake before anything is
emitted."""

BEFORE_EMIT = 0.9
"""The share of the bake's progress the suns take; emitting and the estimate take the rest.
Of each sun's share, capture takes 0.3, the solve 0.6 and further bounces 0.1."""


@dataclass
class Reuse:
    """What a run of bakes of one level hands from bake to bake (Live: drafts while the sun
    turns, then the final bake), each a re-bake of the lights as they were before the run.

    surfaces : the ray-cast tree of the surfaces that render, built by the first bake that
        casts, while the geometry stays as it was.
    framing : what the sun's view frames (capture.level_framing), per view layer and bake
        volume (where it stands), while the geometry stays as it was.
    previous : per bounce, the sources of the lights as they were before the run's first
        bake (edits.previous_sources). A re-bake gives each texel to the recorded source
        nearest it, kept or not, so a bake after a draft would depend on the draft; with
        these, every bake of the run is the re-bake that pressing Bake would have made.
    protected : the generated lights a re-bake keeps (edits.protected_lights), as the run's
        last look found them: a bake changes none of them, so they hold until the lights
        change (forget_sources).
    render_scene : the temporary scene the sun's view renders in (HeldRenderScene).
    Whoever holds it calls forget() when the geometry, the bake volume or the view layer may
    have changed, after_undo() after an undo or redo, forget_sources() when the generated
    lights changed (an edit, a Keep, a deletion, a finished run), and close() when the run
    ends or the file is saved.
    """

    surfaces: RenderedSurfaces | None = None
    framing: dict[tuple, framing.Framing | None] = field(default_factory=dict)
    previous: dict[int, dict] = field(default_factory=dict)
    protected: list | None = None
    render_scene: HeldRenderScene = field(default_factory=HeldRenderScene)

    def surfaces_for(self, view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
                     origin_m: np.ndarray) -> RenderedSurfaces:
        """The held surfaces where they were made for this view layer around origin_m (3,)
        m; else new ones, held from now on."""
        held = self.surfaces
        if (held is None or held.view_layer_name != view_layer.name
                or not np.array_equal(held.origin_m, origin_m)):
            self.surfaces = RenderedSurfaces(view_layer, depsgraph, origin_m)
        return self.surfaces

    def previous_sources(self, scene: bpy.types.Scene, bounce_number: int = 1) -> dict:
        """edits.previous_sources as the run found them (read at its first ask)."""
        if bounce_number not in self.previous:
            self.previous[bounce_number] = edits.previous_sources(scene, bounce=bounce_number)
        return self.previous[bounce_number]

    def framing_for(self, view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
                    volume_name: str) -> framing.Framing | None:
        """capture.level_framing as it was for this view layer and volume, else anew."""
        volume = bpy.data.objects.get(volume_name) if volume_name else None
        key = (view_layer.name, volume_name,
               tuple(map(tuple, volume.matrix_world)) if volume is not None else None)
        if key not in self.framing:
            self.framing[key] = capture.level_framing(view_layer, depsgraph, volume_name)
        return self.framing[key]

    def protected_lights(self, scene: bpy.types.Scene) -> list:
        """edits.protected_lights as the run last found them (looked up again after
        forget_sources)."""
        if self.protected is None:
            self.protected = edits.protected_lights(scene)
        return self.protected

    def forget(self) -> None:
        self._forget_level()
        self.render_scene.discard()

    def after_undo(self) -> None:
        self._forget_level()
        self.render_scene.forget()

    def _forget_level(self) -> None:
        self.surfaces = None
        self.framing = {}
        self.forget_sources()

    def close(self) -> None:
        """Remove the held render scene (the next bake of the run makes it anew)."""
        self.render_scene.close()

    def forget_sources(self) -> None:
        self.previous = {}
        self.protected = None


def _previous_sources(scene: bpy.types.Scene, reuse: Reuse | None, bounce_number: int = 1):
    return (edits.previous_sources(scene, bounce=bounce_number) if reuse is None
            else reuse.previous_sources(scene, bounce_number))


def _protected_lights(scene: bpy.types.Scene, reuse: Reuse | None) -> list:
    return edits.protected_lights(scene) if reuse is None else reuse.protected_lights(scene)


@dataclass
class _Inputs:
    """What the bake reads from the scene once, before any sun."""

    scene: bpy.types.Scene
    view_layer: bpy.types.ViewLayer
    suns: list[capture.Sun]
    dark_suns: list[capture.Sun]
    level: Level
    previous: dict
    protected: list
    framing: framing.Framing
    reuse: Reuse | None = None


@dataclass
class _Baked:
    """What the suns have produced so far, for emission and the report."""

    batches: list[emit.LightBatch] = field(default_factory=list)
    decisions: list[dict] = field(default_factory=list)
    sun_figures: list[dict] = field(default_factory=list)
    estimates: list[tuple] = field(default_factory=list)
    flux_texels_w: np.ndarray = field(default_factory=lambda: np.zeros(3))
    texels: int = 0
    seconds: dict[str, float] = field(
        default_factory=lambda: {"capture": 0.0, "cluster": 0.0, "emit": 0.0})


def bake(context: bpy.types.Context, settings: BakeSettings,
         progress: StageProgress | None = None, keep_edits: bool = True,
         estimate: bool = True, reuse: Reuse | None = None) -> BakeReport:
    """Capture, cluster and emit for the context's scene and view layer.

    keep_edits : leave the lights the artist kept, edited or deleted as they are (a re-bake);
        False discards them and bakes everything anew ("Re-bake all").
    estimate : estimate the bake's own error once the lights are out; False leaves it out
        (a Live draft): the report's estimated_error is then NaN and no sun has one.
    reuse : what a run of bakes (Live) hands from bake to bake (Reuse), or None.
    Raises BakeError (a user-facing message) or BakeCancelled (raised by progress); either
    way nothing was emitted and the previous bake's lights are intact.
    """
    steps = bake_steps(context, settings, keep_edits, estimate, reuse, uninterrupted=True)
    try:
        return clustering.drain(steps, None if progress is None
                                else lambda step: progress(*step))
    finally:
        steps.close()


def bake_steps(context: bpy.types.Context, settings: BakeSettings, keep_edits: bool = True,
               estimate: bool = True, reuse: Reuse | None = None,
               uninterrupted: bool = False):
    """Generator of the bake (arguments as bake's): yields (stage, fraction of the whole
    done) between steps and returns the BakeReport. Closing it before the end cancels the
    bake: the lights are emitted in one last step, so nothing is half-emitted. NumPy's BLAS
    runs on one thread until it ends (threads.single_threaded_blas: the bake's products gain
    nothing from threads, and on busy cores they lose much).

    uninterrupted : the steps run one after another with no edit possible between them
    (bake drains them at once), so the lights kept at the start are the ones kept at
    emission, which then does not look again (a modal bake lets the artist edit meanwhile).
    """
    with threads.single_threaded_blas():
        return (yield from _bake_steps(context, settings, keep_edits, estimate, reuse,
                                       uninterrupted))


def _bake_steps(context: bpy.types.Context, settings: BakeSettings, keep_edits: bool,
                estimate: bool, reuse: Reuse | None, uninterrupted: bool):
    started = time.perf_counter()
    settings = settings.validated()
    inputs = _scene_inputs(context, settings, keep_edits, reuse)
    baked = _Baked(sun_figures=[{"sun": sun.name, "texels": 0, "lights": 0, "skipped": "dark"}
                                for sun in inputs.dark_suns],
                   decisions=[decision.as_dict() for decision in inputs.framing.decisions()])
    if settings.max_bounces > 1:
        baked.seconds["bounces"] = 0.0
    share = BEFORE_EMIT / len(inputs.suns)
    for index, sun in enumerate(inputs.suns):
        yield from _sun_steps(inputs, sun, settings, keep_edits, baked, index * share, share)
    if baked.texels == 0 and not inputs.protected:
        raise BakeInputError("nothing is lit: the sun's view holds no surface that reflects light")
    _check_finite(baked.batches)
    yield "emit", BEFORE_EMIT
    tick = time.perf_counter()
    created = emit.emit(inputs.scene, baked.batches, keep_edits=keep_edits,
                        every_sun=not settings.sun_name,
                        protected=inputs.protected if uninterrupted else None)
    inputs.view_layer.update()  # the new lights' matrix_world, for whoever reads them next
    baked.seconds["emit"] = time.perf_counter() - tick
    # Reported, not baked: the lights are out before the estimate (and a bake is never
    # cancelled once they are), so "capture to lights" does not wait for it.
    tick = time.perf_counter()
    estimated = (_estimated_error(inputs.level, baked, settings.light_model) if estimate
                 else float("nan"))
    baked.seconds["estimate"] = time.perf_counter() - tick
    camera = _camera_error(baked) if estimate else None
    baked.decisions += _ray_cast_decisions(inputs.level.rays)
    baked.seconds["total"] = time.perf_counter() - started
    return _report(inputs, baked, settings, created, estimated, camera)


def _check_finite(batches: list[emit.LightBatch]) -> None:
    """A BakeInputError where a light's flux or power (flux x intensity, as emit sets it) is
    beyond single precision, Blender's: a huge bounce intensity or sun strength would emit
    lights of infinite energy."""
    from ..core.light_models import power_and_color

    largest = float(np.finfo(np.float32).max)
    for batch in batches:
        flux_w = batch.lights.flux_w
        with np.errstate(over="ignore", invalid="ignore"):
            power_w = power_and_color(batch.light_model, flux_w)[0] * batch.intensity
            finite = np.all(np.abs(flux_w) <= largest) and np.all(power_w <= largest)
        if not finite:
            raise BakeInputError(
                f"the lights of sun '{batch.sun.name}' would be brighter than Blender can "
                f"store (over {largest:.1e} W): lower the bounce intensity "
                f"({batch.intensity:g}) or the sun's strength")


def _scene_inputs(context: bpy.types.Context, settings: BakeSettings,
                  keep_edits: bool, reuse: Reuse | None = None) -> _Inputs:
    """The suns that light something, the level's bounds and surfaces (reuse's, where it
    holds them), and what a re-bake keeps; a BakeError where nothing can be baked."""
    scene, view_layer = context.scene, context.view_layer
    depsgraph = context.evaluated_depsgraph_get()
    suns = capture.find_suns(view_layer, depsgraph, settings.sun_name)
    for sun in suns:
        sun.check()
    # A dark sun adds nothing: it is skipped, and the bake fails only if every sun is dark.
    lit = [sun for sun in suns if not sun.is_dark]
    if not lit:
        names = ", ".join(f"'{sun.name}'" for sun in suns)
        raise BakeInputError(f"nothing is lit: sun {names} has zero strength or a black colour"
                        if len(suns) == 1 else
                        f"nothing is lit: every sun ({names}) has zero strength or a black colour")
    framed = (capture.level_framing(view_layer, depsgraph, settings.volume_name)
              if reuse is None else reuse.framing_for(view_layer, depsgraph,
                                                       settings.volume_name))
    if framed is None:
        raise BakeInputError("nothing for the sun to light: the scene has no geometry that "
                             "renders")
    corners = framed.corners_m
    # At most across the whole level: EEVEE must not cut a light off early (scene_decisions
    # shortens each light's reach to where its light stops mattering).
    reach_m = float(np.linalg.norm(np.ptp(corners, axis=0))) or 1.0
    # What every ray cast of the bake hits: the surfaces that render, without the lights
    # (built by the first cast, in the cluster stage or the estimate).
    origin_m = render_origin(corners)
    surfaces = (RenderedSurfaces(view_layer, depsgraph, origin_m) if reuse is None
                else reuse.surfaces_for(view_layer, depsgraph, origin_m))
    return _Inputs(scene, view_layer, lit, [sun for sun in suns if sun.is_dark],
                   Level(surfaces, corners, reach_m, framed.boxes_m,
                         _camera_receivers(scene, surfaces, corners, reach_m)),
                   _previous_sources(scene, reuse) if keep_edits else {},
                   _protected_lights(scene, reuse) if keep_edits else [], framed, reuse)


def _camera_receivers(scene: bpy.types.Scene, surfaces: RenderedSurfaces, corners_m,
                      reach_m: float) -> seen.Seen | None:
    """Where the scene's camera looks (core/seen.py), world space; None without a camera."""
    found = view.scene_view(scene)
    if found is None:
        return None
    centre_m = np.asarray(corners_m, dtype=np.float64).mean(axis=0)
    far_m = reach_m + float(np.linalg.norm(found.frame_m.mean(axis=0) - centre_m))
    return seen.seen_receivers(surfaces, found, far_m, np.zeros(3))


def _sun_steps(inputs: _Inputs, sun: capture.Sun, settings: BakeSettings, keep_edits: bool,
               baked: _Baked, start: float, share: float):
    """Generator of one sun's bake: capture, claim, cull, solve, batch, further bounces."""
    yield "capture", start
    tick = time.perf_counter()
    ready = prepare.prepared(_capture(inputs, sun, settings), settings, inputs.framing,
                             inputs.previous.get(sun.name), inputs.level.corners_m, sun.name)
    rsm, limits, claimed = ready.rsm, ready.limits, ready.claimed
    baked.decisions += ready.decisions
    baked.seconds["capture"] += time.perf_counter() - tick
    yield "cluster", start + 0.3 * share
    tick = time.perf_counter()
    # The artist's kept lights count against the budget.
    budgeted = dataclasses.replace(
        settings, light_budget=max(1, settings.light_budget - len(inputs.protected))
        if settings.light_budget else 0)
    solved = yield from staged("cluster", solve_steps(rsm, budgeted, limits, inputs.level,
                                                       sun.color),
                                start + 0.3 * share, 0.6 * share)
    baked.decisions += solved.decisions
    # The self-estimate waits until the lights are out (bake_steps).
    baked.estimates.append((len(baked.sun_figures), solved.lights, solved.local_m, rsm,
                            solved.area, solved.estimated_error, solved.shadows))
    baked.seconds["cluster"] += time.perf_counter() - tick
    baked.batches.append(_batch(sun, rsm, solved, settings))
    baked.flux_texels_w += rsm.total_flux_w
    baked.texels += rsm.texel_count
    baked.sun_figures.append(_sun_figure(sun, rsm, solved, claimed))
    if settings.max_bounces > 1:
        yield "bounce", start + 0.9 * share
        tick = time.perf_counter()
        yield from staged("bounce", _further_bounces(inputs, sun, rsm, solved, settings,
                                                      keep_edits, baked),
                           start + 0.9 * share, 0.1 * share)
        baked.seconds["bounces"] += time.perf_counter() - tick


def _capture(inputs: _Inputs, sun: capture.Sun, settings: BakeSettings):
    framed = inputs.framing
    # Geometry outside the frame is rendered only where it can shadow what is framed.
    depth = framed.depth_corners_m if framed.volume is not None or framed.left_out else None
    try:
        return capture.capture(inputs.scene, inputs.view_layer, inputs.level.corners_m, sun,
                               settings.resolution, settings.engine, depth,
                               inputs.reuse.render_scene if inputs.reuse else None)
    except MemoryError as error:
        raise BakeError(f"not enough memory to capture {settings.resolution}² texels: "
                        "lower the resolution") from error


def _batch(sun: capture.Sun, rsm, solved: SunLights, settings: BakeSettings) -> emit.LightBatch:
    """The sun's solved lights in world space, as emit takes them."""
    lights, area = solved.lights, solved.area
    return emit.LightBatch(
        sun=bpy.data.objects[sun.key], lights=lights.shifted(rsm.origin_m),
        offset_m=rsm.texel_size_m, reach_m=solved.reach_m,
        intensity=settings.bounce_intensity * sun.bounce_intensity, shadows=solved.shadows,
        light_model=settings.light_model, diffuse_only=settings.diffuse_only,
        clearance_m=area.clearance_m if area else None,
        edge_directions=area.edges if area else None,
        area_sides_m=area.sides_m if area else None, returned_share=solved.returned_share,
        sources=ownership.cluster_sources(rsm.positions_m, rsm.normals, lights.labels,
                                          lights.positions_m + rsm.origin_m,
                                          lights.directions))


def _sun_figure(sun: capture.Sun, rsm, solved: SunLights, claimed: int) -> dict:
    return {"sun": sun.name, "texels": rsm.texel_count, "lights": solved.lights.count,
            "texels_owned_by_kept_lights": claimed, "texel_size_m": rsm.texel_size_m,
            "flux_texels_w": rsm.total_flux_w.tolist(),
            "flux_lights_w": solved.lights.flux_w.sum(axis=0).tolist(),
            "limits": dataclasses.asdict(solved.limits)}


def _further_bounces(inputs: _Inputs, sun: capture.Sun, rsm, solved: SunLights,
                     settings: BakeSettings, keep_edits: bool, baked: _Baked):
    """Generator of one sun's bounces 2..max_bounces (bake/blender/bounce_capture.py):
    yields the fraction done; their lights join the sun's batch's."""
    albedo = rsm.flux_w / np.where(sun.color > 0, sun.strength_w_m2 * sun.color
                                   * rsm.texel_size_m ** 2, np.inf)
    previous = {}
    if keep_edits:
        for number in range(2, settings.max_bounces + 1):
            found = _previous_sources(inputs.scene, inputs.reuse, number).get(sun.name)
            if found is not None:
                previous[number] = found
    # The error-driven splits of an adaptive bake steer by the RSM's landing rays, which a
    # further bounce's panoramic texels do not have: they cluster by the thesis's limits.
    mode = settings.mode if settings.mode in clustering.MODES else "thesis"
    request = bounce_capture.BounceRequest(
        sun.name, solved.lights.shifted(rsm.origin_m),
        bounce.flux_weighted_albedo(rsm.flux_w, albedo), rsm.texel_size_m, solved.limits,
        settings.resolution, mode, settings.max_bounces, settings.bounce_threshold,
        settings.shadows, previous, name_the_sun=len(inputs.suns) > 1)
    further = yield from bounce_capture.further_bounces(
        inputs.scene, inputs.view_layer, inputs.level.rays, inputs.level.corners_m, request)
    sun_batch = baked.batches[-1]
    # Further bounces' lights reach across the level (their reach is not decided).
    baked.batches.extend(dataclasses.replace(
        sun_batch, lights=item.lights, reach_m=reach.whole_level_m(inputs.level.reach_m),
        shadows=item.shadows,
        bounce=item.bounce, clearance_m=None, edge_directions=None, area_sides_m=None,
        returned_share=None,
        sources=ownership.cluster_sources(item.texels.positions_m, item.texels.normals,
                                          item.lights.labels, item.lights.positions_m,
                                          item.lights.directions))
        for item in further.bounces)
    baked.decisions.extend(further.decisions)
    baked.flux_texels_w += further.flux_texels_w
    baked.texels += further.texels
    baked.sun_figures[-1]["bounces"] = further.figures


def _estimated_error(level: Level, baked: _Baked, light_model: str) -> float:
    """The bake's estimated error (refine.estimated_error at held-out receivers), weighted
    by each sun's flux; each sun's own, and the range shown for it, go into its figures."""
    weighted, figures = 0.0, []
    for figure, lights, local_m, rsm, area, made, shadows in baked.estimates:
        if not rsm.texel_count:
            baked.sun_figures[figure].update(estimated_error=0.0, estimated_range=[0.0, 0.0])
            continue
        seen_from_camera = seen_error.camera_error(
            level.rays, level.seen, rsm, level.reach_m, lights, shadows, light_model, area,
            landing.visibility_test(level.rays, rsm.origin_m))
        if seen_from_camera is not None:
            baked.sun_figures[figure].update(camera_error=seen_from_camera.error,
                                             camera_range=list(seen_from_camera.shown),
                                             camera_error_raw=seen_from_camera.raw,
                                             camera_truth_noise=seen_from_camera.noise)
        estimated = made  # the solve's, where it weighed two clusterings (core/choice.py)
        if estimated is None:
            held_out = landing.landing_receivers(
                level.rays, rsm.positions_m, rsm.normals, rsm.flux_w, rsm.origin_m,
                estimate.HELD_OUT_RECEIVERS, estimate.HELD_OUT_SEED, level.reach_m)
            estimated = refine.estimated_error(
                lights, local_m, rsm.normals, rsm.flux_w, rsm.surface_area_m2,
                rsm.texel_size_m, light_model, held_out, area, grid=coarse_grid(rsm))
        baked.sun_figures[figure].update(
            estimated_error=estimated,
            estimated_range=list(estimate.shown_range(estimated, light_model)))
        weighted += estimated * float(rsm.total_flux_w.sum())
        figures.append((estimated, float(rsm.total_flux_w.sum())))
    total = float(baked.flux_texels_w.sum())
    if len(figures) == 1 and figures[0][1] == total:  # its own figure, not rounded via flux
        return figures[0][0]
    return weighted / max(total, 1e-300)


def _camera_error(baked: _Baked) -> seen_error.CameraError | None:
    """The suns' errors where the camera looks (their figures' camera_error_raw and
    camera_truth_noise, weighted by each sun's flux); None where no sun has one."""
    found = [(baked.sun_figures[figure], float(rsm.total_flux_w.sum()))
             for figure, _, _, rsm, *_ in baked.estimates if rsm.texel_count]
    found = [(figures, flux) for figures, flux in found if "camera_error_raw" in figures]
    total = sum(flux for _, flux in found)
    if not found or total <= 0.0:
        return None
    raw = sum(figures["camera_error_raw"] * flux for figures, flux in found) / total
    noise = sum(figures["camera_truth_noise"] * flux for figures, flux in found) / total
    return seen_error.CameraError(seen_error.without_noise(raw, noise), raw, noise)


def _ray_cast_decisions(surfaces: RenderedSurfaces) -> list[dict]:
    """A decision where the rays fell back to scene.ray_cast (surfaces.py)."""
    if surfaces.tree is not False:
        return []
    return [Decision(
        "ray casts", "scene.ray_cast",
        f"more than {surfaces.max_triangles:,} triangles render, or too many for memory, "
        "to hold in one tree: the rays are slower and miss what the viewport hides",
        {"max_triangles": surfaces.max_triangles}).as_dict()]


def _report(inputs: _Inputs, baked: _Baked, settings: BakeSettings, created: list,
            estimated_error: float, camera: seen_error.CameraError | None) -> BakeReport:
    report = BakeReport(
        lights=len(created), texels=baked.texels, flux_texels_w=baked.flux_texels_w.tolist(),
        flux_lights_w=emit.baked_flux_w(inputs.scene, created).tolist(),
        seconds=baked.seconds, settings=settings.as_dict(), suns=baked.sun_figures,
        blender_version=bpy.app.version_string, kept_lights=len(inputs.protected),
        decisions=baked.decisions, estimated_error=estimated_error,
        estimated_range=list(estimate.shown_range(estimated_error, settings.light_model)))
    if camera is not None:
        report.camera_error, report.camera_range = camera.error, list(camera.shown)
        report.camera = inputs.level.seen.view
    if settings.mode == "adaptive":
        report.decisions.append(refine.budget_decision(report).as_dict())
    return report
