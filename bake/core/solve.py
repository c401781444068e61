"""One sun's lights from its reflective shadow map: cluster, decide each light's reach, shape
area lights, add return lights, decide shadows. NumPy only: the rays it needs are cast
through a rays.RayCaster, which Blender's side answers (bake/blender/surfaces.py).

Everything here works relative to the RSM's own render origin: the positions are then
exactly those the renderer produced, so a level far from the origin clusters as it would at
the origin.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from . import (area_lights, clustering, covered, estimate, landing, light_models, reach, refine,
               returning, scene_decisions, shadows, steps, unblind)
from . import choice
from .clustering import AggregateLights
from .errors import BakeError
from .matching import MatchLimits
from .rays import RayCaster
from .rsm import ReflectiveShadowMap, texture_smoothed_flux
from .seen import Seen
from .settings import BakeSettings

TEXTURE_SMOOTHING_FRACTION = 0.25
TEXTURE_COLOR_RANGE = 5.0
"""The colour test sees each texel's flux averaged with its neighbours within
TEXTURE_SMOOTHING_FRACTION of the distance limit whose colour direction differs by less than
TEXTURE_COLOR_RANGE colour limits (rsm.texture_smoothed_flux): continuous texture variation
does not split lights by colour, distinct colours still do. The lights' flux is the texels'
own, unsmoothed."""


THESIS_SHARE = 0.15
"""The share of an adaptive solve's progress that clustering the thesis's way to weigh it
takes (choice.py): it is a fraction of the adaptive run's time."""


@dataclass(frozen=True)
class Level:
    """What one sun's solve needs of the level besides its RSM.

    rays : the surfaces that render, for the ray casts (world space).
    corners_m : (c, 3) m world space, the bounding-box corners of every rendering object.
    reach_m : the level's diagonal (m), the farthest any light needs to reach.
    boxes_m : (o, 2, 3) m world space, each rendering object's lowest and highest corner:
        what the shadow rays aim at (shadows.occluded_lights).
    seen : where the scene's camera looks (seen.seen_receivers, world space), or None.
    """

    rays: RayCaster
    corners_m: np.ndarray
    reach_m: float
    boxes_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2, 3)))
    seen: Seen | None = None


@dataclass(frozen=True)
class AreaShape:
    """Where each area light's rectangle sits: clearance_m (k,) m off its surface, edges
    (k, 3) unit vectors along its first side, sides_m (k, 2) m."""

    clearance_m: np.ndarray
    edges: np.ndarray
    sides_m: np.ndarray


@dataclass
class SunLights:
    """One sun's solved lights, positions relative to the RSM's origin_m.

    reach_m : each light's reach (EEVEE's custom distance), (k,) m, or one for all
        (reach.whole_level_m).
    shadows : (k,) bool, the lights that cast shadows.
    area : the rectangles of AREA lights; None for spots.
    returned_share : (k,) share of each light's flux given to its return light; None: none.
    decisions : Decision.as_dict() of what this sun's bake decided, in order.
    estimated_error : the held-out estimate of these lights' error (a fraction) where the
        solve made it to choose between clusterings (choice.py); None otherwise.
    """

    lights: AggregateLights
    limits: MatchLimits
    local_m: np.ndarray
    reach_m: float | np.ndarray
    shadows: np.ndarray
    decisions: list[dict]
    area: AreaShape | None = None
    returned_share: np.ndarray | None = None
    estimated_error: float | None = None


def solve_steps(rsm: ReflectiveShadowMap, settings: BakeSettings, limits: MatchLimits,
                level: Level, sun_color=(1.0, 1.0, 1.0)):
    """Generator: yields the fraction of each clustering pass done (an adaptive bake with
    return lights may cluster twice, and clusters the thesis's way once more to weigh it),
    returns SunLights.
    settings.light_budget : this sun's budget, what the artist's kept lights leave of it.
    limits : the matching limits for this RSM (matching.limits_for_level)."""
    adaptive = settings.mode == "adaptive"
    steering = (landing.landing_receivers(
        level.rays, rsm.positions_m, rsm.normals, rsm.flux_w, rsm.origin_m,
        estimate.RECEIVERS, estimate.LANDING_SEED, level.reach_m)
        if adaptive and rsm.texel_count else None)
    weighs = adaptive and not settings.is_fixed("choice")
    own = THESIS_SHARE if weighs else 0.0
    solved = yield from steps.scaled(
        _solved_steps(rsm, settings, limits, level, sun_color, steering), 0.0, 1.0 - own)
    if weighs and solved.lights.count:
        thesis = yield from steps.scaled(_solved_steps(
            rsm, dataclasses.replace(settings, mode="thesis"), limits, level, sun_color,
            steering), 1.0 - own, own)
        solved = _better(rsm, settings, level, solved, thesis)
    # Shadows for the lights that ship only: the choice's estimate does not model them.
    solved.shadows = _shadow_flags(solved, rsm, settings, level, steering)
    solved.decisions.append(shadows.shadow_decision(solved.shadows, settings.shadows,
                                                    rsm.sun_name).as_dict())
    return solved


def _solved_steps(rsm, settings: BakeSettings, limits, level: Level, sun_color, steering):
    """Generator of one clustering mode's SunLights, before their shadows are decided."""
    history: list[refine.Splits] = []
    solved = yield from _shaped_steps(rsm, settings, limits, level, sun_color,
                                      steering if settings.mode == "adaptive" else None,
                                      history)
    if (settings.mode == "adaptive" and not settings.is_fixed("return")
            and solved.lights.count):
        solved = yield from _with_return_lights(rsm, settings, limits, level, sun_color,
                                                steering, history, solved)
    return solved


def _better(rsm, settings: BakeSettings, level: Level, adaptive: SunLights,
            thesis: SunLights) -> SunLights:
    """Of the adaptive and the thesis clustering of one capture, the thesis where its
    estimated error (refine.estimated_error at the held-out receivers) is below
    choice.MARGIN times the adaptive lights', else the adaptive lights. Its estimate and the
    choice go into it (choice.py)."""
    held_out = landing.landing_receivers(
        level.rays, rsm.positions_m, rsm.normals, rsm.flux_w, rsm.origin_m,
        estimate.HELD_OUT_RECEIVERS, estimate.HELD_OUT_SEED, level.reach_m)
    local_m = rsm.positions_m - rsm.origin_m
    errors = tuple(refine.estimated_error(
        candidate.lights, local_m, rsm.normals, rsm.flux_w, rsm.surface_area_m2,
        rsm.texel_size_m, settings.light_model, held_out, candidate.area,
        candidate.returned_share, coarse_grid(rsm)) for candidate in (adaptive, thesis))
    chosen = thesis if errors[1] < choice.MARGIN * errors[0] else adaptive
    chosen.estimated_error = errors[1] if chosen is thesis else errors[0]
    chosen.decisions.append(choice.choice_decision(
        chosen is thesis, errors, adaptive.lights.count, thesis.lights.count,
        rsm.sun_name).as_dict())
    return chosen


def _shadow_flags(solved: SunLights, rsm, settings: BakeSettings, level: Level,
                  steering=None) -> np.ndarray:
    """(k,) bool, which of the solved lights cast shadows (shadows.shadow_flags), judged
    also at the receivers where the bounce lands (steering, or cast anew) and where the
    camera looks (level.seen)."""
    lights = solved.lights
    emitted_m = light_models.emitted_m(
        settings.light_model, lights.positions_m, lights.directions, lights.area_m2,
        rsm.texel_size_m, solved.area.clearance_m if solved.area else None) + rsm.origin_m
    receivers = None
    if settings.shadows == "AUTO" and lights.count:
        receivers = _shadow_receivers(rsm, level, steering)
    # Across the level, not each light's decided reach: that cut-off is EEVEE's, and Cycles
    # lights as far as the light goes.
    rectangles = (solved.area.edges, solved.area.sides_m) if solved.area else None
    return shadows.shadow_flags(settings.shadows, level.rays, emitted_m, lights.directions,
                                level.reach_m, level.boxes_m, receivers, rectangles)


def _shadow_receivers(rsm, level: Level, steering) -> list:
    """Groups of (positions (m, 3) m world space, normals (m, 3)): where the bounce light
    lands, and where the camera looks, the points Automatic shadows judge each light's light
    at, each group apart."""
    if steering is None:
        steering = landing.landing_receivers(
            level.rays, rsm.positions_m, rsm.normals, rsm.flux_w, rsm.origin_m,
            estimate.RECEIVERS, estimate.LANDING_SEED, level.reach_m)
    groups = [(steering.positions_m + rsm.origin_m, steering.normals)]
    if level.seen is not None:
        groups.append((level.seen.positions_m, level.seen.normals))
    return groups


def clustered_steps(rsm: ReflectiveShadowMap, settings: BakeSettings, limits: MatchLimits,
                    sun_color=(1.0, 1.0, 1.0), decisions: list | None = None,
                    receivers=None, history: list | None = None,
                    earlier: refine.Splits | None = None):
    """Generator: yields the fraction done, returns the lights of the texels, relative to
    rsm.origin_m, before their reach and shape are decided.
    The colour-test decision (scene_decisions) is appended to `decisions` if given.
    receivers : where the bounce light lands (landing.landing_receivers, relative to
    rsm.origin_m): they steer the adaptive mode; None steers it with the texels.
    history : a list the adaptive mode appends its refine.Splits to; earlier : an adaptive
    run's Splits on the same texels and receivers at a larger budget, whose labels at this
    budget are taken where they tell (the same labels; no estimates to make again).
    """
    local_m = rsm.positions_m - rsm.origin_m
    try:
        if settings.mode == "adaptive":
            labels, splits = yield from _adaptive_label_steps(rsm, local_m, settings,
                                                              receivers, history, earlier)
        else:
            match_flux = _colour_match_flux(rsm, settings, limits, sun_color, decisions)
            # The lights carry the texels' own flux: smoothing only steers the colour test.
            lights = yield from clustering.cluster_steps(
                local_m, rsm.normals, rsm.flux_w, rsm.surface_area_m2, settings.mode, limits,
                colour_flux_w=match_flux)
    except ValueError as error:
        raise BakeError(f"cannot cluster the texels of sun '{rsm.sun_name}': {error}") from error
    except MemoryError as error:
        raise BakeError(f"not enough memory to cluster {rsm.texel_count} texels: "
                        "lower the resolution") from error
    if settings.mode == "adaptive":
        lights = _anchored(labels, rsm, local_m)
        if settings.is_fixed("blind"):
            return lights
        return (yield from _unblinded_steps(rsm, local_m, settings, receivers, lights, splits,
                                            decisions))
    if settings.mode == "draft":  # a cube's mean can lie inside a wall (grid_clustering)
        lights = refine.anchored(lights, local_m, rsm.normals, rsm.texel_size_m)
    if settings.light_budget:
        lights = clustering.merge_to_budget(lights, local_m, rsm.normals, rsm.flux_w,
                                            rsm.surface_area_m2, max(1, settings.light_budget))
    return lights


def coarse_grid(rsm: ReflectiveShadowMap) -> np.ndarray | None:
    """The texels of rsm that a capture at refine.BUDGET_RESOLUTION would have
    (refine.grid_sample): what the adaptive splits and the estimates take at finer sizes."""
    return refine.grid_sample(rsm.pixel_index, rsm.image_shape, rsm.coarse_step)


def _adaptive_label_steps(rsm, local_m, settings, receivers, history, earlier,
                          budget: int | None = None):
    """Generator of the adaptive mode's (labels (n,), the refine.Splits that tell labels of
    smaller budgets or None): an earlier run's where they tell."""
    budget = (budget or settings.light_budget
              or refine.default_budget(rsm.texel_count, rsm.resolution))
    labels = earlier.labels_within(budget) if earlier is not None else None
    if labels is not None:
        return labels, earlier
    made: list = []
    labels, _ = yield from refine.adaptive_label_steps(
        local_m, rsm.normals, rsm.flux_w, rsm.surface_area_m2, rsm.texel_size_m,
        budget, settings.error_target, settings.light_model, receivers, made,
        report_error=False, grid=coarse_grid(rsm))
    if history is not None:
        history.extend(made)
    return labels, made[0] if made else None


def _unblinded_steps(rsm, local_m, settings, receivers, lights, splits, decisions):
    """Generator: the adaptive lights with a second light for the unseen texels of each
    blind cluster (unblind.py), within the budget; its decision appended to decisions."""
    if receivers is None or receivers.visible is None or lights.count < 2:
        return lights
    key = estimate.position_hash(local_m)
    args = (local_m, rsm.normals, rsm.surface_area_m2, key, rsm.texel_size_m)
    found = unblind.blind(receivers.visible, lights, *args)
    budget = settings.light_budget or refine.default_budget(rsm.texel_count,
                                                            rsm.resolution)
    wanted = min(int(found.sum()), int(unblind.MAX_SHARE * budget))
    split = 0
    if wanted:
        labels, _ = yield from steps.scaled(_adaptive_label_steps(
            rsm, local_m, settings, receivers, None, splits, budget=max(1, budget - wanted)),
            1.0, 0.0)  # a pass of its own only where the first run's splits cannot tell
        fewer = _anchored(labels, rsm, local_m)
        still = unblind.blind(receivers.visible, fewer, *args)
        area = np.bincount(fewer.labels, weights=rsm.surface_area_m2, minlength=fewer.count)
        chosen = np.flatnonzero(still)[np.argsort(-area[still], kind="stable")][:wanted]
        labels, split = unblind.split_unseen(receivers.visible, fewer, chosen, local_m,
                                             rsm.normals, rsm.texel_size_m)
        lights = _anchored(refine.renumbered(labels, key), rsm, local_m)
    if decisions is not None:
        decisions.append(unblind.decision(split, int(found.sum()), lights.count,
                                          rsm.sun_name).as_dict())
    return lights


def _anchored(labels, rsm, local_m) -> AggregateLights:
    """The lights of labels (n,), each on its cluster's texel nearest the cluster's mean."""
    lights = clustering.aggregate(labels, local_m, rsm.normals, rsm.flux_w,
                                  rsm.surface_area_m2)
    return refine.anchored(lights, local_m, rsm.normals, rsm.texel_size_m)


def _colour_match_flux(rsm, settings, limits, sun_color, decisions):
    """The flux (n, 3) W the colour test compares; its decision appended to decisions."""
    if settings.mode != "thesis":
        return rsm.flux_w
    if settings.is_fixed("colour"):
        match_flux, colour = rsm.flux_w, scene_decisions.fixed_colour_decision(
            limits, rsm.sun_name)
    else:
        def smoothed():
            if rsm.pixel_index is None:
                return rsm.flux_w
            radius = int(min(round(TEXTURE_SMOOTHING_FRACTION * limits.distance_m
                                   / rsm.texel_size_m), rsm.resolution))
            return texture_smoothed_flux(rsm.flux_w, rsm.normals, rsm.pixel_index,
                                         rsm.image_shape, radius,
                                         TEXTURE_COLOR_RANGE * limits.color)
        match_flux, colour = scene_decisions.colour_match_flux(
            rsm, sun_color, limits, TEXTURE_COLOR_RANGE * limits.color, smoothed)
    if decisions is not None:
        decisions.append(colour.as_dict())
    return match_flux


def _shaped_steps(rsm, settings, limits, level, sun_color, steering, history):
    """Generator: clusters at settings.light_budget, then decides each light's reach and
    each area light's rectangle; returns SunLights without shadows. A second call takes
    its labels from the first one's splits where they tell."""
    found: list[dict] = []
    lights = yield from clustered_steps(rsm, settings, limits, sun_color, found, steering,
                                        history, history[0] if history else None)
    local_m = rsm.positions_m - rsm.origin_m
    reach_m = reach.whole_level_m(level.reach_m)
    # The one-light-per-texel reference stays as the thesis has it: no merge, full reach.
    if not settings.is_fixed("reach") and settings.mode != "texel" and lights.count:
        before = lights.count
        lights, reach_m, reached = scene_decisions.decide_reach(
            lights, local_m, rsm.normals, rsm.flux_w, rsm.surface_area_m2,
            level.corners_m - rsm.origin_m, limits, level.reach_m, rsm.sun_name)
        found += [decision.as_dict() for decision in reached]
        if settings.mode == "adaptive" and lights.count != before:
            # Merging re-aggregates at the clusters' means: back onto their texels.
            lights = refine.anchored(lights, local_m, rsm.normals, rsm.texel_size_m)
    solved = SunLights(lights, limits, local_m, reach_m, np.zeros(0, dtype=bool), found)
    if settings.light_model == light_models.AREA:
        _shape_area_lights(solved, rsm, level.rays, settings.is_fixed("cover"))
    return solved


def _shape_area_lights(solved: SunLights, rsm, rays: RayCaster, whole: bool) -> None:
    """Each rectangle centred within its texels' extent, in its plane, then cut to what
    geometry does not cover (covered.py), unless whole (the fixed effect "cover")."""
    lights, local_m = solved.lights, solved.local_m
    placed = area_lights.area_placement(lights, local_m, rsm.normals, rsm.surface_area_m2)
    lights = area_lights.moved(lights, placed.shift_m, local_m)
    sides_m = placed.sides_m
    if not whole and lights.count:
        sides_m, shift_m, cut = _uncovered(rays, rsm, lights, placed.clearance_m, placed.edges,
                                           sides_m)
        lights = area_lights.moved(lights, shift_m, local_m)
        solved.decisions.append(cut.as_dict())
    solved.lights = lights
    solved.area = AreaShape(placed.clearance_m, placed.edges, sides_m)


def _uncovered(rays: RayCaster, rsm, lights, clearance_m, edges, sides_m):
    """(sides (k, 2) m, shift (k, 3) m, Decision): the area lights cut to the part of their
    rectangle that geometry does not cover (covered.py; one ray per cell towards the sun)."""
    centres_m = light_models.emitted_m(light_models.AREA, lights.positions_m, lights.directions,
                                       lights.area_m2, rsm.texel_size_m, clearance_m)
    points_m = covered.cell_points_m(centres_m + rsm.origin_m, lights.directions, edges,
                                     sides_m)
    towards_sun = np.broadcast_to(-np.asarray(rsm.sun_direction, dtype=np.float64),
                                  points_m.shape)
    hit, _, _ = rays.cast(points_m, towards_sun, covered.REACH_TEXELS * rsm.texel_size_m)
    cells = hit.reshape(lights.count, covered.CELLS, covered.CELLS)
    cut_sides_m, shift_m = covered.uncovered(cells, sides_m, lights.directions, edges)
    cut = np.any(cut_sides_m != sides_m, axis=1)
    return cut_sides_m, shift_m, covered.decision(cells, cut, lights.flux_w.sum(axis=1),
                                                  rsm.sun_name)


def _with_return_lights(rsm, settings, limits, level, sun_color, steering, history, solved):
    """Generator: the solved lights with return lights where a cluster's light lands back on
    its own surface (returning.py). Where the budget has no room for the return lights
    wanted, clusters once more to fewer lights, kept only if some of them still want one."""
    rays = landing.return_rays(level.rays, rsm.positions_m, rsm.normals, rsm.flux_w,
                               rsm.origin_m, returning.RAYS, returning.SEED, level.reach_m)
    budget = settings.light_budget or refine.default_budget(rsm.texel_count,
                                                            rsm.resolution)

    def shares_of(candidate: SunLights):
        lights = candidate.lights
        emitted_m = light_models.emitted_m(
            settings.light_model, lights.positions_m, lights.directions, lights.area_m2,
            rsm.texel_size_m, candidate.area.clearance_m if candidate.area else None)
        shares = returning.returned_shares(lights.labels, candidate.local_m, rsm.texel_size_m,
                                           emitted_m, lights.directions, rays)
        flux = lights.flux_w.sum(axis=1)
        return shares, returning.chosen(shares, flux, max(budget - lights.count, 0))

    shares, picked = shares_of(solved)
    wanted = int(returning.chosen(shares, solved.lights.flux_w.sum(axis=1)).sum())
    if wanted > picked.sum() and budget > 1:
        fewer = yield from _shaped_steps(
            rsm, dataclasses.replace(settings, light_budget=returning.clusters_within(
                budget, wanted)), limits, level, sun_color, steering, history)
        fewer_shares, fewer_picked = shares_of(fewer)
        if fewer_picked.any():
            solved, shares, picked = fewer, fewer_shares, fewer_picked
    solved.returned_share = np.where(picked, shares, 0.0)
    solved.decisions.append(returning.decision(
        solved.returned_share, solved.lights.flux_w.sum(axis=1), shares,
        rsm.sun_name).as_dict())
    return solved
