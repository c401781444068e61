"""A bake's error against one Lambertian light per texel, estimated in NumPy (no rendering,
no visibility).

Receivers are where the bounce light lands: the hits of rays that leave the lit texels as
their reflected light does (landing_rays; the bake casts them in the scene, landing.py). Their
density follows the light they receive, so a surface counts in proportion to the bounce
light on it, and light that escapes to the sky (a roof's) lands on no receiver and steers
nothing. Without a scene, or when too few rays land, the receivers are a fixed sample of the
lit texels themselves (receivers).

Each light gives a receiver the irradiance of a point emitter of flux Phi with a profile:
    E = Phi / pi * profile(cos_e) * cos_r / (d^2 + r^2 + t^2)
where r is the light's own radius (0 for a plain spot) and t the texel size, which keeps the
near field finite the way a texel-sized emitter does. The reported reference is one Lambertian
emitter per texel (LAMBERTIAN). A cluster's difference vector is
its light's irradiance at every receiver minus its texels' (a hash-chosen sample of at most
SAMPLES_PER_CLUSTER texels carrying the cluster's flux); the estimated error is
    sum_r |sum_c diff_c(r)| / sum_r E_reference(r),
the relative L1 of the whole bake at the receivers, comparable with the harness's figure
without its shadows. The reported (held-out) figure counts every texel within NEAR_TEXELS of
a receiver and samples each cluster's texels beyond, and sums its reference from the same
texels (held_out.py). Everything depends on the texels as a set (hash order, not input
order), so shuffling the RSM changes it only by float rounding.

Figures (the estimate against renders, other receiver weightings): docs/adaptive.md,
"The self-estimate".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import bounce, light_models

RECEIVERS = 1024
"""Receivers that steer the adaptive splits (more: better splits, proportionally slower:
on the Cornell box at RSM 256, 512 / 2048 gave 3.9% / 2.9% held-out estimate)."""
HELD_OUT_RECEIVERS = 1024
"""Receivers of the reported estimate, disjoint from those that steered."""
LANDING_SEED, HELD_OUT_SEED = 11, 12
"""Ray seeds of the steering and of the held-out (reported) landing receivers."""
MIN_LANDED = 64
"""Fewer landed rays than this (an open level whose light all escapes): texel receivers."""
LAMBERTIAN = light_models.AREA
"""The reported estimate's reference: one Lambertian emitter per texel, just off it (what one
area light per texel emits), which measured far nearer the ground truth than one spot per
texel (outdoor, RSM 96: 8.3 % against 24.6 %). Against it the estimate tracked the measured
error of adaptive area-light bakes (disks then; estimated 15.9 / 9.5 / 11.1 %, measured
9.4 / 6.3 / 10.9 % on the interior, Cornell box, outdoor blocks); against one spot per texel
it had said 39.3 / 11.4 / 19.5 %. The splits steer towards one light per texel of the bake's
own model (refine.adaptive_label_steps): what that model can reach."""


def _reference_rows(positions_m, normals, texel_size_m: float, reference: str):
    """(positions (s, 3) m, lambertian (s,) bool) of one light per texel of model
    `reference`: a Lambertian point just off the texel (AREA) or a plain spot one texel off
    (SPOT)."""
    offset = light_models.AREA_OFFSET_TEXELS if reference == LAMBERTIAN else 1.0
    return (positions_m + normals * (texel_size_m * offset),
            np.full(len(positions_m), reference == LAMBERTIAN))


SAMPLES_PER_CLUSTER = 64
"""Texels that stand for a cluster while the adaptive splits are steered."""
REFERENCE_SAMPLES = 16384
"""Texels that carry the steering reference (the error an error target stops at)."""
NEAR_TEXELS = 8.0
"""In the reported estimate, every texel within this many texel edges of a receiver is
counted with its own light (held_out.py). Near a receiver a light per texel changes as 1 / d²,
and a few scaled samples there are noise; farther it is smooth."""
FAR_SHARE = 1.0 / 32.0
HELD_OUT_SAMPLES = 16
"""Beyond NEAR_TEXELS a cluster's texels are its first max(HELD_OUT_SAMPLES, FAR_SHARE x its
texel count) in key order (all, if it has fewer), scaled to their flux. Against every texel
counted, on seven levels at RSM 128 and 256 and three modes, the figure is within 1.1 points;
the first 64 texels of each cluster with a 16,384-texel reference were up to 3.2 points off
(docs/adaptive.md, "How the estimate samples the texels")."""
_CHUNK_ELEMENTS = 16_384
"""Rows x receivers per kernel step. The kernel is bound by memory traffic: its four work
arrays (128 kB each at this size, allocated once per call) stay in the CPU's caches. Chunks of
65,536 elements whose arrays were allocated anew at every step took 1.3 times as long
(benchmarks/adaptive_clustering.py times whole bakes)."""


HASH_GRID_M = 2.0 ** -26
"""position_hash rounds positions to this grid (15 nm): finer than the texels of a
millimetre model at RSM 1024 lie apart (1 µm), coarser than the rounding of positions shifted
back from 40 km (7e-12 m), which a key then sees once in 2,000 such coordinates."""


def position_hash(positions_m: np.ndarray) -> np.ndarray:
    """(n,) uint64 pseudo-random key of each position (n, 3) m: an order-independent way to
    pick samples. Positions are first rounded to HASH_GRID_M, so that a level far from the
    origin, whose texels come back from the render origin with their last bits rounded
    (7e-12 m at 40 km), keeps its keys: one texel's key changed moves it in the key
    order and with it every stratified pick between its two places."""
    grid = np.round(np.asarray(positions_m, dtype=np.float64) / HASH_GRID_M)
    bits = np.ascontiguousarray(grid.astype(np.int64)).view(np.uint64)
    with np.errstate(over="ignore"):
        key = (bits[:, 0] * np.uint64(0x9E3779B97F4A7C15)) ^ (bits[:, 1] * np.uint64(0xC2B2AE3D27D4EB4F))
        key ^= bits[:, 2] * np.uint64(0x165667B19E3779F9)
        key ^= key >> np.uint64(31)
        key *= np.uint64(0xBF58476D1CE4E5B9)
        key ^= key >> np.uint64(29)
    return key


def receivers(positions_m: np.ndarray, normals: np.ndarray, key: np.ndarray,
              count: int | None = None, held_out: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Receiver positions (m, 3) m and normals (m, 3): the `count` texels of smallest key,
    or with held_out those of largest key: a disjoint set (for count <= n/2) that reports the
    error of lights which the first set steered, so the figure is not fitted to its own
    receivers."""
    if count is None:
        count = HELD_OUT_RECEIVERS if held_out else RECEIVERS
    ranked = np.argsort(key, kind="stable")
    chosen = ranked[::-1][:count] if held_out else ranked[:count]
    return positions_m[chosen], normals[chosen]


@dataclass(frozen=True)
class Landing:
    """Receivers where the bounce light lands (landing.landing_receivers), in the texels' frame.

    positions_m, normals : (m, 3) m and unit, facing the light that landed there;
    sources : (m,) int64 the texel whose ray landed there;
    visible : None, or a test (from_m (r, 3), to_m (r, 3)) -> (r,) bool of whether nothing
        stands between each pair of points (the bake's ray casts): then a light that cannot
        see where its texels' light lands is dimmed by that share in the estimate.
    """

    positions_m: np.ndarray
    normals: np.ndarray
    sources: np.ndarray
    visible: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.positions_m)


def key_order(positions_m: np.ndarray, key: np.ndarray) -> np.ndarray:
    """(n,) int64: the texels (n, 3) m in position_hash `key` (n,) order, positions breaking
    the ties (keys can collide on a regular grid)."""
    order = np.argsort(key, kind="stable")
    if not np.any(np.diff(key[order]) == 0):
        return order
    # Keys collide (texels that share a position to HASH_GRID_M, or a regular grid's hash
    # collisions): the positions say which comes first, whatever the texels' order.
    positions_m = np.asarray(positions_m, dtype=np.float64)
    return np.lexsort((positions_m[:, 2], positions_m[:, 1], positions_m[:, 0], key))


def landing_rays(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                 key: np.ndarray, count: int, seed: int, lift_m: float = 0.0,
                 order: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`count` rays (origins (count, 3) m, unit directions (count, 3), the texel of each
    (count,) int64) distributed as the
    light the texels reflect: texels in proportion to their flux (stratified along the texels
    in key order, so a shuffled RSM gives the same rays), directions cosine-weighted about
    their normals. flux_w : (n,) W (channel sum); key : (n,) position_hash; lift_m : origins
    start this far off their texel along its normal; order : key_order(positions_m, key),
    where the caller has it already (a sort of every texel: rays cast in several rounds
    sort once)."""
    flux_w = np.asarray(flux_w, dtype=np.float64)
    if len(flux_w) == 0 or not flux_w.sum() > 0.0 or count < 1:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    positions_m = np.asarray(positions_m, dtype=np.float64)
    if order is None:
        order = key_order(positions_m, key)
    cumulative = np.cumsum(flux_w[order])
    rng = np.random.default_rng(seed)
    targets = (np.arange(count) + rng.random(count)) / count * cumulative[-1]
    picked = order[np.minimum(np.searchsorted(cumulative, targets, side="right"),
                              len(order) - 1)]
    picked_normals = np.asarray(normals, dtype=np.float64)[picked]
    return (positions_m[picked] + picked_normals * lift_m,
            bounce.reflected_rays(picked_normals, seed), picked)


def _receiver_terms(receiver_m: np.ndarray, receiver_normal: np.ndarray):
    """Receiver columns of the kernel's three products: (5, m) [1, |q|², q], (4, m) [q, 1],
    (4, m) [n, -n.q], so that each of d², the light's and the receiver's cosines (before
    dividing by d) is one matrix product against the rows' own columns (_row_terms)."""
    m = len(receiver_m)
    return (np.vstack([np.ones(m), np.einsum("ij,ij->i", receiver_m, receiver_m), receiver_m.T]),
            np.vstack([receiver_m.T, np.ones(m)]),
            np.vstack([receiver_normal.T, -np.einsum("ij,ij->i", receiver_normal, receiver_m)]))


def _row_terms(light_m: np.ndarray, direction: np.ndarray):
    """Row columns matching _receiver_terms: (s, 5) [|p|², 1, -2p], (s, 4) [a, -a.p],
    (s, 4) [p, 1] for lights at p (s, 3) with axes a (s, 3)."""
    ones = np.ones((len(light_m), 1))
    return (np.hstack([np.einsum("ij,ij->i", light_m, light_m)[:, None], ones, -2.0 * light_m]),
            np.hstack([direction, -np.einsum("ij,ij->i", direction, light_m)[:, None]]),
            np.hstack([light_m, ones]))


def _profile(rows, part: slice, soften_m2: np.ndarray, lambertian: bool, columns,
             work: np.ndarray, receiver_soften_m2: np.ndarray | None = None) -> np.ndarray:
    """(s, m) profile(c) cos_r / (d² + soften) of the rows `part` of _row_terms `rows` at the
    receivers of _receiver_terms `columns`: irradiance x pi / flux, in work (4, >= s, m);
    soften is the light's soften_m2 (s,), plus receiver_soften_m2 (m,) where given.
    Products, not an (s, m, 3) array: positions are level-local, so d² = |p|² + |q|² - 2 p.q
    loses nothing that matters against the texel size squared. Lambertian:
    c cos_r = max(a.(q-p), 0) max(n.(p-q), 0) / d²; a spot's 3c² - 2c³ needs c itself
    (clipped to 1 against rounding)."""
    count = len(rows[0][part])
    d2, out, cos_r, spare = (array[:count] for array in work)
    np.matmul(rows[0][part], columns[0], out=d2)
    np.matmul(rows[1][part], columns[1], out=out)
    np.matmul(rows[2][part], columns[2], out=cos_r)
    np.maximum(d2, 1e-30, out=d2)
    np.maximum(out, 0.0, out=out)
    np.maximum(cos_r, 0.0, out=cos_r)
    if lambertian:
        out *= cos_r
        np.add(d2, soften_m2[part, None], out=cos_r)
        if receiver_soften_m2 is not None:
            cos_r += receiver_soften_m2[None, :]
        cos_r *= d2
        out /= cos_r
        return out
    np.sqrt(d2, out=spare)
    out /= spare
    np.minimum(out, 1.0, out=out)
    cos_r /= spare
    np.multiply(out, -2.0, out=spare)
    spare += 3.0
    spare *= out
    spare *= out
    spare *= cos_r
    d2 += soften_m2[part, None]
    if receiver_soften_m2 is not None:
        d2 += receiver_soften_m2[None, :]
    spare /= d2
    return spare


def irradiance(light_m: np.ndarray, direction: np.ndarray, flux_w: np.ndarray,
               radius2_m2: np.ndarray, lambertian: np.ndarray, receiver_m: np.ndarray,
               receiver_normal: np.ndarray, texel_size_m: float,
               group: np.ndarray | None = None,
               receiver_soften_m2: np.ndarray | None = None) -> np.ndarray:
    """Irradiance (s, m) W/m² at m receivers from s lights, or with `group` (s,) int64
    ascending the sum over each group's lights, (group[-1] + 1, m). receiver_soften_m2 :
    (m,) m², or None, added to d² at each receiver as the light's radius² is.

    light_m, direction : (s, 3) position m and unit axis; flux_w : (s,) W (one channel or a
    sum); radius2_m2 : (s,) the light's radius squared; lambertian : (s,) bool, profile c
    (else the spot's 3c^2 - 2c^3). receiver_m, receiver_normal : (m, 3). Computed in chunks
    of _CHUNK_ELEMENTS, each group's sum as one matrix product of its chunk.
    """
    m = len(receiver_m)
    columns = _receiver_terms(np.asarray(receiver_m, dtype=np.float64),
                              np.asarray(receiver_normal, dtype=np.float64))
    lambertian = np.asarray(lambertian, dtype=bool)
    groups = len(light_m) if group is None else (int(group[-1]) + 1 if len(group) else 0)
    out = np.zeros((groups, m))
    step = max(1, _CHUNK_ELEMENTS // max(m, 1))
    work = np.empty((4, min(step, len(light_m)), m))
    for kind in (True, False):
        chosen = np.flatnonzero(lambertian == kind)
        if len(chosen) == 0:
            continue
        rows = _row_terms(light_m[chosen], direction[chosen])
        weight = flux_w[chosen] / np.pi
        soften = radius2_m2[chosen] + texel_size_m ** 2
        for start in range(0, len(chosen), step):
            part = slice(start, start + step)
            profile = _profile(rows, part, soften, kind, columns, work, receiver_soften_m2)
            if group is None:
                out[chosen[part]] = weight[part, None] * profile
                continue
            member = group[chosen[part]]
            first = int(member[0])
            summing = np.zeros((int(member[-1]) - first + 1, len(member)))
            summing[member - first, np.arange(len(member))] = weight[part]
            out[first:first + len(summing)] += summing @ profile
    return out


def reference_irradiance(positions_m, normals, flux_w, key, rx_m, rx_n, texel_size_m,
                         samples: int | None = None,
                         reference: str = LAMBERTIAN) -> np.ndarray:
    """One light per texel of model `reference` (_reference_rows): irradiance at the
    receivers (m,) W/m², from at most `samples` (None: REFERENCE_SAMPLES) hash-chosen texels
    carrying the whole flux. flux_w : (n,) W."""
    chosen = np.argsort(key, kind="stable")[:REFERENCE_SAMPLES if samples is None else samples]
    scale = flux_w.sum() / max(flux_w[chosen].sum(), 1e-300)
    rows_m, rows_lambertian = _reference_rows(positions_m[chosen], normals[chosen], texel_size_m,
                                        reference)
    return irradiance(rows_m, normals[chosen], flux_w[chosen] * scale, np.zeros(len(chosen)),
                      rows_lambertian, rx_m, rx_n, texel_size_m,
                      group=np.zeros(len(chosen), dtype=np.int64))[0]


def samples(members: np.ndarray, starts: np.ndarray, flux_w: np.ndarray,
            per_cluster=None):
    """The texels that stand for each cluster: (sampled members (s,), their group (s,)
    ascending, scale (k,) = cluster flux / sampled flux, cluster flux (k,) W): the first
    per_cluster (an int or (k,) ints; None: SAMPLES_PER_CLUSTER) of each group. members,
    starts as in cluster_differences."""
    k = len(starts)
    counts = np.diff(np.append(starts, len(members)))
    group = np.repeat(np.arange(k), counts)
    within = np.arange(len(members)) - np.repeat(starts, counts)
    limit = SAMPLES_PER_CLUSTER if per_cluster is None else per_cluster
    sampled = within < (np.repeat(limit, counts) if np.ndim(limit) else limit)
    s_members, s_group = members[sampled], group[sampled]
    cluster_flux = np.bincount(group, weights=flux_w[members], minlength=k)
    sample_flux = np.bincount(s_group, weights=flux_w[s_members], minlength=k)
    return (s_members, s_group, cluster_flux / np.where(sample_flux > 0, sample_flux, 1.0),
            cluster_flux)


RECTANGLE_POINTS = 4
"""An area light whose rectangle is known is RECTANGLE_POINTS x RECTANGLE_POINTS Lambertian
points, one per cell of its rectangle. One point softened by the radius of a disk of its area
put its light too close to its centre: at the receivers the estimate's area lights gave 0.63-0.89
of the reference's energy where renders showed 0.85-1.13 (docs/adaptive.md, "The self-estimate")."""


def rectangle_irradiance(centre_m: np.ndarray, direction: np.ndarray, edges: np.ndarray,
                         sides_m: np.ndarray, flux_w: np.ndarray, rx_m, rx_n,
                         texel_size_m: float) -> np.ndarray:
    """(k, m) W/m² of k rectangular Lambertian emitters at the receivers: centre_m (k, 3) m
    where each is emitted, direction (k, 3) its unit axis, edges (k, 3) unit along its first
    side, sides_m (k, 2) m, flux_w (k,) W. Each cell of the RECTANGLE_POINTS² is a point at
    its centre with its share of the flux, softened by the radius of a disk of its area."""
    cells = RECTANGLE_POINTS ** 2
    k = len(centre_m)
    step = (np.arange(RECTANGLE_POINTS) + 0.5) / RECTANGLE_POINTS - 0.5
    along, across = (grid.ravel() for grid in np.meshgrid(step, step, indexing="ij"))
    points_m = (centre_m[:, None, :]
                + edges[:, None, :] * (sides_m[:, 0, None, None] * along[None, :, None])
                + np.cross(direction, edges)[:, None, :]
                * (sides_m[:, 1, None, None] * across[None, :, None])).reshape(-1, 3)
    cell_m2 = np.repeat(sides_m[:, 0] * sides_m[:, 1] / cells, cells)
    return irradiance(points_m, np.repeat(direction, cells, axis=0),
                      np.repeat(flux_w / cells, cells), cell_m2 / np.pi,
                      np.ones(len(points_m), dtype=bool), rx_m, rx_n, texel_size_m,
                      group=np.repeat(np.arange(k), cells))


def light_irradiance(light_m: np.ndarray, direction: np.ndarray, flux_w: np.ndarray,
                     model: str, area_m2: np.ndarray, texel_size_m: float, rx_m,
                     rx_n, rectangles=None) -> np.ndarray:
    """(k, m) W/m² of each cluster's light of `model` at the receivers: light_m, direction
    (k, 3) on its surface, before the model's offset; flux_w (k,) W; area_m2 (k,).
    rectangles : for AREA, the lights' (clearance (k,) m, edges (k, 3), sides (k, 2) m) as
    emitted (solve.AreaShape), or None: then each is a point softened by its area."""
    offset_m, size_m = light_models.geometry(model, area_m2, texel_size_m)
    is_area = model == light_models.AREA
    if is_area and rectangles is not None:
        clearance_m, edges, sides_m = rectangles
        return rectangle_irradiance(light_m + direction * (offset_m + clearance_m)[:, None],
                                    direction, edges, sides_m, flux_w, rx_m, rx_n,
                                    texel_size_m)
    # A spot's size is its radius; an area light's near field is softened by the radius of
    # a disk of its area.
    radius_m = light_models.equal_area_radius_m(area_m2) if is_area else size_m
    return irradiance(light_m + direction * offset_m[:, None], direction, flux_w,
                      radius_m ** 2, np.full(len(light_m), is_area), rx_m, rx_n, texel_size_m)


def texel_sums(texels: np.ndarray, slot: np.ndarray, positions_m, normals, flux_w, rx_m,
               rx_n, texel_size_m: float, reference: str = LAMBERTIAN) -> np.ndarray:
    """(slot[-1] + 1, m) W/m²: per slot, the irradiance of its texels (s,), each one light of
    model `reference` with its own flux, at the receivers. slot : (s,) ascending."""
    rows_m, lambertian = _reference_rows(positions_m[texels], normals[texels], texel_size_m,
                                         reference)
    return irradiance(rows_m, normals[texels], flux_w[texels], np.zeros(len(texels)),
                      lambertian, rx_m, rx_n, texel_size_m, group=slot)


def cluster_differences(members: np.ndarray, starts: np.ndarray, light_m: np.ndarray,
                        direction: np.ndarray, positions_m, normals, flux_w, key, rx_m, rx_n,
                        model: str, area_m2: np.ndarray, texel_size_m: float,
                        reference: str = LAMBERTIAN,
                        visibility: np.ndarray | None = None, rectangles=None) -> np.ndarray:
    """Difference vectors (k, m) W/m²: cluster light minus its texels (each one light of
    model `reference`; the samples that stand for them, scaled to the cluster's flux) at
    the receivers. visibility : (k,) share of each cluster's light that gets out
    (cluster_visibility), None for all of it. rectangles : as in light_irradiance.

    members : texel indices grouped by cluster, each group in ascending key order;
    starts : (k,) where each group begins. light_m, direction : (k, 3) the emitted light's
    position (on its surface, before the model's offset) and axis; area_m2 : (k,).
    flux_w : (n,) W per texel (channel sum).
    """
    s_members, s_group, scale, cluster_flux = samples(members, starts, flux_w)
    light_flux = cluster_flux if visibility is None else cluster_flux * visibility
    return (light_irradiance(light_m, direction, light_flux, model, area_m2, texel_size_m,
                             rx_m, rx_n, rectangles)
            - scale[:, None] * texel_sums(s_members, s_group, positions_m, normals, flux_w,
                                          rx_m, rx_n, texel_size_m, reference))


def cluster_of(members: np.ndarray, starts: np.ndarray, texel_count: int) -> np.ndarray:
    """(texel_count,) int64: each texel's group, -1 for texels in none. members, starts :
    texel indices grouped by cluster and where each group begins."""
    index = np.full(texel_count, -1, dtype=np.int64)
    index[members] = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(members))))
    return index


def cluster_visibility(landing: Landing, members: np.ndarray, starts: np.ndarray,
                       light_m: np.ndarray, texel_count: int) -> np.ndarray | None:
    """(k,) per cluster, the share of the receivers its texels' rays landed on that its light
    sees (1 where none landed), or None without a visibility test.

    members, starts : texel indices grouped by cluster; light_m : (k, 3) m where each
    cluster's light is emitted; texel_count : n, the number of texels."""
    if landing.visible is None:
        return None
    k = len(starts)
    owner = cluster_of(members, starts, texel_count)[landing.sources]
    used = owner >= 0
    if not used.any():
        return np.ones(k)
    seen = np.asarray(landing.visible(light_m[owner[used]], landing.positions_m[used]),
                      dtype=np.float64)
    landed = np.bincount(owner[used], minlength=k)
    return np.where(landed > 0, np.bincount(owner[used], weights=seen, minlength=k)
                    / np.maximum(landed, 1), 1.0)


def relative_error(total_difference: np.ndarray, reference: np.ndarray) -> float:
    """sum |difference| / sum reference over the receivers (0 when nothing is lit there)."""
    denominator = float(reference.sum())
    return float(np.abs(total_difference).sum() / denominator) if denominator > 0 else 0.0


SHOWN_RANGE = {light_models.SPOT: (0.25, 1.25), light_models.AREA: (0.25, 2.0)}
"""What a bake shows of its estimate e: the range from low x e to high x e + RANGE_POINTS, by
light model. Against renders (benchmarks/estimate_truth.py, docs/adaptive.md "The
self-estimate": five levels, RSM 48-128, the hall apart) the measured error of spot bakes lay
between 0.29 and 1.23 times the estimate (it overstates the window-lit room most), of
area-light bakes between 0.27 and 2.13 (the lowest where the error was the truth's own
noise); a lone figure was off by up to 3.7 times there, and by 8 in the hall, whose camera
sees the small share of the bounce light that comes in through its windows."""
RANGE_POINTS = 0.03
"""Added to the range's top: below 6 % the truth's and the lights' render noise is a few
points of error on its own."""


def shown_range(estimated: float, model: str) -> tuple[float, float]:
    """(low, high) fractions: the range a bake of light model `model` shows for its
    estimated error `estimated` (SHOWN_RANGE)."""
    low, high = SHOWN_RANGE[light_models.check(model)]
    return estimated * low, estimated * high + RANGE_POINTS


def range_text(low: float, high: float) -> str:
    """'4–16%': a shown range in whole percent."""
    return f"{100.0 * low:.0f}–{100.0 * high:.0f}%"
