"""Which generated lights cast shadows: all, none, or Automatic. NumPy, no bpy.

Automatic shadows a light wherever its light would otherwise pass through a surface, found
by ray casts against the level (rays.RayCaster); elsewhere a shadow would cost render time
for nothing.
"""

from __future__ import annotations

import numpy as np

from . import bounce
from .decisions import Decision
from .rays import RayCaster, ray_offset_m

RAYS_PER_LIGHT = 32
"""Rays Automatic casts from each light distributed as its light (bounce.rays_per_light),
besides those it aims at the level's objects."""
FIRST_ROUND = 8
"""Rays of each light's first round: a light found to need its shadow casts no more."""
TARGETS = 16
"""Objects each light aims one ray at, those that look largest from it."""
MAX_HITS = 4
"""Surfaces a shadow ray follows: its first, then through solids (far sides) to a facing one."""
AIM_CHUNK = 256
"""Lights whose view of every object is weighed at once (memory: lights x objects)."""
SEED = 5
"""The rays' seed: the same level gets the same shadows."""
RECEIVER_RAYS = 16
"""Rays each light casts to each group of receivers its light would reach (where the bounce
lands; where the camera looks): the RECEIVER_TOP it would light most, the rest drawn by how
much."""
RECEIVER_TOP = 4
HIDDEN_SHARE = 0.02
"""A light whose rays say that more than this share of its light at the receivers would
reach them through a surface gets its shadow."""


def shadow_flags(mode: str, rays: RayCaster, emitted_m: np.ndarray, directions: np.ndarray,
                 reach_m, boxes_m: np.ndarray | None = None,
                 receivers: list | None = None,
                 rectangles: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(k,) bool, the lights that cast shadows under mode ON, OFF or AUTO (occluded_lights).
    emitted_m : (k, 3) m world space, where each light is emitted; directions : (k, 3) unit;
    reach_m : each light's reach, (k,) m or one for all; boxes_m : (o, 2, 3) m, the level's
    objects' bounds (lowest, highest corner), which the rays also aim at; receivers : groups
    of points whose light matters, each (positions (m, 3) m world space, unit normals
    (m, 3)), judged apart (_receivers_behind);
    rectangles : area lights' (edges (k, 3) unit, sides (k, 2) m), whose corners emit too."""
    if mode != "AUTO":
        return np.full(len(emitted_m), mode == "ON")
    return occluded_lights(rays, emitted_m, directions, reach_m, boxes_m,
                           receivers=receivers, rectangles=rectangles)


def occluded_lights(rays: RayCaster, emitted_m: np.ndarray, directions: np.ndarray, reach_m,
                    boxes_m: np.ndarray | None = None, seed: int = SEED,
                    receivers: list | None = None,
                    rectangles: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(k,) bool: lights whose light, without a shadow, would pass through a surface.

    Unshadowed, a light lights every surface in its reach that faces it, also those behind
    the first surface its light meets (behind a pillar, outside a wall). A ray of the light
    that meets a surface facing it within its reach after its first (_passes_through) means
    the light needs its shadow; where no ray does, a shadow would change nothing but the
    render time. Each light casts rays in three rounds, the later ones only where no earlier ray
    found a second surface: FIRST_ROUND distributed as its light; one at a random point of
    each of the TARGETS objects in front of it that look largest from it (a building far
    off is a small part of a light's sky, and random rays miss it, while the light it would
    pass into the building adds up over every light outside); then the rest of
    RAYS_PER_LIGHT distributed as its light. Given groups of receivers, a light whose light
    would reach one of a group through a surface also needs its shadow (_receivers_behind):
    what a light lights decides, not only where its random rays go. Each group gets rays of
    its own: where the camera looks inside a shed, the few points there carried a small share
    of an outside light's light among the landing receivers on the open ground, and its 12
    drawn rays could all miss them (a test's shed lit inside by one such light)."""
    k = len(emitted_m)
    needs = np.zeros(k, dtype=bool)
    reach = np.broadcast_to(np.asarray(reach_m, dtype=np.float64), (k,))
    rng = np.random.default_rng(seed)
    origins, towards, owner = bounce.rays_per_light(emitted_m, directions, RAYS_PER_LIGHT,
                                                    seed)
    later = np.tile(np.arange(RAYS_PER_LIGHT) >= FIRST_ROUND, k)
    rounds = [(origins[~later], towards[~later], owner[~later])]
    rounds.append(lambda: _aimed_rays(emitted_m, directions, boxes_m, ~needs, rng))
    rounds.append((origins[later], towards[later], owner[later]))
    # Rays start this far off what they leave: from the lights' own extent, not their
    # distance from the world's origin, so a level 20 km out gets the shadows it gets at the
    # origin (the tree of surfaces.py casts relative to the level).
    offset_m = ray_offset_m(emitted_m - emitted_m.mean(axis=0)) if k else 0.0
    for found in rounds:
        start_m, towards_, owner_ = found() if callable(found) else found
        keep = ~needs[owner_]
        start_m, towards_, owner_ = start_m[keep], towards_[keep], owner_[keep]
        through = _passes_through(rays, start_m, towards_, reach[owner_], offset_m)
        needs[owner_[through]] = True
    from_m, owner = _emitting_points(emitted_m, directions, rectangles)
    for number, group in enumerate(receivers or ()):
        if len(group[0]) == 0 or k == 0:
            continue
        behind = _receivers_behind(rays, from_m, directions[owner], reach[owner], group,
                                   ~needs[owner], seed + 1 + number, offset_m)
        needs[owner[behind]] = True
    return needs


def _emitting_points(emitted_m, directions, rectangles):
    """(points (p, 3) m, light (p,)): each light's emitting point, and for area lights
    their rectangles' corners (a hair inside them)."""
    k = len(emitted_m)
    if rectangles is None:
        return emitted_m, np.arange(k)
    edges, sides_m = (np.asarray(part, dtype=np.float64) for part in rectangles)
    across = np.cross(directions, edges)
    points, owner = [emitted_m], [np.arange(k)]
    for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        points.append(emitted_m + 0.49 * (a * sides_m[:, :1] * edges
                                          + b * sides_m[:, 1:] * across))
        owner.append(np.arange(k))
    return np.concatenate(points), np.concatenate(owner)


def _receivers_behind(rays: RayCaster, emitted_m, directions, reach_m, receivers,
                      lights: np.ndarray, seed: int, offset_m: float) -> np.ndarray:
    """(p,) bool: the masked emitting points (p, 3) m that would send, without a shadow,
    more than HIDDEN_SHARE of their light at the receivers to receivers that a surface hides
    from them. Each casts RECEIVER_RAYS rays to receivers in its reach: the RECEIVER_TOP it
    would light most (spot profile x the receiver's cosine / distance²), the others drawn in
    proportion to that, each standing for an equal share of the rest."""
    found = np.zeros(len(emitted_m), dtype=bool)
    points_m, normals = (np.asarray(part, dtype=np.float64) for part in receivers)
    chosen = np.flatnonzero(lights)
    rng = np.random.default_rng(seed)
    for start in range(0, len(chosen), AIM_CHUNK):
        rows = chosen[start:start + AIM_CHUNK]
        offset = points_m[None, :, :] - emitted_m[rows, None, :]
        distance_m = np.linalg.norm(offset, axis=2)
        towards = offset / np.maximum(distance_m, 1e-9)[:, :, None]
        out = np.clip(np.einsum("kmi,ki->km", towards, directions[rows]), 0.0, 1.0)
        into = np.clip(-np.einsum("kmi,mi->km", towards, normals), 0.0, 1.0)
        weight = np.where(distance_m < reach_m[rows, None],
                          out * out * (3.0 - 2.0 * out) * into / np.maximum(distance_m, 1e-3) ** 2,
                          0.0)
        light, receiver, stands_for = _picked_receivers(weight, rng)
        if len(light) == 0:
            continue
        length = distance_m[light, receiver]
        # Short of the receiver by a hair of the way: a ray that grazes the receiver's own
        # surface does not count as hidden.
        short_m = np.maximum(2.0 * offset_m, 1e-2 * length)
        hidden, _, _ = rays.cast_from(emitted_m[rows[light]] + towards[light, receiver]
                                      * offset_m, towards[light, receiver],
                                      np.maximum(length - offset_m - short_m, 0.0))
        share = (np.bincount(light, weights=stands_for * hidden, minlength=len(rows))
                 / np.maximum(weight.sum(axis=1), 1e-300))
        found[rows[share > HIDDEN_SHARE]] = True
    return found


def _picked_receivers(weight: np.ndarray, rng):
    """(light (p,), receiver (p,), the light each pick stands for (p,)) of weight (k, m):
    per row its RECEIVER_TOP largest, each for itself, and RECEIVER_RAYS - RECEIVER_TOP more
    drawn in proportion to the weight, each for an equal share of the rest of the row."""
    k, m = weight.shape
    top = np.argsort(-weight, axis=1, kind="stable")[:, :RECEIVER_TOP]
    top_weight = np.take_along_axis(weight, top, axis=1)
    rest = np.maximum(weight.sum(axis=1) - top_weight.sum(axis=1), 0.0)
    draws = RECEIVER_RAYS - RECEIVER_TOP
    cumulative = np.cumsum(weight, axis=1)
    targets = rng.random((k, draws)) * cumulative[:, -1:]
    drawn = np.minimum((cumulative[:, None, :] < targets[:, :, None]).sum(axis=2), m - 1)
    light = np.concatenate([np.repeat(np.arange(k), top.shape[1]), np.repeat(np.arange(k), draws)])
    receiver = np.concatenate([top.ravel(), drawn.ravel()])
    stands_for = np.concatenate([top_weight.ravel(), np.repeat(rest / draws, draws)])
    # A draw can land on a top receiver: it then stands for the rest, as any draw does.
    useful = weight[light, receiver] > 0.0
    return light[useful], receiver[useful], stands_for[useful]


def _aimed_rays(emitted_m, directions, boxes_m, lights: np.ndarray, rng):
    """Rays (origins (r, 3), directions (r, 3), light (r,)) from each of the masked lights
    to a random point of each of the TARGETS boxes (o, 2, 3) m in front of it that look
    largest from it (half their diagonal over their distance)."""
    chosen = np.flatnonzero(lights)
    if boxes_m is None or len(boxes_m) == 0 or len(chosen) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    centre_m = boxes_m.mean(axis=1)
    half_m = np.linalg.norm(boxes_m[:, 1] - boxes_m[:, 0], axis=1) / 2.0
    count = min(TARGETS, len(boxes_m))
    light, box = [], []
    for start in range(0, len(chosen), AIM_CHUNK):  # (lights x objects) a chunk at a time
        rows = chosen[start:start + AIM_CHUNK]
        offset_m = centre_m[None, :, :] - emitted_m[rows, None, :]
        distance_m = np.linalg.norm(offset_m, axis=2)
        ahead = np.einsum("koi,ki->ko", offset_m, directions[rows]) > -half_m[None, :]
        looks = np.where(ahead & (distance_m > half_m[None, :]),
                         half_m[None, :] / np.maximum(distance_m, 1e-9), 0.0)
        best = np.argsort(-looks, axis=1, kind="stable")[:, :count]
        seen = np.take_along_axis(looks, best, axis=1) > 0.0
        light.append(np.repeat(rows, count)[seen.ravel()])
        box.append(best.ravel()[seen.ravel()])
    light, box = np.concatenate(light), np.concatenate(box)
    points_m = boxes_m[box, 0] + rng.random((len(box), 3)) * (boxes_m[box, 1] - boxes_m[box, 0])
    towards = points_m - emitted_m[light]
    towards /= np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-12)
    return emitted_m[light], towards, light


def _passes_through(rays: RayCaster, origins_m, towards, reach_m, offset_m: float
                    ) -> np.ndarray:
    """(r,) bool: rays that, after their first surface and within reach_m (r,), meet another
    surface the light would light without a shadow. A ray that entered a solid through a
    surface facing it leaves through a surface facing along it, the solid's far side, which
    no one sees: it goes on. Every other surface after the first counts, whichever way it
    faces: a surface facing away that the ray did not just enter is the back of a
    single-sided plane or a flipped face, and Cycles and EEVEE light both sides of a surface
    (a level of planes, or with flipped normals, leaked light through its walls under the
    rule that skipped every surface facing away). Each cast starts offset_m along the ray;
    at most MAX_HITS surfaces in all."""
    def cast(starts_m, rows):
        return rays.cast_from(starts_m + towards[rows] * offset_m, towards[rows],
                              np.maximum(reach_m[rows] - travelled_m[rows] - offset_m, 0.0))

    through = np.zeros(len(origins_m), dtype=bool)
    travelled_m = np.zeros(len(origins_m))
    rows = np.arange(len(origins_m))
    hit, at_m, normals = cast(origins_m, rows)
    travelled_m = np.linalg.norm(at_m - origins_m, axis=1)
    entered = np.einsum("ij,ij->i", normals, towards) < 0.0
    rows = np.flatnonzero(hit & (travelled_m < reach_m))
    for _ in range(MAX_HITS - 1):
        if len(rows) == 0:
            break
        again, next_m, normals = cast(at_m[rows], rows)
        leaving = again & entered[rows] & (np.einsum("ij,ij->i", normals, towards[rows]) >= 0.0)
        through[rows[again & ~leaving]] = True
        onward = rows[leaving]
        travelled_m[onward] += np.linalg.norm(next_m[leaving] - at_m[onward], axis=1)
        at_m[onward] = next_m[leaving]
        entered[onward] = False
        rows = onward
    return through


def shadow_decision(shadows: np.ndarray, mode: str, sun_name: str) -> Decision:
    """What the shadow setting gave: mode ON, OFF or AUTO; shadows (k,) bool per light."""
    count, total = int(np.sum(shadows)), len(shadows)
    why = {"ON": "shadows are set On",
           "OFF": "shadows are set Off",
           "AUTO": "Automatic: the lights whose light would otherwise pass through a "
                   "surface cast shadows"}[mode]
    return Decision("shadows", f"{count} of {total} lights", why,
                    {"shadowed_lights": count, "lights": total, "mode": mode,
                     "sun": sun_name})
