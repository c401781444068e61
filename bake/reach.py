"""How far each generated light reaches, and which lights are too weak to emit. NumPy, no bpy.

EEVEE lights every point within a light's influence distance (the custom distance the bake
sets) and nothing beyond, fading the light as (1 - (d/R)^4)^2 towards R (blender-facts.md).
One distance for every light (the level's diagonal) makes EEVEE shade every pixel with
every light. Here each light reaches as far as its light matters against the bounce light
already there:

* the *local light level* at a light is the irradiance there from all the bake's lights,
  each treated as a Lambertian point source, E = sum Phi_j / (pi (d^2 + h^2)), with the
  lights lumped into cubic cells of edge 2h (softening h, at least the matching distance
  limit) so the cost is lights x cells;
* a light of flux Phi gives Phi / (pi d^2) on its axis at distance d, which falls to a
  fraction f of the local level at d_f = sqrt(Phi / (pi f E));
* the custom distance is FADE_MARGIN x d_f, so EEVEE's fade keeps 88% of the light where
  it has fallen to f of the level, bounded to [the light's own radius + the distance
  limit, the level's diagonal];
* many lights each below f of the level still add up (on an open ground their number
  grows with distance), so f is the largest of REACH_FRACTIONS whose cut-off loses at most
  MAX_LOSS of the light at the lit surfaces (spot_irradiance_w_m2, no occlusion counted:
  occlusion would only hide more of the far light that the cut-off drops).

A light whose flux is below NEGLIGIBLE_SHARE of the flux of its neighbours (the lights within
one distance limit that face within the direction limit) changes the light anywhere by
about that share at most; its texels join the nearest of those neighbours, which keeps the
flux exactly and turns that light by at most the same share.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clustering import AggregateLights, aggregate

REACH_FRACTIONS = (0.01, 0.003, 0.001, 0.0003, 0.0001)
"""Candidate fractions of the local light level at which a light's reach ends, tried in
order (the first is the shortest reach)."""
MAX_LOSS = 0.01
"""Most estimated share of the bounce light at the lit surfaces that the cut-offs may lose."""
LOSS_RECEIVERS = 1024
"""Lit texels (evenly spaced in map order) the loss is estimated at."""
FADE_MARGIN = 2.0
"""Custom distance / the distance where the light falls to f of the level: EEVEE's fade
(1 - (1/2)^4)^2 keeps 0.88 there, and the light is below f / 4 where EEVEE cuts it off."""
NEGLIGIBLE_SHARE = 0.01
"""A light is merged when its flux is below this share of the flux of its neighbours
(the lights within one distance limit facing within the direction limit)."""
MAX_CELLS = 4096
"""The local level lumps the lights into at most this many cells."""


def _mean_channel(flux_w: np.ndarray) -> np.ndarray:
    return np.asarray(flux_w, dtype=np.float64).mean(axis=1)


def local_light_level_w_m2(positions_m: np.ndarray, flux_w: np.ndarray,
                           cell_m: float) -> np.ndarray:
    """Irradiance (k,) W/m² (mean channel) at each light from every light, lumped in cells.

    positions_m : (k, 3) metres; flux_w : (k, 3) W per channel; cell_m : cell edge, metres
    (grown until at most MAX_CELLS cells hold lights). Each cell is a point source of its
    lights' flux at their flux-weighted centre, softened by half a cell.
    """
    positions_m = np.asarray(positions_m, dtype=np.float64)
    flux = _mean_channel(flux_w)
    k = len(positions_m)
    if k == 0:
        return np.zeros(0)
    origin = positions_m.min(axis=0)
    while True:
        cells = np.floor((positions_m - origin) / cell_m).astype(np.int64)
        _, cell_of = np.unique(cells, axis=0, return_inverse=True)
        cell_of = cell_of.ravel()
        count = int(cell_of.max()) + 1
        if count <= MAX_CELLS:
            break
        cell_m *= 2.0
    cell_flux = np.bincount(cell_of, weights=flux, minlength=count)
    weight = np.where(cell_flux > 0.0, cell_flux, 1.0)
    centres = np.stack([np.bincount(cell_of, weights=flux * positions_m[:, axis],
                                    minlength=count) / weight for axis in range(3)], axis=1)
    soft2 = (0.5 * cell_m) ** 2
    level = np.empty(k)
    chunk = max(1, 4_000_000 // count)
    for start in range(0, k, chunk):
        offset = positions_m[start:start + chunk, None, :] - centres[None, :, :]
        distance2 = np.einsum("ijk,ijk->ij", offset, offset)
        level[start:start + chunk] = (cell_flux / (np.pi * (distance2 + soft2))).sum(axis=1)
    return level


@dataclass(frozen=True)
class Reach:
    """distance_m : (k,) EEVEE custom distance of each light, metres. level_w_m2 : (k,) the
    local light level at each light. fraction : the fraction of the level used (0: every
    light reaches the diagonal, no fraction met MAX_LOSS). loss : estimated share of the
    light at the lit surfaces that the cut-offs lose."""

    distance_m: np.ndarray
    level_w_m2: np.ndarray
    fraction: float
    loss: float


def reach_at_fraction(lights: AggregateLights, level_w_m2: np.ndarray, fraction: float,
                      distance_limit_m: float, diagonal_m: float) -> np.ndarray:
    """Custom distance (k,) metres of each light for one fraction of the local level."""
    flux = _mean_channel(lights.flux_w)
    with np.errstate(divide="ignore", invalid="ignore"):
        falls_m = np.sqrt(flux / (np.pi * fraction * level_w_m2))
    falls_m = np.where(np.isfinite(falls_m), falls_m, diagonal_m)
    low = np.minimum(lights.radius_m + distance_limit_m, diagonal_m)
    return np.clip(FADE_MARGIN * falls_m, low, diagonal_m)


def light_reach(lights: AggregateLights, receivers_m: np.ndarray, receiver_normals: np.ndarray,
                distance_limit_m: float, diagonal_m: float) -> Reach:
    """Custom distance of each light (see the module docstring).

    receivers_m, receiver_normals : (m, 3) lit texels (positions in the lights' frame,
        unit normals) where the loss is estimated; at most LOSS_RECEIVERS of them are used.
    distance_limit_m : the matching distance limit used (the cluster scale; lower bound and
        the cells of the local level). diagonal_m : the level's bounding-box diagonal (upper
        bound, the distance every light had before).
    """
    level = local_light_level_w_m2(lights.positions_m, lights.flux_w,
                                   max(distance_limit_m, 1e-9))
    step = max(1, len(receivers_m) // LOSS_RECEIVERS)
    # Just off the surface: a receiver exactly on a light's plane would see none of it.
    points = receivers_m[::step] + receiver_normals[::step] * (0.01 * distance_limit_m)
    normals = receiver_normals[::step]
    full = spot_irradiance_w_m2(points, normals, lights, np.full(lights.count, diagonal_m))
    total = float(full.sum())
    for fraction in REACH_FRACTIONS:
        distance = reach_at_fraction(lights, level, fraction, distance_limit_m, diagonal_m)
        if total <= 0.0:
            return Reach(distance, level, fraction, 0.0)
        cut = spot_irradiance_w_m2(points, normals, lights, distance)
        loss = float(np.abs(full - cut).sum() / total)
        if loss <= MAX_LOSS:
            return Reach(distance, level, fraction, loss)
    return Reach(np.full(lights.count, float(diagonal_m)), level, 0.0, 0.0)


def _neighbours(lights: AggregateLights, rows: slice, distance_limit_m: float,
                direction_limit: float) -> np.ndarray:
    """(r, k) bool: lights within distance_limit_m of each light in rows whose direction is
    within the direction limit (1 - d_i . d_j < direction_limit), itself included."""
    offset = lights.positions_m[rows, None, :] - lights.positions_m[None, :, :]
    near = np.einsum("ijk,ijk->ij", offset, offset) < distance_limit_m ** 2
    return near & (1.0 - lights.directions[rows] @ lights.directions.T < direction_limit)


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
    rows = slice(0, k)
    # k is at most a few thousand where this runs on clusters; chunked for per-texel bakes.
    chunk = max(1, 4_000_000 // k)
    candidate = np.zeros(k, dtype=bool)
    for start in range(0, k, chunk):
        rows = slice(start, start + chunk)
        neighbours = _neighbours(lights, rows, distance_limit_m, direction_limit) @ flux
        candidate[rows] = flux[rows] < share * (neighbours - flux[rows])
    negligible = np.zeros(k, dtype=bool)
    strong = flux * ~candidate
    for start in range(0, k, chunk):
        rows = slice(start, start + chunk)
        kept_near = _neighbours(lights, rows, distance_limit_m, direction_limit) @ strong
        negligible[rows] = candidate[rows] & (kept_near > 0.0)
    return negligible


def merge_lights(lights: AggregateLights, merge: np.ndarray, distance_limit_m: float,
                 direction_limit: float, positions_m: np.ndarray, normals: np.ndarray,
                 flux_w: np.ndarray, area_m2: np.ndarray) -> AggregateLights:
    """The lights without those flagged in merge (k,) bool (negligible_lights): each one's
    texels join its nearest remaining neighbour (within distance_limit_m, facing within
    direction_limit). Flux is conserved exactly. Texel arrays as in clustering.cluster();
    the lights' labels index them."""
    merge = np.asarray(merge, dtype=bool)
    if not merge.any() or merge.all():
        return lights
    target = np.arange(lights.count)
    for light in np.flatnonzero(merge):
        row = slice(light, light + 1)
        near = _neighbours(lights, row, distance_limit_m, direction_limit)[0] & ~merge
        offset = lights.positions_m - lights.positions_m[light]
        distance2 = np.where(near, np.einsum("ij,ij->i", offset, offset), np.inf)
        target[light] = int(np.argmin(distance2))  # negligible_lights ensured one is near
    kept = np.flatnonzero(~merge)
    remap = np.full(lights.count, -1, dtype=np.int64)
    remap[kept] = np.arange(len(kept))
    return aggregate(remap[target[lights.labels]], positions_m, normals, flux_w, area_m2)


def spot_irradiance_w_m2(receivers_m: np.ndarray, receiver_normals: np.ndarray,
                         lights: AggregateLights, cutoff_m: np.ndarray | None = None
                         ) -> np.ndarray:
    """Irradiance (m,) W/m² (mean channel) of the bake's 180-degree spots at receivers, no
    occlusion: I = Phi / pi x (3c^2 - 2c^3) along each light's direction (units.py), times
    the receiver's cosine, over d^2; with cutoff_m (k,), EEVEE's fade (1 - (d/R)^4)^2 to 0
    at R. For estimating what a cut-off costs without a render.
    receivers_m, receiver_normals : (m, 3)."""
    flux = _mean_channel(lights.flux_w)
    total = np.zeros(len(receivers_m))
    chunk = max(1, 2_000_000 // max(lights.count, 1))
    for start in range(0, len(receivers_m), chunk):
        rows = slice(start, start + chunk)
        offset = receivers_m[rows, None, :] - lights.positions_m[None, :, :]  # light -> point
        distance2 = np.maximum(np.einsum("ijk,ijk->ij", offset, offset), 1e-12)
        distance = np.sqrt(distance2)
        c = np.clip(np.einsum("ijk,jk->ij", offset, lights.directions) / distance, 0.0, 1.0)
        receive = np.clip(-np.einsum("ijk,ik->ij", offset, receiver_normals[rows]) / distance,
                          0.0, 1.0)
        irradiance = flux / np.pi * (3 * c * c - 2 * c ** 3) * receive / distance2
        if cutoff_m is not None:
            irradiance *= np.clip(1.0 - (distance / cutoff_m) ** 4, 0.0, 1.0) ** 2
        total[rows] = irradiance.sum(axis=1)
    return total
