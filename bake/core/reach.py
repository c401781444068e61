"""How far each generated light reaches, and which lights are too weak to emit. NumPy, no bpy.

EEVEE lights every point within a light's influence distance (the custom distance the bake
sets) and nothing beyond, fading the light as (1 - (d/R)^4)^2 towards R.
One distance for every light (the level's diagonal) makes EEVEE shade every pixel with
every light. Here each light reaches as far as its light matters against the bounce light
already there, judged at *receivers*: the lit texels and points on every rendering object's
bounding box (its corners, edge midpoints and face centres, which stand for the surfaces in
shade that the RSM does not see):

* the local light level at a receiver is the irradiance there from all the bake's lights
  (spot_irradiance_w_m2, no occlusion);
* a light must reach every receiver where it gives at least a fraction f of that level
  (receivers darker than DARK_RECEIVER of the median box point count as that bright; each light
  counts as a disk of its cluster's radius, so a receiver next to it stays finite);
  its custom distance is FADE_MARGIN x the farthest such receiver, so EEVEE's fade keeps
  97.5% of its light there, bounded to [the light's own radius + the distance limit,
  whole_level_m: FADE_MARGIN x the level's diagonal];
* many lights each below f of the level still add up (on an open ground their number grows
  with distance), so f is the largest of REACH_FRACTIONS whose cut-offs take at most
  MAX_LOSS of the bounce light at the lit texels, and at most that at the box points,
  against the light of lights that are not cut off at all.
In a closed room every light gives a real share of the light on the far walls, so the
lights reach across it; on open ground a far light is one of many and stops earlier.

A light whose flux is below NEGLIGIBLE_SHARE of the flux of its neighbours (the lights within
one distance limit that face within the direction limit) changes the light anywhere by
about that share at most; its texels join the nearest of those neighbours, which keeps the
flux exactly and turns that light by at most the same share.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clustering import AggregateLights, aggregate
from .spatial import NEIGHBOURS, CellIndex

REACH_FRACTIONS = (0.01, 0.003, 0.001, 0.0003, 0.0001)
"""Candidate fractions of the local light level below which a light need not reach a
receiver, tried in order (the first gives the shortest reach)."""
MAX_LOSS = 0.01
"""Most share of the bounce light that the cut-offs may take from the lit texels, and from
the box points."""
LOSS_RECEIVERS = 1024
"""Lit texels (evenly spaced in map order) used as receivers, besides the box points."""
CACHED_PAIRS = 12_000_000
"""Light-receiver pairs up to which the contributions are kept between passes (float32)."""
DARK_RECEIVER = 0.01
"""A receiver darker than this share of the median box point's bounce light asks no light
to reach it for more than f of that floor: its bounce light is too faint to see. (The box
points stand for the surfaces in shade, where the bounce is what one sees; the lit texels
next to the lights would set too high a bar, and the ground under ground lights too low.)"""
SOFT_LIMIT_FRACTION = 0.1
"""Each light counts as a disk of its cluster's radius, at least this share of the
distance limit (a one-texel cluster has radius 0)."""
FADE_MARGIN = 3.0
"""Custom distance / the distance of the farthest receiver the light must reach: EEVEE's
fade (1 - (1/3)^4)^2 keeps 0.975 of the light there (with 2, 0.88 cost a few % of the
light in open scenes)."""
NEGLIGIBLE_SHARE = 0.01
"""A light is merged when its flux is below this share of the flux of its neighbours
(the lights within one distance limit facing within the direction limit)."""


def whole_level_m(diagonal_m: float) -> float:
    """The custom distance (m) at which EEVEE's fade keeps 97.5% of a light's light at the
    far end of the level: a reach of the diagonal itself would fade a light to nothing
    there, and by 20% halfway across a closed room (measured in EEVEE: docs/accuracy.md)."""
    return FADE_MARGIN * float(diagonal_m)


def _mean_channel(flux_w: np.ndarray) -> np.ndarray:
    return np.asarray(flux_w, dtype=np.float64).mean(axis=1)


def box_receivers(corners_m: np.ndarray, inset: float = 0.01) -> np.ndarray:
    """Points (26 b, 3) on b bounding boxes given as their corners (8 b, 3) in groups of 8:
    corners, edge midpoints and face centres, moved `inset` of the way to the box's centre
    so that a box's own face does not hide them from its lights."""
    boxes = np.asarray(corners_m, dtype=np.float64).reshape(-1, 8, 3)
    low, high = boxes.min(axis=1), boxes.max(axis=1)
    steps = np.array([(a, b, c) for a in (0, 0.5, 1) for b in (0, 0.5, 1) for c in (0, 0.5, 1)
                      if (a, b, c) != (0.5, 0.5, 0.5)])  # (26, 3) in the unit box
    steps = inset * 0.5 + (1.0 - inset) * steps
    return (low[:, None, :] + steps[None, :, :] * (high - low)[:, None, :]).reshape(-1, 3)


@dataclass(frozen=True)
class Reach:
    """distance_m : (k,) EEVEE custom distance of each light, metres. fraction : the fraction
    of the local level used (0: no fraction met MAX_LOSS, every light reaches
    whole_level_m).
    loss : the larger share of the bounce light that the cut-offs take from the lit texels
        or from the box points (no occlusion counted).
    receivers : how many receivers judged it."""

    distance_m: np.ndarray
    fraction: float
    loss: float
    receivers: int


def _contributions(points_m: np.ndarray, normals: np.ndarray | None, lights: AggregateLights,
                   columns: slice, soft_m: np.ndarray | float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(irradiance (m, c) W/m², distance (m, c) m) of the lights in `columns` at the points;
    normals None: omnidirectional receivers (no cosine). soft_m (k,) or scalar: each light
    as a disk of that radius, E = I / (d^2 + soft^2) (the near field of a Lambertian disk,
    docs/light-units.md), so a receiver next to a light does not outweigh the rest."""
    positions = lights.positions_m[columns]
    offset = points_m[:, None, :] - positions[None, :, :]  # light -> point
    distance = np.sqrt(np.maximum(np.einsum("ijk,ijk->ij", offset, offset), 1e-12))
    c = np.clip(np.einsum("ijk,jk->ij", offset, lights.directions[columns]) / distance, 0, 1)
    soft2 = np.broadcast_to(np.asarray(soft_m, dtype=np.float64), (lights.count,))[columns] ** 2
    irradiance = (_mean_channel(lights.flux_w[columns]) / np.pi * (3 * c * c - 2 * c ** 3)
                  / (distance * distance + soft2))
    if normals is not None:
        irradiance *= np.clip(-np.einsum("ijk,ik->ij", offset, normals) / distance, 0, 1)
    return irradiance, distance


def _fade(distance: np.ndarray, cutoff_m: np.ndarray) -> np.ndarray:
    return np.clip(1.0 - (distance / cutoff_m) ** 4, 0.0, 1.0) ** 2


def light_reach(lights: AggregateLights, texels_m: np.ndarray, texel_normals: np.ndarray,
                box_points_m: np.ndarray, distance_limit_m: float, diagonal_m: float) -> Reach:
    """Custom distance of each light (see the module docstring).

    texels_m, texel_normals : (n, 3) lit texels in the lights' frame (at most
        LOSS_RECEIVERS of them are used, just off their surface).
    box_points_m : (b, 3) omnidirectional receivers in the lights' frame (box_receivers; at
        most LOSS_RECEIVERS of them, evenly spaced, are used).
    distance_limit_m : the matching distance limit (the cluster scale, for the lower bound).
    diagonal_m : the level's bounding-box diagonal (whole_level_m of it is the upper bound).
    """
    k = lights.count
    step = max(1, len(texels_m) // LOSS_RECEIVERS)
    box_points_m = np.asarray(box_points_m, dtype=np.float64)
    box_points_m = box_points_m[::max(1, len(box_points_m) // LOSS_RECEIVERS)]
    groups = [(texels_m[::step] + texel_normals[::step] * (0.01 * distance_limit_m),
               texel_normals[::step]), (box_points_m, None)]
    groups = [(points, normals) for points, normals in groups if len(points)]
    receivers = sum(len(points) for points, _ in groups)
    whole_m = whole_level_m(diagonal_m)
    whole = np.full(k, whole_m)
    if k == 0 or receivers == 0:
        return Reach(whole, 0.0, 0.0, receivers)
    chunk = max(1, 2_000_000 // receivers)
    columns = [slice(start, start + chunk) for start in range(0, k, chunk)]
    soft_m = np.maximum(lights.radius_m, SOFT_LIMIT_FRACTION * distance_limit_m)

    cache: dict[int, tuple] = {}
    keep = k * receivers <= CACHED_PAIRS  # three passes read the same contributions

    def contributions():
        for number, column in enumerate(columns):
            if number in cache:
                yield cache[number]
                continue
            parts = [_contributions(points, normals, lights, column, soft_m)
                     for points, normals in groups]
            found = (column, np.vstack([p[0] for p in parts]).astype(np.float32),
                     np.vstack([p[1] for p in parts]).astype(np.float32))
            if keep:
                cache[number] = found
            yield found

    level = np.zeros(receivers)  # irradiance from every light, not cut off
    for _, irradiance, _ in contributions():
        level += irradiance.sum(axis=1)
    total = float(level.sum())
    if total <= 0.0:
        return Reach(whole, 0.0, 0.0, receivers)
    fractions = np.array(REACH_FRACTIONS)
    farthest = np.zeros((len(fractions), k))
    boxes = level[receivers - len(box_points_m):] if len(box_points_m) else level
    floor = np.maximum(level, DARK_RECEIVER * float(np.median(boxes)))[:, None]
    for column, irradiance, distance in contributions():
        for row, fraction in enumerate(fractions):
            needed = irradiance >= fraction * floor
            farthest[row, column] = np.where(needed, distance, 0.0).max(axis=0)
    low = np.minimum(lights.radius_m + distance_limit_m, whole_m)
    cutoffs = np.clip(FADE_MARGIN * farthest, low, whole_m)
    cut = np.zeros((len(fractions), receivers))
    for column, irradiance, distance in contributions():
        for row in range(len(fractions)):
            cut[row] += (irradiance * _fade(distance, cutoffs[row, column])).sum(axis=1)
    # Per group (lit texels, box points): the sunlit texels next to the lights would
    # otherwise outweigh the surfaces in shade, where the bounce is all the light there is.
    losses = np.zeros(len(fractions))
    start = 0
    for points, _ in groups:
        part = slice(start, start + len(points))
        start += len(points)
        # Faint receivers (below the floor) count as that bright: their bounce is not seen.
        losses = np.maximum(losses, np.abs(level[None, part] - cut[:, part]).sum(axis=1)
                            / floor[part, 0].sum())
    for row, fraction in enumerate(fractions):
        if losses[row] <= MAX_LOSS:
            return Reach(cutoffs[row], float(fraction), float(losses[row]), receivers)
    return Reach(whole, 0.0, 0.0, receivers)


_PAIR_ROWS = 4096
"""Lights queried at once for their neighbours (_neighbour_pairs): bounds the pairs held."""


def _neighbour_pairs(lights: AggregateLights, distance_limit_m: float,
                     direction_limit: float):
    """Generator of (rows (p,), columns (p,), squared distances (p,) m²): every pair of
    lights within distance_limit_m of each other whose directions are within the direction
    limit (1 - d_i . d_j < direction_limit), each light with itself included, found in the
    cells of a spatial.CellIndex of the lights (edge: the distance limit), _PAIR_ROWS rows
    at a time. Work grows with the pairs, not with k²: a bake of 700,000 texels had 9,800
    negligible lights, and a light-by-light scan of all of them took 9 s."""
    positions, directions = lights.positions_m, lights.directions
    cell = distance_limit_m if distance_limit_m > 0.0 else 1.0
    index = CellIndex(positions, cell)
    for start in range(0, lights.count, _PAIR_ROWS):
        queries = positions[start:start + _PAIR_ROWS]
        for offset in NEIGHBOURS:
            rows, found = index.pairs_near(queries, offset)
            columns = index.order[found]
            rows = rows + start
            offset_m = positions[rows] - positions[columns]
            distance2 = np.einsum("ij,ij->i", offset_m, offset_m)
            keep = ((distance2 < distance_limit_m ** 2)
                    & (1.0 - np.einsum("ij,ij->i", directions[rows], directions[columns])
                       < direction_limit))
            yield rows[keep], columns[keep], distance2[keep]


def _neighbour_sums(lights: AggregateLights, distance_limit_m: float, direction_limit: float,
                    weights: np.ndarray) -> np.ndarray:
    """(k,) per light, the sum of weights (k,) over its neighbours (_neighbour_pairs), its
    own included."""
    total = np.zeros(lights.count)
    for rows, columns, _ in _neighbour_pairs(lights, distance_limit_m, direction_limit):
        total += np.bincount(rows, weights=weights[columns], minlength=lights.count)
    return total


def negligible_lights(lights: AggregateLights, distance_limit_m: float, direction_limit: float,
                      share: float = NEGLIGIBLE_SHARE) -> np.ndarray:
    """Mask (k,) bool: lights whose flux (mean channel) is below `share` of the summed flux
    of their neighbours (lights within distance_limit_m facing within direction_limit),
    counting only neighbours that are not negligible themselves. A light without such a
    neighbour is never negligible: it is the only light of its kind there."""
    k = lights.count
    if k < 2:
        return np.zeros(k, dtype=bool)
    flux = _mean_channel(lights.flux_w)
    near = _neighbour_sums(lights, distance_limit_m, direction_limit, flux)
    candidate = flux < share * (near - flux)
    kept_near = _neighbour_sums(lights, distance_limit_m, direction_limit, flux * ~candidate)
    return candidate & (kept_near > 0.0)


def merge_lights(lights: AggregateLights, merge: np.ndarray, distance_limit_m: float,
                 direction_limit: float, positions_m: np.ndarray, normals: np.ndarray,
                 flux_w: np.ndarray, area_m2: np.ndarray) -> AggregateLights:
    """The lights without those flagged in merge (k,) bool (negligible_lights): each one's
    texels join its nearest remaining neighbour (within distance_limit_m, facing within
    direction_limit; of equal distances the lowest index). Flux is conserved exactly. Texel
    arrays as in clustering.cluster(); the lights' labels index them."""
    merge = np.asarray(merge, dtype=bool)
    if not merge.any() or merge.all():
        return lights
    target = np.arange(lights.count)
    best = np.full(lights.count, np.inf)
    for rows, columns, distance2 in _neighbour_pairs(lights, distance_limit_m,
                                                     direction_limit):
        wanted = merge[rows] & ~merge[columns]
        rows, columns, distance2 = rows[wanted], columns[wanted], distance2[wanted]
        # Per row its nearest column, ties to the lowest index, then against earlier chunks.
        order = np.lexsort((columns, distance2, rows))
        first = order[np.flatnonzero(np.diff(rows[order], prepend=-1))]
        better = (distance2[first] < best[rows[first]]) | (
            (distance2[first] == best[rows[first]]) & (columns[first] < target[rows[first]]))
        chosen = first[better]
        best[rows[chosen]], target[rows[chosen]] = distance2[chosen], columns[chosen]
    # negligible_lights ensured each merged light has a kept neighbour.
    kept = np.flatnonzero(~merge)
    remap = np.full(lights.count, -1, dtype=np.int64)
    remap[kept] = np.arange(len(kept))
    return aggregate(remap[target[lights.labels]], positions_m, normals, flux_w, area_m2)


def spot_irradiance_w_m2(receivers_m: np.ndarray, receiver_normals: np.ndarray | None,
                         lights: AggregateLights, cutoff_m: np.ndarray | None = None
                         ) -> np.ndarray:
    """Irradiance (m,) W/m² (mean channel) of the bake's 180-degree spots at receivers, no
    occlusion: I = Phi / pi x (3c^2 - 2c^3) along each light's direction (units.py), times
    the receiver's cosine (receiver_normals (m, 3); None: no cosine), over d^2; with
    cutoff_m (k,), EEVEE's fade (1 - (d/R)^4)^2 to 0 at R. receivers_m : (m, 3)."""
    irradiance, distance = _contributions(np.asarray(receivers_m, dtype=np.float64),
                                          receiver_normals, lights, slice(0, lights.count))
    if cutoff_m is not None:
        irradiance = irradiance * _fade(distance, np.asarray(cutoff_m, dtype=np.float64))
    return irradiance.sum(axis=1)
