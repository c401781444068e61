"""The bake's error where the scene's camera looks, with shadows on both sides (issue #33).
NumPy; the rays go through the level's RayCaster. No bpy.

Both sides are judged at the camera's receivers (seen.py), as they render:
  * the truth: the sun's first bounce gathered at each receiver, GATHER_RAYS cosine rays
    stratified over the hemisphere in two independent halves; where a ray's first surface
    is a sunlit texel, that texel's exitance counts (grid_texel finds it by the sun view's
    pixel). Walls, pillars and windows shadow it as they shadow the render. The halves'
    difference is the truth's own noise, taken out of the figure (CameraError);
  * the bake: each light as it is emitted, an area light cut into SPLIT x SPLIT Lambertian
    points over its rectangle, a spot as its 3c^2 - 2c^3 profile; a light without a shadow
    lights through walls, as it will in the render; for the shadowed ones, the TOP_LIGHTS
    that would light a receiver most are tested with a ray each, the rest through
    TAIL_SAMPLES draws in proportion to their light.
The error is the relative L1 over BLOCK x BLOCK cells of the camera's grid (the evaluation's
is over 4 x 4 pixel blocks) of light without the surfaces' albedo, as the evaluation's
Diffuse Indirect and Diffuse Direct passes are; the near field softened by each receiver's
footprint (FOOTPRINT_SHARE). Measured against the evaluation on the suite's ten levels:
docs/levels.md, "The figure where the camera looks, in the product".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import bounce, estimate, landing, light_models
from .rays import RayCaster
from .seen import Seen, shifted

GATHER_RAYS = 128
"""Gather rays per receiver, one per cell of an 11 x 11 grid over the cosine-weighted disk
and 7 more: the figure strays by under a point between seeds on the Cornell box, at half
the cost of 256 (benchmarks/camera_error.py, docs/levels.md)."""
SPLIT = 4
"""An area light is SPLIT x SPLIT points over its rectangle: one point softened by its size
read the Cornell box's area lights 15.4% where 4 x 4 read 9.3% (5.3% measured)."""
TOP_LIGHTS = 24
"""Shadowed lights tested one by one at each receiver, those that would light it most."""
TAIL_SAMPLES = 8
"""Draws that stand for each receiver's other shadowed lights."""
BLOCK = 4
"""Cells of the camera's grid summed together, per side, before comparing."""
NEAR_TEXELS = 2.0
"""Receivers without a footprint soften the near field to this many texels instead."""
HOLDS_NOISE_SHARE = 0.5
"""Where the truth's noise is this share of the raw error or more, the figure says only
"under" the raw error: on the suite's levels every such bake measured under it."""
SHOWN_RATIO = (0.67, 1.33)
"""The range shown round the figure, a factor of 2 wide: on the suite's levels, where the
noise was under HOLDS_NOISE_SHARE, the measured error lay within 0.69-1.30 times the figure
(benchmarks/camera_error.py, docs/levels.md; fitted on those levels, not beyond them)."""
FOOTPRINT_SHARE = 0.5
"""The lights' near field is softened as d² + (FOOTPRINT_SHARE x the receiver's cell width)²
+ the light's own radius² (a spot's 0, an area light's piece's), as the camera's pixels
average it: the hall's thesis lights, one of them 4 cm from a pillar 2.9 m from the camera,
read 52% softened by two texels and 199% so (198% measured). The first value tried."""
SAME_SURFACE_COS = np.cos(np.radians(45.0))
"""A hit is on a texel's surface only where its normal is within this of the texel's."""
DARK_SHARE = 1e-3
"""A view whose bounce light is under this share of the sunlit texels' mean exitance, a
receiver, is judged against that much: the lights that light a windowless room seen from
inside are error however dim the room's truth."""
SEED = 11


@dataclass(frozen=True)
class SunTexels:
    """One sun's sunlit texels as the gather looks them up, in the RSM's frame.

    positions_m, normals : (n, 3); flux_w : (n,) W summed over the channels; exitance_w_m2 :
    (n,) that flux over the texel's surface area; sun_direction : (3,) unit; pixel_index :
    (n,) row-major in image_shape (h, w), each texel's pixel of the sun's view;
    texel_size_m : a texel's edge."""

    positions_m: np.ndarray
    normals: np.ndarray
    flux_w: np.ndarray
    exitance_w_m2: np.ndarray
    sun_direction: np.ndarray
    pixel_index: np.ndarray
    image_shape: tuple[int, int]
    texel_size_m: float


@dataclass(frozen=True)
class Emitted:
    """Lights as they render, in the RSM's frame, each as p points (p = 1 for spots,
    SPLIT * SPLIT over an area light's rectangle): points_m (k, p, 3) m; directions (k, 3);
    flux_w (k,) W summed over the channels, shared by the points; radius2_m2 (k,) m² each
    point's softening; lambertian (k,) bool (area lights), else the spot profile; shadows
    (k,) bool."""

    points_m: np.ndarray
    directions: np.ndarray
    flux_w: np.ndarray
    radius2_m2: np.ndarray
    lambertian: np.ndarray
    shadows: np.ndarray


def as_emitted(lights, shadows: np.ndarray, light_model: str, texel_size_m: float,
               area=None) -> Emitted:
    """Solved lights (clustering.AggregateLights, RSM frame) as they render; area: the area
    lights' rectangles (solve.AreaShape), which are then cut into SPLIT x SPLIT points."""
    clearance = area.clearance_m if area is not None else None
    emitted_m = light_models.emitted_m(light_model, lights.positions_m, lights.directions,
                                       lights.area_m2, texel_size_m, clearance)
    flux = lights.flux_w.sum(axis=1)
    shadows = np.asarray(shadows, dtype=bool)
    if light_model != light_models.AREA or area is None:
        return Emitted(emitted_m[:, None, :], lights.directions, flux, np.zeros(lights.count),
                       np.zeros(lights.count, dtype=bool), shadows)
    across = np.cross(lights.directions, area.edges)
    steps = (np.arange(SPLIT) + 0.5) / SPLIT - 0.5
    a, b = (grid.ravel() for grid in np.meshgrid(steps, steps, indexing="ij"))
    points = (emitted_m[:, None, :]
              + (a[None, :, None] * area.sides_m[:, 0, None, None]) * area.edges[:, None, :]
              + (b[None, :, None] * area.sides_m[:, 1, None, None]) * across[:, None, :])
    piece_m2 = area.sides_m.prod(axis=1) / (SPLIT * SPLIT)
    return Emitted(points, lights.directions, flux, piece_m2 / np.pi,
                   np.ones(lights.count, dtype=bool), shadows)


def stratified_rays(normals: np.ndarray, count: int, seed: int) -> np.ndarray:
    """(m * count, 3) cosine-weighted directions, count per unit normal (m, 3): one in each
    cell of a k x k grid over the cosine-weighted disk (k = floor(sqrt(count)), the rest
    random), each receiver's grid turned by a random angle round its normal."""
    m, k = len(normals), int(np.sqrt(count))
    rng = np.random.default_rng(seed)
    cells = np.arange(k * k)
    u1 = (np.broadcast_to(cells // k, (m, k * k)) + rng.random((m, k * k))) / k
    u2 = (np.broadcast_to(cells % k, (m, k * k)) + rng.random((m, k * k))) / k
    rest = count - k * k
    u1 = np.concatenate([u1, rng.random((m, rest))], axis=1)
    u2 = np.concatenate([u2, rng.random((m, rest))], axis=1) + rng.random((m, 1))
    cos, phi = np.sqrt(u1.ravel()), 2.0 * np.pi * u2.ravel()
    sin = np.sqrt(1.0 - cos * cos)
    local = np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=1)
    return bounce.around(local, np.repeat(np.asarray(normals, np.float64), count, axis=0))


def across_sun(points_m: np.ndarray, sun_direction) -> np.ndarray:
    """(p, 2) the points' coordinates on a plane across the sun's light: texels sit a texel
    apart there however steep their surface."""
    d = np.asarray(sun_direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    return np.stack([points_m @ u, points_m @ np.cross(d, u)], axis=1)


def grid_texel(texels: SunTexels, points_m: np.ndarray, directions: np.ndarray,
               hit_normals: np.ndarray | None = None) -> np.ndarray:
    """(p,) the sunlit texel whose pixel of the sun's view holds each hit point (p, 3), on
    the same plane (within half a texel), facing the ray and, where hit_normals (p, 3) are
    given, turned as the surface hit is (within 45°: the foot of a wall, within half a texel
    of the sunlit ground outside it, is not that ground); -1 where none is: a surface in
    the sun's shadow. The texels' (column, row) are an affine map of where they lie across
    the sun (an orthographic view), fitted here; a hit point's own (column, row) rounds to
    the pixel whose square footprint holds it. (A look-up by the distance to a texel's
    centre took in a band round every sunlit patch: a closed nave's truth 18% too bright.)"""
    height, width = texels.image_shape
    pixel = texels.pixel_index
    grid = np.stack([pixel % width, pixel // width], axis=1).astype(np.float64)
    design = np.column_stack([np.ones(len(grid)), grid])
    fit, *_ = np.linalg.lstsq(design, across_sun(texels.positions_m, texels.sun_direction),
                              rcond=None)  # (3, 2): origin, per column, per row
    at = np.linalg.solve(fit[1:].T, (across_sun(points_m, texels.sun_direction) - fit[0]).T).T
    column, row = np.rint(at[:, 0]).astype(np.int64), np.rint(at[:, 1]).astype(np.int64)
    inside = (column >= 0) & (column < width) & (row >= 0) & (row < height)
    lookup = np.full(height * width, -1, dtype=np.int64)
    lookup[pixel] = np.arange(len(pixel))
    texel = np.full(len(points_m), -1, dtype=np.int64)
    texel[inside] = lookup[row[inside] * width + column[inside]]
    found = np.flatnonzero(texel >= 0)
    apart = points_m[found] - texels.positions_m[texel[found]]
    depth = np.abs(np.einsum("ij,ij->i", apart, texels.normals[texel[found]]))
    facing = np.einsum("ij,ij->i", texels.normals[texel[found]], directions[found]) < 0.0
    keep = facing & (depth < 0.5 * texels.texel_size_m)
    if hit_normals is not None:
        turned = np.abs(np.einsum("ij,ij->i", texels.normals[texel[found]], hit_normals[found]))
        keep &= turned > SAME_SURFACE_COS
    texel[found[~keep]] = -1
    return texel


def _unless_parted(texel: np.ndarray, points_m: np.ndarray, texels: SunTexels, visible) -> None:
    """Sets texel (p,) to -1 where a surface stands between a hit point (p, 3) and its
    texel's centre, both lifted a tenth of a texel off the texel's surface: a pixel of the
    sun's view that straddles a wall holds the sunlit ground outside, not the floor inside
    (visible: landing.visibility_test's test, RSM frame)."""
    found = np.flatnonzero(texel >= 0)
    if len(found) == 0:
        return
    lift = texels.normals[texel[found]] * (0.1 * texels.texel_size_m)
    clear = np.asarray(visible(points_m[found] + lift,
                               texels.positions_m[texel[found]] + lift), dtype=bool)
    texel[found[~clear]] = -1


def gathered_truth(rays: RayCaster, origin_m: np.ndarray, texels: SunTexels, receivers: Seen,
                   reach_m: float, gather_rays: int | None = None,
                   seed: int | None = None) -> np.ndarray:
    """(2, m) W/m², the sun's first bounce at each receiver (receivers in the RSM's frame,
    origin_m (3,) m from the world's), gathered twice, independently, with half of
    gather_rays each (GATHER_RAYS unless given; seed: SEED unless given): their mean is the
    truth, their difference its noise (noise_floor)."""
    gather_rays = GATHER_RAYS if gather_rays is None else gather_rays
    seed = SEED if seed is None else seed
    m, half = len(receivers), max(1, gather_rays // 2)
    if m == 0 or len(texels.positions_m) == 0:
        return np.zeros((2, m))
    directions = np.concatenate([stratified_rays(receivers.normals, half, seed),
                                 stratified_rays(receivers.normals, half, seed + 1)])
    starts = np.tile(np.repeat(receivers.positions_m, half, axis=0), (2, 1))
    towards = np.tile(np.repeat(receivers.normals, half, axis=0), (2, 1))
    hit, at_m, hit_normals = rays.cast(starts + origin_m + towards * (0.05 * texels.texel_size_m),
                                       directions, reach_m)
    rows = np.flatnonzero(hit)
    texel = grid_texel(texels, at_m[rows] - origin_m, directions[rows], hit_normals[rows])
    _unless_parted(texel, at_m[rows] - origin_m, texels, landing.visibility_test(rays, origin_m))
    exitance = np.zeros(len(starts))
    exitance[rows[texel >= 0]] = texels.exitance_w_m2[texel[texel >= 0]]
    return exitance.reshape(2, m, half).mean(axis=2)


def baked_irradiance(lights: Emitted, receivers: Seen, visible, texel_size_m: float,
                     seed: int | None = None) -> np.ndarray:
    """(m,) W/m² the lights give each receiver, shadowed ones with visibility (visible:
    landing.visibility_test's test, RSM frame); seed: SEED + 1 unless given."""
    seed = SEED + 1 if seed is None else seed
    k, parts = lights.points_m.shape[:2]
    if k == 0 or len(receivers) == 0:
        return np.zeros(len(receivers))
    each = np.repeat  # every light's values for each of its points
    if receivers.footprint_m is not None:
        light_m2, kernel_m = lights.radius2_m2, 0.0
        at_receiver_m2 = (FOOTPRINT_SHARE * receivers.footprint_m) ** 2
    else:
        light_m2 = lights.radius2_m2 + (NEAR_TEXELS ** 2 - 1.0) * texel_size_m ** 2
        kernel_m, at_receiver_m2 = texel_size_m, None
    unshadowed = estimate.irradiance(
        lights.points_m.reshape(-1, 3), each(lights.directions, parts, axis=0),
        each(lights.flux_w / parts, parts), each(light_m2, parts),
        each(lights.lambertian, parts), receivers.positions_m, receivers.normals, kernel_m,
        group=each(np.arange(k), parts),
        receiver_soften_m2=at_receiver_m2)  # (k, m), summed over each light's points
    through = unshadowed[~lights.shadows].sum(axis=0)
    shadowed = np.flatnonzero(lights.shadows)
    if len(shadowed) == 0:
        return through
    return through + _visible_part(unshadowed[shadowed], _some(lights, shadowed), receivers,
                                   visible, texel_size_m, seed)


def _some(lights: Emitted, rows: np.ndarray) -> Emitted:
    """The lights of rows (r,) int."""
    return Emitted(*(getattr(lights, name)[rows] for name in
                     ("points_m", "directions", "flux_w", "radius2_m2", "lambertian",
                      "shadows")))


def _visible_part(unshadowed: np.ndarray, lights: Emitted, receivers: Seen, visible,
                  texel_size_m: float, seed: int) -> np.ndarray:
    """(m,) per receiver, the light of lights (s of them) that reaches it past what stands
    between: unshadowed (s, m) W/m². The TOP_LIGHTS that light a receiver most are tested
    each, the rest by TAIL_SAMPLES draws in proportion to their light; each test's ray
    starts at one of its light's points (_drawn_points: an area light's penumbra)."""
    points_m, directions, radius2_m2 = lights.points_m, lights.directions, lights.radius2_m2
    s, m = unshadowed.shape
    top = min(TOP_LIGHTS, s)
    head = (np.argpartition(-unshadowed, top - 1, axis=0)[:top] if top < s
            else np.broadcast_to(np.arange(s)[:, None], (s, m)))
    rows = [np.broadcast_to(np.arange(m), head.shape).ravel()]
    chosen = [head.ravel()]
    weights = [np.take_along_axis(unshadowed, head, axis=0).ravel()]
    if top < s:
        drawn, share = _tail_draws(unshadowed, head, seed)
        rows.append(np.broadcast_to(np.arange(m), drawn.shape).ravel())
        chosen.append(drawn.ravel())
        weights.append(np.broadcast_to(share, drawn.shape).ravel())
    rows, chosen, weights = (np.concatenate(part) for part in (rows, chosen, weights))
    useful = weights > 0.0
    rows, chosen, weights = rows[useful], chosen[useful], weights[useful]
    ends = receivers.positions_m[rows] + receivers.normals[rows] * (0.05 * texel_size_m)
    starts = _drawn_points(points_m[chosen], directions[chosen], radius2_m2[chosen],
                           receivers.positions_m[rows], receivers.normals[rows], seed + 1)
    seen = np.asarray(visible(starts, ends), dtype=bool)
    return np.bincount(rows, weights=weights * seen, minlength=m)


def _drawn_points(points_m: np.ndarray, directions: np.ndarray, radius2_m2: np.ndarray,
                  receivers_m: np.ndarray, normals: np.ndarray, seed: int) -> np.ndarray:
    """(r, 3) m: for each light-receiver pair one of the light's points (r, p, 3), drawn in
    proportion to the Lambertian light that point gives the receiver (receivers_m, normals
    (r, 3); directions (r, 3) the lights' axes, radius2_m2 (r,) their softening), so that
    the point's visibility is an unbiased draw of the light's. One point: itself."""
    if points_m.shape[1] == 1:
        return points_m[:, 0]
    apart = receivers_m[:, None, :] - points_m  # (r, p, 3), light to receiver
    leaving = np.maximum(np.einsum("rpi,ri->rp", apart, directions), 0.0)
    arriving = np.maximum(-np.einsum("rpi,ri->rp", apart, normals), 0.0)
    weight = leaving * arriving / (np.einsum("rpi,rpi->rp", apart, apart)
                                   + radius2_m2[:, None]) ** 2
    weight[weight.sum(axis=1) <= 0.0] = 1.0  # no point lights it: any point
    running = np.cumsum(weight, axis=1)
    target = np.random.default_rng(seed).random(len(points_m)) * running[:, -1]
    chosen = np.minimum((running < target[:, None]).sum(axis=1), points_m.shape[1] - 1)
    return points_m[np.arange(len(points_m)), chosen]


def _tail_draws(unshadowed: np.ndarray, head: np.ndarray, seed: int):
    """(drawn (TAIL_SAMPLES, m) light indices, share (m,) W/m² each draw stands for): per
    receiver, draws among the lights outside head (top, m) in proportion to their light,
    stratified. Every column's running sum, scaled to 0..1 and offset by its column index,
    makes one ascending sequence, so one searchsorted draws for all receivers."""
    s, m = unshadowed.shape
    tail = unshadowed.copy()
    np.put_along_axis(tail, head, 0.0, axis=0)
    total = tail.sum(axis=0)
    running = np.cumsum(tail, axis=0) / np.maximum(total, 1e-300)
    sequence = (running + np.arange(m)).T.ravel()  # column by column
    draws = TAIL_SAMPLES
    targets = (np.arange(draws)[:, None]
               + np.random.default_rng(seed).random((draws, m))) / draws
    at = np.searchsorted(sequence, (targets + np.arange(m)).ravel(), side="right")
    drawn = np.clip(at.reshape(draws, m) - np.arange(m) * s, 0, s - 1)
    return drawn, total / draws


def _blocks(values: np.ndarray, receivers: Seen) -> np.ndarray:
    """(..., blocks) values (..., m) summed over BLOCK x BLOCK cells of the camera's grid."""
    rows, columns = receivers.grid
    across = -(-columns // BLOCK)
    block = ((receivers.cells // columns) // BLOCK) * across + (receivers.cells % columns) \
        // BLOCK
    count = int(-(-rows // BLOCK) * across)
    values = np.atleast_2d(values)
    return np.stack([np.bincount(block, weights=row, minlength=count) for row in values])


def block_error(baked: np.ndarray, reference: np.ndarray, receivers: Seen,
                dark_w_m2: float = 0.0) -> float:
    """Relative L1 of baked against reference (m,) W/m², over BLOCK x BLOCK grid cells,
    against at least dark_w_m2 a receiver (a view that sees no bounce: what its lights
    throw there is error against that much)."""
    b, g = _blocks(baked, receivers)[0], _blocks(reference, receivers)[0]
    total = max(float(g.sum()), dark_w_m2 * len(receivers))
    return float(np.abs(b - g).sum() / total) if total > 0.0 else 0.0


def noise_floor(halves: np.ndarray, receivers: Seen, dark_w_m2: float = 0.0) -> float:
    """The truth's own relative L1 over the blocks, from its two halves (2, m): a block's
    mean strays from its expectation by half the halves' difference, in the mean."""
    blocks = _blocks(halves, receivers)
    total = max(float(blocks.mean(axis=0).sum()), dark_w_m2 * len(receivers))
    return float(np.abs(blocks[0] - blocks[1]).sum() / 2.0 / total) if total > 0.0 else 0.0


def without_noise(raw: float, noise: float) -> float:
    """raw error with noise taken out in quadrature: sqrt(raw² - noise²), 0 at least (a
    bake's own error and the truth's noise add roughly so, being independent)."""
    return float(np.sqrt(max(raw * raw - noise * noise, 0.0)))


def shown_range(raw: float, noise: float) -> tuple[float, float]:
    """[low, high], the error the bake shows for a raw error and the truth's noise: the
    figure without the noise times SHOWN_RATIO, or, where the noise is HOLDS_NOISE_SHARE of
    the raw error or more, (0, the larger of raw and that range's top): the figure is then
    mostly noise, and only says that the error is under it."""
    if raw <= 0.0:
        return 0.0, 0.0
    error = without_noise(raw, noise)
    if noise >= HOLDS_NOISE_SHARE * raw:
        return 0.0, max(raw, error * SHOWN_RATIO[1])
    return error * SHOWN_RATIO[0], error * SHOWN_RATIO[1]


@dataclass(frozen=True)
class CameraError:
    """One sun's error where the camera looks: raw, the baked lights' relative L1 against
    the gathered truth; noise, the truth's own (noise_floor); error, raw with the noise taken
    out in quadrature (sqrt(raw² - noise²), 0 at least): noise alone reads as error."""

    error: float
    raw: float
    noise: float

    @property
    def shown(self) -> tuple[float, float]:
        """shown_range of raw and noise."""
        return shown_range(self.raw, self.noise)


def sun_texels(rsm) -> SunTexels | None:
    """The RSM's sunlit texels for the gather (its frame), or None where the capture kept no
    pixel of the sun's view for them (the gather cannot look hit points up then)."""
    if rsm.pixel_index is None or rsm.image_shape is None or not rsm.texel_count:
        return None
    flux_w = rsm.flux_w.sum(axis=1)
    exitance = flux_w / np.maximum(rsm.surface_area_m2, 1e-12)
    return SunTexels(rsm.positions_m - rsm.origin_m, rsm.normals, flux_w, exitance,
                     np.asarray(rsm.sun_direction, np.float64), rsm.pixel_index,
                     tuple(rsm.image_shape), rsm.texel_size_m)


def camera_error(rays: RayCaster, seen_world: Seen | None, rsm, reach_m: float, lights,
                 shadows: np.ndarray, light_model: str, area, visible) -> CameraError | None:
    """The relative error of one sun's solved lights where the camera looks (seen_world:
    the camera's receivers in world space), or None without a camera view or texels to
    look up. visible: landing.visibility_test in the RSM's frame."""
    texels = sun_texels(rsm)
    if seen_world is None or not len(seen_world) or texels is None:
        return None
    receivers = shifted(seen_world, rsm.origin_m)
    halves = gathered_truth(rays, rsm.origin_m, texels, receivers, reach_m)
    baked = baked_irradiance(as_emitted(lights, shadows, light_model, rsm.texel_size_m, area),
                             receivers, visible, rsm.texel_size_m)
    dark_w_m2 = DARK_SHARE * float(np.average(texels.exitance_w_m2, weights=texels.flux_w))
    raw = block_error(baked, halves.mean(axis=0), receivers, dark_w_m2)
    noise = noise_floor(halves, receivers, dark_w_m2)
    return CameraError(without_noise(raw, noise), raw, noise)
