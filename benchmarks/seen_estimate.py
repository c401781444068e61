"""An experiment for issue #33, not in the product: the bake's error where the level is seen,
with shadows on both sides. NumPy only; the rays go through the level's RayCaster (world
space) and a visibility test in the RSM's frame. benchmarks/level_suite.py reports it beside
the measured error (its "seen estimate" column; docs/levels.md says how far it holds).

Both sides are judged at receivers where the camera looks (seen.py), as they render:
  * the truth, gathered: from each receiver GATHER_RAYS cosine-weighted rays; where a ray's
    first surface is a sunlit texel (one within half a texel of the hit point, on its plane),
    that texel's exitance (flux over its surface area) counts. This is the one-bounce truth's
    own estimator, so walls, pillars and windows shadow it as they shadow the render;
  * the bake: each light as it is emitted (a spot's 3c² - 2c³ profile one texel off its
    surface, an area light a Lambertian emitter softened by its size). A light without a
    shadow lights through walls, as it will in the render; for a shadowed one, the TOP_LIGHTS
    that would light a receiver most are tested with a ray each, the rest through
    TAIL_SAMPLES drawn in proportion to their light.
The error is the relative L1 over BLOCK x BLOCK cells of the camera's grid, as the
evaluation's is over 4 x 4 pixel blocks, of irradiance (the receivers' albedo is not known).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from indirect_spotlights.bake.core import bounce, estimate, light_models
from indirect_spotlights.bake.core.rays import RayCaster
from indirect_spotlights.bake.core.seen import Seen
from indirect_spotlights.bake.core import seen_error
from indirect_spotlights.bake.core.seen_error import stratified_rays  # the product's
from indirect_spotlights.bake.core.spatial import NEIGHBOURS, CellIndex

GATHER_RAYS = 64
"""Gather rays per receiver: about 100,000 for the camera's 1,536 receivers."""
TOP_LIGHTS = 24
"""Shadowed lights tested one by one at each receiver, those that would light it most."""
TAIL_SAMPLES = 8
"""Draws that stand for each receiver's other shadowed lights."""
BLOCK = 4
"""Cells of the camera's grid summed together, per side, before comparing."""
NEAR_TEXELS = 2.0
"""The lights' near field is softened to this many texels (d² + (NEAR_TEXELS texels)²), as a
receiver's cell of the camera's grid averages it over its pixels."""
SEED = 11


@dataclass(frozen=True)
class Candidate:
    """One solved set of lights as it will render, in the RSM's frame.

    emitted_m : (k, 3) m where each light is emitted; directions : (k, 3) unit; flux_w :
    (k,) W; radius2_m2 : (k,) m² softening of its near field (an area light's size);
    lambertian : (k,) bool (area lights), else the spot profile; shadows : (k,) bool."""

    emitted_m: np.ndarray
    directions: np.ndarray
    flux_w: np.ndarray
    radius2_m2: np.ndarray
    lambertian: np.ndarray
    shadows: np.ndarray


def candidate(lights, shadows: np.ndarray, light_model: str, texel_size_m: float,
              clearance_m: np.ndarray | None = None) -> Candidate:
    """Solved lights (clustering.AggregateLights, positions on their surfaces, RSM frame) as
    they render: emitted where light_models puts them, shadows (k,) bool as decided."""
    emitted_m = light_models.emitted_m(light_model, lights.positions_m, lights.directions,
                                       lights.area_m2, texel_size_m, clearance_m)
    area = light_model == "AREA"
    radius2 = lights.area_m2 / np.pi if area else np.zeros(lights.count)
    return Candidate(emitted_m, lights.directions, lights.flux_w.sum(axis=1), radius2,
                     np.full(lights.count, area), np.asarray(shadows, dtype=bool))


def gathered_truth(rays: RayCaster, origin_m, positions_m, normals, flux_w, area_m2,
                   texel_size_m: float, receivers: Seen, reach_m: float,
                   seed: int = SEED, sun_direction=None, gather_rays: int = GATHER_RAYS,
                   stratified: bool = False, pixels=None) -> np.ndarray:
    """(m,) W/m², the sun's first bounce at each receiver, gathered. positions_m, normals
    (n, 3) the texels and receivers.positions_m in the RSM's frame (origin_m (3,) m from the
    world's); flux_w (n,) W; area_m2 (n,) m² each texel's surface. sun_direction (3,): look a
    hit point up in the sun's view (projected_texel), else by 3D distance (_lit_texel);
    pixels (pixel_index (n,), image_shape (h, w)) with it: by the sun view's pixel
    (grid_texel)."""
    m = len(receivers)
    if m == 0 or len(positions_m) == 0:
        return np.zeros(m)
    starts = np.repeat(receivers.positions_m, gather_rays, axis=0)
    towards = np.repeat(receivers.normals, gather_rays, axis=0)
    directions = (stratified_rays(receivers.normals, gather_rays, seed) if stratified
                  else bounce.reflected_rays(towards, seed))
    hit, at_m, _ = rays.cast(starts + origin_m + towards * (0.05 * texel_size_m), directions,
                             reach_m)
    exitance = np.zeros(len(starts))
    rows = np.flatnonzero(hit)
    if pixels is not None:
        texel = grid_texel(positions_m, normals, texel_size_m, sun_direction, pixels[0],
                           pixels[1], at_m[rows] - origin_m, directions[rows])
    elif sun_direction is None:
        texel = _lit_texel(positions_m, normals, texel_size_m, at_m[rows] - origin_m,
                           directions[rows])
    else:
        texel = projected_texel(positions_m, normals, texel_size_m, sun_direction,
                                at_m[rows] - origin_m, directions[rows])
    found = texel >= 0
    exitance[rows[found]] = flux_w[texel[found]] / np.maximum(area_m2[texel[found]], 1e-12)
    return exitance.reshape(m, gather_rays).mean(axis=1)


def _lit_texel(positions_m, normals, texel_size_m: float, points_m, directions) -> np.ndarray:
    """(p,) the sunlit texel under each hit point (p, 3), its nearest within the texel's
    footprint on the texel's plane facing the ray, or -1 where none is: a shadowed surface."""
    index = CellIndex(positions_m, texel_size_m)
    best = np.full(len(points_m), -1, dtype=np.int64)
    nearest = np.full(len(points_m), np.inf)
    for offset in NEIGHBOURS:
        rows, at = index.pairs_near(points_m, offset)
        texels = index.order[at]
        apart = points_m[rows] - positions_m[texels]
        depth = np.abs(np.einsum("ij,ij->i", apart, normals[texels]))
        facing = np.einsum("ij,ij->i", normals[texels], directions[rows]) < 0.0
        distance = np.einsum("ij,ij->i", apart, apart)
        fits = facing & (depth < 0.5 * texel_size_m) & (distance < texel_size_m ** 2)
        rows, texels, distance = rows[fits], texels[fits], distance[fits]
        order = np.argsort(distance, kind="stable")[::-1]  # the nearest written last
        rows, texels, distance = rows[order], texels[order], distance[order]
        closer = distance < nearest[rows]
        best[rows[closer]] = texels[closer]
        nearest[rows[closer]] = distance[closer]
    return best


def grid_texel(positions_m, normals, texel_size_m: float, sun_direction, pixel_index,
               image_shape, points_m, directions) -> np.ndarray:
    """(p,) the sunlit texel whose pixel of the sun's view holds each hit point (p, 3), on
    the same plane (within half a texel) and facing the ray; -1 where none is: the
    product's look-up (seen_error.grid_texel, without its hit normals)."""
    texels = seen_error.SunTexels(positions_m, normals, np.zeros(len(positions_m)),
                                  np.zeros(len(positions_m)), np.asarray(sun_direction),
                                  pixel_index, tuple(image_shape), texel_size_m)
    return seen_error.grid_texel(texels, points_m, directions)


def _sun_plane(points_m: np.ndarray, sun_direction) -> np.ndarray:
    """(p, 3) the points' coordinates across the sun's view (the third one 0)."""
    return np.column_stack([seen_error.across_sun(points_m, sun_direction),
                            np.zeros(len(points_m))])


def projected_texel(positions_m, normals, texel_size_m: float, sun_direction, points_m,
                    directions) -> np.ndarray:
    """(p,) the sunlit texel whose footprint in the sun's view holds each hit point (p, 3),
    on the same plane (within half a texel) and facing the ray; -1 where none is."""
    flat_texels = _sun_plane(positions_m, sun_direction)
    index = CellIndex(flat_texels, texel_size_m)
    flat = _sun_plane(points_m, sun_direction)
    best = np.full(len(points_m), -1, dtype=np.int64)
    nearest = np.full(len(points_m), np.inf)
    for offset in NEIGHBOURS[NEIGHBOURS[:, 2] == 0]:
        rows, at = index.pairs_near(flat, offset)
        texels = index.order[at]
        apart = points_m[rows] - positions_m[texels]
        depth = np.abs(np.einsum("ij,ij->i", apart, normals[texels]))
        facing = np.einsum("ij,ij->i", normals[texels], directions[rows]) < 0.0
        across = flat[rows] - flat_texels[texels]
        distance = np.einsum("ij,ij->i", across, across)
        fits = facing & (depth < 0.5 * texel_size_m) & (distance < (0.75 * texel_size_m) ** 2)
        rows, texels, distance = rows[fits], texels[fits], distance[fits]
        order = np.argsort(distance, kind="stable")[::-1]  # the nearest written last
        rows, texels, distance = rows[order], texels[order], distance[order]
        closer = distance < nearest[rows]
        best[rows[closer]] = texels[closer]
        nearest[rows[closer]] = distance[closer]
    return best


def candidate_irradiance(candidate: Candidate, receivers: Seen, visible,
                         texel_size_m: float, seed: int = SEED + 1) -> np.ndarray:
    """(m,) W/m² the candidate's lights give each receiver, shadowed ones with visibility."""
    unshadowed = estimate.irradiance(
        candidate.emitted_m, candidate.directions, candidate.flux_w,
        candidate.radius2_m2 + (NEAR_TEXELS ** 2 - 1.0) * texel_size_m ** 2,
        candidate.lambertian, receivers.positions_m, receivers.normals, texel_size_m)
    through = unshadowed[~candidate.shadows].sum(axis=0)
    shadowed = np.flatnonzero(candidate.shadows)
    if len(shadowed) == 0 or len(receivers) == 0:
        return through
    return through + _visible_part(unshadowed[shadowed], candidate.emitted_m[shadowed],
                                   receivers, visible, texel_size_m, seed)


def _visible_part(unshadowed: np.ndarray, lights_m: np.ndarray, receivers: Seen, visible,
                  texel_size_m: float, seed: int) -> np.ndarray:
    """(m,) per receiver, the light of lights (s, 3) m that reaches it past what stands
    between: unshadowed (s, m) W/m², the TOP_LIGHTS tested each, the rest by TAIL_SAMPLES
    draws in proportion to their light."""
    s, m = unshadowed.shape
    top = min(TOP_LIGHTS, s)
    order = np.argsort(-unshadowed, axis=0, kind="stable")
    head, tail = order[:top], order[top:]
    head_light = np.take_along_axis(unshadowed, head, axis=0)
    receiver = np.broadcast_to(np.arange(m), head.shape)
    rows, lights = [receiver.ravel()], [head.ravel()]
    weights = [head_light.ravel()]
    if len(tail):
        tail_light = np.take_along_axis(unshadowed, tail, axis=0)
        total = tail_light.sum(axis=0)
        cumulative = np.cumsum(tail_light, axis=0)
        targets = (np.arange(TAIL_SAMPLES)[:, None]
                   + np.random.default_rng(seed).random((TAIL_SAMPLES, m))) / TAIL_SAMPLES
        drawn = np.minimum((cumulative[None, :, :] < (targets * total)[:, None, :]).sum(axis=1),
                           len(tail) - 1)  # (TAIL_SAMPLES, m) rows of tail
        rows.append(np.broadcast_to(np.arange(m), drawn.shape).ravel())
        lights.append(np.take_along_axis(tail, drawn, axis=0).ravel())
        weights.append(np.broadcast_to(total / TAIL_SAMPLES, drawn.shape).ravel())
    rows, lights, weights = (np.concatenate(part) for part in (rows, lights, weights))
    useful = weights > 0.0
    rows, lights, weights = rows[useful], lights[useful], weights[useful]
    ends = receivers.positions_m[rows] + receivers.normals[rows] * (0.05 * texel_size_m)
    seen = np.asarray(visible(lights_m[lights], ends), dtype=bool)
    return np.bincount(rows, weights=weights * seen, minlength=m)


def block_error(baked: np.ndarray, reference: np.ndarray, receivers: Seen) -> float:
    """Relative L1 of baked against reference (m,) W/m², over BLOCK x BLOCK grid cells."""
    rows, columns = receivers.grid
    across = -(-columns // BLOCK)
    blocks = ((receivers.cells // columns) // BLOCK) * across + (receivers.cells % columns) \
        // BLOCK
    count = int(-(-rows // BLOCK) * across)
    b = np.bincount(blocks, weights=baked, minlength=count)
    g = np.bincount(blocks, weights=reference, minlength=count)
    total = float(g.sum())
    return float(np.abs(b - g).sum() / total) if total > 0.0 else 0.0
