"""Error-driven clustering: spend a light budget where the estimated error is largest.

Pure NumPy, no bpy. An adaptive bake starts from one cluster per dominant normal axis and,
round by round, splits in two the clusters whose estimated error against one light per texel
(estimate.py, at the receivers where the bounce light lands when the bake gives them) is
largest, until the budget is spent or the error reaches a target: the lights go where one light
per cluster is furthest from the reference. Each light sits on its cluster's texel nearest the
cluster's mean (anchored), so it lies on a lit surface, never inside geometry as a mean can;
area lights are then shaped and placed by area_lights.py. Groups are ordered, ties broken and
labels numbered by a hash of each texel's position, so a shuffled RSM gives the same lights up
to float rounding; a light carries exactly its texels' flux (clustering.aggregate).
estimated_error reports on a bake's lights at receivers that did not steer the splits.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from . import estimate, held_out, light_models
from .area_lights import area_placement
from .clustering import AggregateLights
from .decisions import Decision
from .grid_clustering import facing
from .rsm import COARSE_RESOLUTION

INITIAL_CLUSTERS = 6
"""Clusters an adaptive run starts from: one per dominant normal axis and sign."""

SPLIT_SHARE = 0.25
"""At most this share of the lights split in one round: the errors are re-estimated between
rounds, so the budget goes where the error still is."""

DEFAULT_BUDGET_SHARE = 0.02
"""Without a light budget, the adaptive mode spends 2% of the texels a capture of
BUDGET_RESOLUTION texels would have (default_budget)."""

BUDGET_RESOLUTION = COARSE_RESOLUTION
"""The capture size whose texels set the default budget: a finer capture of the same level
gets as many lights, placed from finer texels (issue #35: 2% of the texels made 5,930 lights
of an open courtyard at RSM 1024, over EEVEE's 4,096), and a coarser one 2% of its own."""

OUTSIDE_WEIGHT = 1.0
"""An area light's split priority is its estimated error times 1 + this x the share of its
cluster's flux outside its rectangle (_Texels.outside_share). The estimate takes each light
as a point with a radius, blind to whether its rectangle covers its texels; a cluster that
wraps round a building or runs along a curved wall is no rectangle, and its texels beyond the
rectangle's edge light what is next to them from the wrong place. Figures:
docs/adaptive.md."""

_ESTIMATE_MAX_CLUSTERS = 20000
_DIFFERENCE_ELEMENTS = 20_000_000
"""Bound on the adaptive mode's difference vectors (lights x receivers, float64: 160 MB): a
large budget steers with fewer receivers."""


def default_budget(texel_count: int, resolution: int) -> int:
    """Lights an adaptive bake spends without a budget set: DEFAULT_BUDGET_SHARE of the lit
    texels of a capture at `resolution` (the longer side, texels), scaled to what a capture
    at BUDGET_RESOLUTION holds of the same frame where it is finer. At most 1,311 lights a
    sun (a 256 x 256 capture lit all over)."""
    scale = min(1.0, (BUDGET_RESOLUTION / max(int(resolution), 1)) ** 2)
    return max(1, int(np.ceil(DEFAULT_BUDGET_SHARE * texel_count * scale)))


class _Texels:
    """The texels with what every step needs: scalar flux (n,) W, hash keys (n,)."""

    def __init__(self, positions_m, normals, flux_w, area_m2, texel_size_m,
                 held_out: bool = False, receivers: int | None = None, landing=None,
                 reference: str = estimate.LAMBERTIAN):
        """landing : estimate.Landing, where the bounce light lands (landing.py), in the
        texels' frame, or None: the texels are the receivers.
        receivers : at most this many receivers (default estimate.RECEIVERS /
        HELD_OUT_RECEIVERS). reference : the model of the one light per texel compared
        against (estimate.LAMBERTIAN or light_models.SPOT)."""
        self.reference_model = reference
        self.positions_m = np.asarray(positions_m, dtype=np.float64)
        self.normals = np.asarray(normals, dtype=np.float64)
        self.flux_w = np.asarray(flux_w, dtype=np.float64)
        self.area_m2 = np.asarray(area_m2, dtype=np.float64)
        self.scalar_flux_w = self.flux_w.sum(axis=1)
        self.texel_size_m = float(texel_size_m)
        self.key = estimate.position_hash(self.positions_m)
        self.landing = None
        if landing is not None and len(landing) >= estimate.MIN_LANDED:
            count = receivers or (estimate.HELD_OUT_RECEIVERS if held_out
                                  else estimate.RECEIVERS)
            self.landing = replace(landing, positions_m=landing.positions_m[:count],
                                   normals=landing.normals[:count],
                                   sources=landing.sources[:count])
            self.rx_m, self.rx_n = self.landing.positions_m, self.landing.normals
        else:
            self.rx_m, self.rx_n = estimate.receivers(self.positions_m, self.normals,
                                                      self.key, receivers, held_out=held_out)

    @cached_property
    def reference(self) -> np.ndarray:
        """(m,) W/m² of one light per texel at the receivers (estimate.reference_irradiance):
        only the error needs it, not the splits, so it is made when first asked for."""
        return estimate.reference_irradiance(
            self.positions_m, self.normals, self.scalar_flux_w, self.key, self.rx_m, self.rx_n,
            self.texel_size_m, reference=self.reference_model)

    def groups(self, labels: np.ndarray, ids: np.ndarray | None = None):
        """(members, starts, group ids): the texels of clusters `ids` (all if None), grouped
        by label ascending, each group in ascending key order."""
        members = self.by_key
        count = int(labels.max()) + 1 if len(labels) else 0
        if ids is not None:
            chosen = np.zeros(count, dtype=bool)
            chosen[ids] = True
            members = members[chosen[labels[members]]]
        # A stable sort by label of the texels in key order: ordered as (label, key, index).
        # (NumPy sorts 16-bit integers stably by radix, in one pass.)
        by_label = labels[members]
        members = members[np.argsort(by_label.astype(np.uint16) if count <= 65536 else by_label,
                                     kind="stable")]
        starts = np.flatnonzero(np.diff(labels[members], prepend=-1))
        return members, starts, labels[members[starts]]

    @cached_property
    def by_key(self) -> np.ndarray:
        """(n,) the texels in ascending key order, ties in index order."""
        return np.argsort(self.key, kind="stable")

    def anchors(self, members: np.ndarray, starts: np.ndarray):
        """Per group: (the texel nearest the group's mean position, unit normal sum)."""
        counts = np.diff(np.append(starts, len(members)))
        group = np.repeat(np.arange(len(starts)), counts)
        mean = np.add.reduceat(self.positions_m[members], starts, axis=0) / counts[:, None]
        normal = np.add.reduceat(self.normals[members], starts, axis=0)
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = np.where(length > 1e-12, normal / np.where(length > 1e-12, length, 1.0),
                          self.normals[members[starts]])
        offset = self.positions_m[members] - mean[group]
        # Distances rounded to 1e-6 texel² so float rounding cannot reorder equal ones; the
        # key breaks the ties of a symmetric cluster.
        rounded = np.round(np.einsum("ij,ij->i", offset, offset)
                           / self.texel_size_m ** 2 * 1e6)
        # Members are in key order within their group: the first of a group's nearest.
        nearest = np.flatnonzero(rounded == np.minimum.reduceat(rounded, starts)[group])
        nearest = nearest[np.searchsorted(group[nearest], np.arange(len(starts)))]
        return members[nearest], normal

    def differences(self, members, starts, model: str, anchors=None) -> np.ndarray:
        """Difference vectors (k, m) of the groups' lights on their anchors; anchors: the
        groups' anchors(members, starts), if already found."""
        anchor, normal = anchors or self.anchors(members, starts)
        area = np.add.reduceat(self.area_m2[members], starts)
        return self.cluster_differences(members, starts, self.positions_m[anchor], normal,
                                        area, model)

    def outside_share(self, members: np.ndarray, starts: np.ndarray,
                      anchors=None) -> np.ndarray:
        """(k,) per group, the share of its texels' flux whose texel centres lie outside the
        rectangle its area light gets (anchored as the bake anchors it, then area_placement);
        anchors as in differences."""
        anchor, normal = anchors or self.anchors(members, starts)
        counts = np.diff(np.append(starts, len(members)))
        k = len(starts)
        group = np.repeat(np.arange(k), counts)
        area = np.add.reduceat(self.area_m2[members], starts)
        lights = AggregateLights(
            positions_m=self.positions_m[anchor], directions=normal, flux_w=np.zeros((k, 3)),
            texel_count=counts, area_m2=area, labels=group, radius_m=np.zeros(k))
        placed = area_placement(lights, self.positions_m[members], self.normals[members],
                                self.area_m2[members])
        edge, sides = placed.edges, placed.sides_m
        offset = self.positions_m[members] - (self.positions_m[anchor] + placed.shift_m)[group]
        along = np.abs(np.einsum("ij,ij->i", offset, edge[group]))
        across = np.abs(np.einsum("ij,ij->i", offset, np.cross(normal, edge)[group]))
        outside = (along > sides[group, 0] / 2.0) | (across > sides[group, 1] / 2.0)
        flux = self.scalar_flux_w[members]
        total = np.bincount(group, weights=flux, minlength=k)
        return (np.bincount(group, weights=flux * outside, minlength=k)
                / np.where(total > 0.0, total, 1.0))

    def cluster_differences(self, members, starts, light_m, direction, area_m2,
                            model: str, rectangles=None) -> np.ndarray:
        """estimate.cluster_differences of lights on their surface at light_m (k, 3), each
        dimmed by the share of its texels' landing receivers that it cannot see; rectangles
        as in estimate.light_irradiance."""
        return estimate.cluster_differences(
            members, starts, light_m, direction, self.positions_m, self.normals,
            self.scalar_flux_w, self.key, self.rx_m, self.rx_n, model, area_m2,
            self.texel_size_m, self.reference_model,
            self.visibility(members, starts, light_m, direction, area_m2, model), rectangles)

    def visibility(self, members, starts, light_m, direction, area_m2, model: str):
        """(k,) share of each group's landing receivers its light (on its surface at light_m
        (k, 3)) sees, or None without landing receivers (estimate.cluster_visibility)."""
        if self.landing is None:
            return None
        offset_m, _ = light_models.geometry(model, area_m2, self.texel_size_m)
        return estimate.cluster_visibility(self.landing, members, starts,
                                           light_m + direction * offset_m[:, None],
                                           len(self.positions_m))


def _initial_labels(normals: np.ndarray, budget: int) -> np.ndarray:
    """One cluster per dominant normal axis and sign (six at most), or one if the budget is
    less than INITIAL_CLUSTERS."""
    if budget < INITIAL_CLUSTERS:
        return np.zeros(len(normals), dtype=np.int64)
    used, labels = np.unique(facing(normals), return_inverse=True)
    return labels.astype(np.int64)


def _split(texels: _Texels, group: np.ndarray):
    """(side, plane): boolean (len(group),) side of each texel (True leaves) and the
    _Plane that tells it, or None if the group cannot split.
    group : texel indices in ascending key order."""
    positions, normals = texels.positions_m[group], texels.normals[group]
    weight = texels.scalar_flux_w[group]
    if not weight.sum() > 0.0:
        weight = np.ones(len(group))
    weight = weight / weight.sum()
    plane = _Plane(weight @ positions, weight @ normals, 1.0, np.zeros(6), False)
    centred = positions - plane.centre_m
    plane.spread_m = np.sqrt(max(float(weight @ np.einsum("ij,ij->i", centred, centred)),
                                 1e-30))
    features = plane.features(positions, normals)
    covariance = (features * weight[:, None]).T @ features
    _, vectors = np.linalg.eigh(covariance)
    plane.axis = vectors[:, -1]
    side = features @ plane.axis > 0.0
    if side.all() or not side.any():
        return None
    # The part holding the smallest key keeps the cluster's number: independent of the
    # eigenvector's sign.
    plane.flip = bool(side[0])
    return side != plane.flip, plane


@dataclass
class _Plane:
    """One split: texels whose features (position less centre_m, normal less the mean normal
    times spread_m: a normal difference of one radian weighs like one spread of position)
    lie on the positive side of axis (6,) leave the cluster, unless flip."""

    centre_m: np.ndarray
    normal: np.ndarray
    spread_m: float
    axis: np.ndarray
    flip: bool

    def features(self, positions_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
        return np.hstack([positions_m - self.centre_m,
                          (normals - self.normal) * self.spread_m])

    def leaves(self, positions_m: np.ndarray, normals: np.ndarray) -> np.ndarray:
        return (self.features(positions_m, normals) @ self.axis > 0.0) != self.flip


@dataclass
class Splits:
    """The splits an adaptive run made, round by round: enough to give the labels a run with
    a smaller budget (same texels, receivers and target) would end with, without its
    estimates. Each round holds its candidates in rank order and, per candidate, the texels
    that left it (None: it could not split)."""

    initial: np.ndarray
    """(n,) int64 labels before the first round."""
    key: np.ndarray
    """(n,) the texels' position hashes (estimate.position_hash)."""
    steering: int
    """Receivers that steered the splits: a run of another budget must steer with as many."""
    budget: int
    """The run's budget: below INITIAL_CLUSTERS a run starts from one cluster instead."""
    rounds: list = field(default_factory=list)
    whole: "_Whole | None" = None
    """Where the run split a sample of the texels (_Whole.sample): all of them, whose labels
    the splits' planes give."""

    def labels_within(self, budget: int) -> np.ndarray | None:
        """(n,) int64 labels of a run at this budget (numbered as the run numbers them), or
        None where only that run can tell: a candidate of its last, shorter round that could
        not split would have left it another round, steered by estimates this run did not
        make."""
        if (budget < 1 or _steering(budget) != self.steering
                or (budget < INITIAL_CLUSTERS) != (self.budget < INITIAL_CLUSTERS)):
            return None
        labels = self.initial.copy()
        k = int(labels.max()) + 1 if len(labels) else 0
        taken = []
        for ranked, moved in self.rounds:
            if k >= budget:
                break
            take = min(budget - k, max(1, int(SPLIT_SHARE * k)))
            chosen = ranked[:take]
            if take < len(ranked) and any(moved[int(cluster)] is None for cluster in chosen):
                return None
            # Splits go in label order, as the run makes them.
            taken.append([])
            for cluster in sorted(int(cluster) for cluster in chosen):
                if moved[cluster] is not None:
                    labels[moved[cluster][0]] = k
                    taken[-1].append((cluster, k, moved[cluster][1]))
                    k += 1
        if self.whole is not None:
            return self.whole.labels(taken, self.budget)
        return _numbered(labels, self.key)


COARSE_TEXELS = 65536
"""An adaptive run over more texels than this (or given a grid_sample) splits a sample of
them, the texels a capture at BUDGET_RESOLUTION would have, and gives every texel its label
from the splits' planes (_Whole): a finer capture costs about one pass over its texels per
level of splits, not the splits' sorting, sampling and eigenvectors over all of them (issue
#35: 41.7 s per million texels before). Without pixels, the sample is the COARSE_TEXELS
texels of smallest hash."""


def grid_sample(pixel_index: np.ndarray | None, image_shape, step: int):
    """(s,) ascending indices of the texels on every step-th row and column of the capture's
    image (rsm.ReflectiveShadowMap.coarse_step): the texels a capture at COARSE_RESOLUTION
    holds, point-sampled on a grid as it samples them (a sample drawn by hash clumps, and
    near a lit face its clumps were a fifth of the bounce there). None where step < 2 or
    the pixels are not known (pixel_index (n,), image_shape (h, w))."""
    if pixel_index is None or image_shape is None or step < 2:
        return None
    row, column = np.divmod(np.asarray(pixel_index, dtype=np.int64), int(image_shape[1]))
    return np.flatnonzero((row % step == 0) & (column % step == 0))


class _Whole:
    """All the texels of a run that split a sample of them: positions_m (n, 3) m, normals
    (n, 3), their position hashes (n,), and the sample's indices into them (s,), ascending."""

    def __init__(self, positions_m, normals, landing, grid: np.ndarray | None = None):
        """grid : the texels of a coarser capture's pixels (grid_sample), the sample's core;
        None: the COARSE_TEXELS of smallest hash."""
        self.positions_m = positions_m = np.asarray(positions_m, dtype=np.float64)
        self.normals = normals = np.asarray(normals, dtype=np.float64)
        self.key = key = estimate.position_hash(positions_m)
        n = len(key)
        smallest = (np.argpartition(key, COARSE_TEXELS)[:COARSE_TEXELS] if grid is None
                    else np.asarray(grid, dtype=np.int64))
        # Every facing the texels have (the first clusters), and every texel that a landing
        # receiver's ray left from (estimate.cluster_visibility counts those by cluster).
        codes = facing(normals)
        first = []
        for code in range(6):  # the smallest key of each facing: six passes, no sort
            members = np.flatnonzero(codes == code)
            if len(members):
                first.append(members[np.argmin(key[members])])
        first = np.array(first, dtype=np.int64)
        extra = [first] if landing is None else [first, landing.sources]
        self.sample = np.unique(np.concatenate([smallest] + extra))
        self.scale = n / len(self.sample)
        """How many texels each sampled one stands for."""

    def sampled(self, flux_w, area_m2, texel_size_m: float, landing):
        """The sample as a run takes texels: (positions_m, normals, flux_w and area_m2 each
        scaled by the texels a sampled one stands for, the texel edge of a capture that
        coarse, landing with its sources indexing the sample or None)."""
        pick, scale = self.sample, self.scale
        if landing is not None:
            landing = replace(landing, sources=np.searchsorted(pick, landing.sources))
        return (self.positions_m[pick], self.normals[pick],
                np.asarray(flux_w, dtype=np.float64)[pick] * scale,
                np.asarray(area_m2, dtype=np.float64)[pick] * scale,
                texel_size_m * np.sqrt(scale), landing)

    def labels(self, taken: list, budget: int) -> np.ndarray:
        """(n,) labels of all the texels after the rounds of splits taken, each a list of
        (cluster, new label, _Plane), numbered as a run of this budget numbers them.

        The texels are held sorted by cluster, each cluster one run of rows of position and
        normal copies; a split reorders its run so that the texels that leave it come last,
        and the new cluster is that tail. Each split reads one contiguous run: the replay
        costs about the texels times the depth of the splits, in memory order."""
        labels = _initial_labels(self.normals, budget)
        order = np.argsort(labels, kind="stable")
        positions, normals = self.positions_m[order], self.normals[order]
        counts = np.bincount(labels, minlength=int(labels.max()) + 1)
        starts = list(np.concatenate([[0], np.cumsum(counts)[:-1]]))
        ends = list(np.cumsum(counts))
        for splits in taken:
            for cluster, new, plane in splits:
                run = slice(starts[cluster], ends[cluster])
                leaves = plane.leaves(positions[run], normals[run])
                moved = np.concatenate([np.flatnonzero(~leaves), np.flatnonzero(leaves)])
                for part in (order, positions, normals):
                    part[run] = part[run][moved]
                tail = ends[cluster] - int(leaves.sum())
                starts.append(tail)
                ends.append(ends[cluster])
                ends[cluster] = tail
        labels = np.empty(len(order), dtype=np.int64)
        for cluster, (start, end) in enumerate(zip(starts, ends)):
            labels[order[start:end]] = cluster
        return _numbered(labels, self.key)


def _steering(budget: int) -> int:
    """Receivers that steer a run of this budget: fewer for large budgets, which bounds the
    difference vectors (lights x receivers) to _DIFFERENCE_ELEMENTS."""
    return min(estimate.RECEIVERS, max(64, _DIFFERENCE_ELEMENTS // budget))


def renumbered(labels: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Labels (n,) renumbered by each cluster's smallest key (n,) uint64, as the adaptive
    mode numbers them: the same clusters get the same numbers whatever the texels' order."""
    return _numbered(labels, key)


def _numbered(labels: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Labels renumbered by each cluster's smallest key: the same lights get the same numbers
    whatever the texels' order."""
    k = int(labels.max()) + 1 if len(labels) else 0
    first_key = np.full(k, np.iinfo(np.uint64).max, dtype=np.uint64)
    np.minimum.at(first_key, labels, key)
    order = np.argsort(first_key, kind="stable")
    rank = np.empty(k, dtype=np.int64)
    rank[order] = np.arange(k)
    return rank[labels]


def adaptive_label_steps(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                         area_m2: np.ndarray, texel_size_m: float, budget: int,
                         error_target: float = 0.0, model: str = light_models.SPOT, landing=None,
                         history: list | None = None, report_error: bool = True,
                         grid: np.ndarray | None = None):
    """Generator: yields the fraction done, returns (labels (n,) int64, estimated error at
    the receivers that steered the splits; estimated_error reports on held-out ones). With
    report_error False the error is None, unless error_target needs it: the splits alone need
    no reference (a bake reports the held-out estimate only).

    positions_m (n, 3) m, normals (n, 3) unit, flux_w (n, 3) W, area_m2 (n,) m² as in
    clustering.cluster; texel_size_m : the RSM's texel edge, m; budget >= 1 lights;
    error_target : stop splitting once the estimated error (a fraction) is at most this;
    0 spends the whole budget. model : the light model the estimate assumes.
    landing : estimate.Landing, receivers where the bounce light lands in the texels' frame
    (landing.py, seed estimate.LANDING_SEED), with or without a visibility test; None: the
    texels. history : a list to append the run's Splits to (Splits.labels_within gives the
    labels of smaller budgets). Given a grid (grid_sample), or over COARSE_TEXELS texels,
    the splits are made on a sample of them (_Whole), and the error is the sample's.
    The splits aim at one light per texel of the same model (spots at one spot per texel:
    outdoor blocks, RSM 128, 26.3 % against 30.3 % aimed at Lambertian emitters; Cornell box,
    interior, monastery within a point either way), the reported estimate at Lambertian ones.
    """
    if budget < 1:
        raise ValueError(f"light budget must be at least 1, got {budget}")
    n = len(positions_m)
    if n == 0:
        return np.empty(0, dtype=np.int64), 0.0
    steering = _steering(budget)
    whole = None
    if grid is not None or n > COARSE_TEXELS:
        whole = _Whole(positions_m, normals, landing, grid)
        positions_m, normals, flux_w, area_m2, texel_size_m, landing = whole.sampled(
            flux_w, area_m2, texel_size_m, landing)
    texels = _Texels(positions_m, normals, flux_w, area_m2, texel_size_m, receivers=steering,
                     landing=landing, reference=model)
    labels = _initial_labels(texels.normals, budget)
    splits = Splits(initial=labels.copy(), key=texels.key, steering=steering, budget=budget,
                    whole=whole)
    if history is not None:
        history.append(splits)
    k = int(labels.max()) + 1
    clusters = _Clusters(texels, model, capacity=max(budget, k))
    diffs = clusters.evaluate(labels, None)
    total = diffs.sum(axis=0) if report_error or error_target > 0.0 else None
    error = estimate.relative_error(total, texels.reference) if error_target > 0.0 else None
    while k < budget and not (error_target > 0.0 and error <= error_target):
        yield k / budget
        ranked = clusters.ranked(k, take=min(budget - k, max(1, int(SPLIT_SHARE * k))))
        if len(ranked) == 0:
            break
        changed, moved, k = _split_round(texels, labels, ranked, k, clusters.splittable)
        splits.rounds.append((ranked, moved))
        if not changed:
            continue
        clusters.resplit(labels, np.array(changed), total)
        if error_target > 0.0:
            error = estimate.relative_error(total, texels.reference)
    if report_error:
        error = estimate.relative_error(total, texels.reference)
    if whole is not None:
        return splits.labels_within(budget), error
    return _numbered(labels, texels.key), error


class _Clusters:
    """What an adaptive run knows of each cluster, by label (capacity rows): its light (on
    its anchor, the flux that gets out), the summed irradiance of the texels that stand for it
    (estimate.samples, each with its own flux) at the steering receivers and the scale to its
    flux, its split priority (estimated error, for area lights weighted by the share of its
    flux outside its rectangle), its smallest key, and whether it has texels to split. A
    split's two halves hold their parent's samples between them (each half's first keys
    include those of its parent's that it got), so their sums take the parent's instead of
    casting those texels' light again: the half with fewer of them sums its own, the other
    takes the parent's sum less that."""

    def __init__(self, texels: _Texels, model: str, capacity: int):
        self.texels, self.model = texels, model
        self.sums = np.zeros((capacity, len(texels.rx_m)))
        self.scale = np.zeros(capacity)
        self.light_m, self.direction = np.zeros((capacity, 3)), np.zeros((capacity, 3))
        self.light_flux_w, self.area_m2 = np.zeros(capacity), np.zeros(capacity)
        self.priority = np.zeros(capacity)
        self.first_key = np.zeros(capacity, dtype=np.uint64)
        self.splittable = np.ones(capacity, dtype=bool)
        self.sampled = np.zeros(len(texels.positions_m), dtype=bool)

    def differences(self, ids: np.ndarray) -> np.ndarray:
        """(len(ids), m) difference vectors of the clusters ids as last estimated."""
        texels = self.texels
        return (estimate.light_irradiance(
            self.light_m[ids], self.direction[ids], self.light_flux_w[ids], self.model,
            self.area_m2[ids], texels.texel_size_m, texels.rx_m, texels.rx_n)
            - self.scale[ids, None] * self.sums[ids])

    def evaluate(self, labels: np.ndarray, ids: np.ndarray | None,
                 pairs: np.ndarray | None = None) -> np.ndarray:
        """Estimate the clusters `ids` (all if None) of labels (n,) again; returns their
        difference vectors (len(ids), m) in label order. pairs : ids is (parent, new
        cluster, ...) of this round's splits, whose parents' sums the halves take."""
        texels = self.texels
        members, starts, found = texels.groups(labels, ids)
        anchors = texels.anchors(members, starts)
        s_members, s_group, scale, cluster_flux = estimate.samples(members, starts,
                                                                   texels.scalar_flux_w)
        self._keep_lights(members, starts, found, anchors, cluster_flux)
        if pairs is None:
            sums = estimate.texel_sums(s_members, s_group, texels.positions_m, texels.normals,
                                       texels.scalar_flux_w, texels.rx_m, texels.rx_n,
                                       texels.texel_size_m, texels.reference_model)
        else:
            sums = self._split_sums(np.argsort(pairs, kind="stable"), pairs[0::2], s_members,
                                    s_group)
        self.sampled[members] = False
        self.sampled[s_members] = True
        self.sums[found], self.scale[found] = sums, scale
        diffs = self.differences(found)
        self.priority[found] = np.abs(diffs).sum(axis=1)
        if self.model == light_models.AREA:
            self.priority[found] *= 1.0 + OUTSIDE_WEIGHT * texels.outside_share(members, starts,
                                                                                anchors)
        self.first_key[found] = texels.key[members[starts]]
        self.splittable[found] = np.diff(np.append(starts, len(members))) > 1
        return diffs

    def _keep_lights(self, members, starts, found, anchors, cluster_flux):
        """Each group's light: on its anchor, its area, the flux that gets out."""
        texels = self.texels
        anchor, normal = anchors
        light_m = texels.positions_m[anchor]
        area = np.add.reduceat(texels.area_m2[members], starts)
        visibility = texels.visibility(members, starts, light_m, normal, area, self.model)
        self.light_m[found], self.direction[found], self.area_m2[found] = light_m, normal, area
        self.light_flux_w[found] = (cluster_flux if visibility is None
                                    else cluster_flux * visibility)

    def _split_sums(self, order, parents, s_members, s_group) -> np.ndarray:
        """(g, m) texel sums of the g groups (the halves of this round's splits, in label
        order: group j is entry order[j] of (parent, new, ...)); parents (g / 2,)."""
        texels = self.texels
        g = len(order)
        pair, side = order // 2, order % 2
        reused = self.sampled[s_members]  # among its parent's samples
        held = np.zeros((g // 2, 2))
        held[pair, side] = np.bincount(s_group, weights=reused, minlength=g)
        direct = side == np.argmin(held, axis=1)[pair]  # the half that sums its own
        keep = ~reused | direct[s_group]
        slot = np.where(reused, g + pair[s_group], s_group)[keep]
        rows = np.argsort(slot, kind="stable")
        found = np.zeros((g + g // 2, len(texels.rx_m)))
        summed = estimate.texel_sums(s_members[keep][rows], slot[rows], texels.positions_m,
                                     texels.normals, texels.scalar_flux_w, texels.rx_m,
                                     texels.rx_n, texels.texel_size_m, texels.reference_model)
        found[:len(summed)] = summed
        shared = found[g:][pair]
        return found[:g] + np.where(direct[:, None], shared, self.sums[parents][pair] - shared)

    def ranked(self, k: int, take: int) -> np.ndarray:
        """Up to `take` of clusters 0..k-1 that can split and have an error, the largest
        priority first, ties to the smallest key."""
        candidates = np.flatnonzero(self.splittable[:k] & (self.priority[:k] > 0.0))
        order = np.lexsort((self.first_key[candidates], -self.priority[candidates]))
        return candidates[order][:take]

    def resplit(self, labels: np.ndarray, changed: np.ndarray, total: np.ndarray | None):
        """After a round's splits, changed (parent, new cluster, ...): estimate them again
        and update total, the summed difference vectors, in place (None: not kept)."""
        if total is not None:
            total -= self.differences(changed[0::2]).sum(axis=0)
        diffs = self.evaluate(labels, changed, pairs=changed)
        if total is not None:
            total += diffs.sum(axis=0)


def _split_round(texels: _Texels, labels: np.ndarray, ranked: np.ndarray, k: int,
                 splittable: np.ndarray) -> tuple[list, dict, int]:
    """Split the clusters `ranked` of labels (n,) in place, in label order, the new ones
    numbered from k; those that cannot split marked so in splittable.

    Returns (changed: [parent, new cluster] per split, moved: per ranked cluster (the texels
    that left it, its _Plane), or None, the next free label)."""
    members, starts, found = texels.groups(labels, ranked)
    ends = np.append(starts[1:], len(members))
    changed = []
    moved = {}
    for start, end, cluster in zip(starts, ends, found):
        made = _split(texels, members[start:end])
        if made is None:
            moved[int(cluster)] = None
            splittable[cluster] = False
            continue
        side, plane = made
        moved[int(cluster)] = (members[start:end][side], plane)
        labels[members[start:end][side]] = k
        changed += [cluster, k]
        k += 1
    return changed, moved, k


def anchored(lights: AggregateLights, positions_m: np.ndarray, normals: np.ndarray,
             texel_size_m: float) -> AggregateLights:
    """The same lights, each at its cluster's texel nearest the cluster's mean (of equal
    distances to 1e-6 texel², the smallest position hash); radius_m measured from there.
    positions_m, normals : (n, 3) of the texels lights.labels index.

    The texels are sorted by label only (a radix sort), not by hash within each cluster as
    the adaptive run's own anchors are: the means, summed in the texels' order, are rounded
    to estimate.HASH_GRID_M so that the order does not show, and only the nearest few are
    hashed. Over 700,000 texels this took 0.53 s before, and it runs twice a bake."""
    positions_m = np.asarray(positions_m, dtype=np.float64)
    labels, k = lights.labels, lights.count
    order = np.argsort(labels.astype(np.uint16) if k <= 65536 else labels, kind="stable")
    sorted_m = positions_m[order]
    starts = np.flatnonzero(np.diff(labels[order], prepend=-1))
    counts = np.diff(np.append(starts, len(order)))
    group = np.repeat(np.arange(len(starts)), counts)
    grid = estimate.HASH_GRID_M
    mean = np.round(np.add.reduceat(sorted_m, starts, axis=0) / counts[:, None] / grid) * grid
    offset = sorted_m - mean[group]
    distance2 = np.einsum("ij,ij->i", offset, offset)
    rounded = np.round(distance2 / float(texel_size_m) ** 2 * 1e6)
    nearest = np.flatnonzero(rounded == np.minimum.reduceat(rounded, starts)[group])
    pick = np.lexsort((estimate.position_hash(sorted_m[nearest]), group[nearest]))
    first = nearest[pick[np.flatnonzero(np.diff(group[nearest][pick], prepend=-1))]]
    found = labels[order[starts]]
    position = np.empty_like(lights.positions_m)
    position[found] = sorted_m[first]
    offset = sorted_m - sorted_m[first][group]
    radius = np.zeros(k)
    radius[found] = np.sqrt(np.maximum.reduceat(np.einsum("ij,ij->i", offset, offset), starts))
    return replace(lights, positions_m=position, radius_m=radius)


def estimated_error(lights: AggregateLights, positions_m, normals, flux_w, area_m2,
                    texel_size_m: float, model: str = light_models.SPOT, landing=None,
                    area=None, returned_share: np.ndarray | None = None,
                    grid: np.ndarray | None = None) -> float:
    """Estimated error (fraction) of emitted lights against one Lambertian light per texel
    (held_out.held_out_error), at the held-out receivers (not those that steered the adaptive
    splits): landing receivers of seed estimate.HELD_OUT_SEED if given, else texels.

    lights : the bake's lights over these texels (labels index them), positions where the
    light model's offset starts. With more than _ESTIMATE_MAX_CLUSTERS lights, a hash-chosen
    subset of them is compared with their own texels. area : the area lights' rectangles as
    emitted (solve.AreaShape, one per light) or None: then each area light is one softened
    point. returned_share : (k,) the share of each light's flux its return light sends back
    (solve.SunLights.returned_share), None for none.

    Given a grid (grid_sample), or over COARSE_TEXELS texels, the figure is taken on the
    sample the adaptive splits take (_Whole), as a capture at RSM 256 would give it: finer
    texels resolve the bounce next to a lit face (a receiver 5 cm from a sunlit table: 3.3
    W/m² from the texels at RSM 256, 5.7 at 1024), where the landing receivers crowd and
    which no cluster's light can follow. On all the texels the figure rose with the
    resolution (the interior's adaptive spots: 50% at RSM 256, 101% at 512) while Cycles
    found the lights better (11.6% against 17.2%), and the choice against the thesis
    clustering shipped the thesis's lights (24.2%).
    """
    if lights.count == 0:
        return 0.0
    if grid is not None or len(positions_m) > COARSE_TEXELS:
        whole = _Whole(positions_m, normals, landing, grid)
        positions_m, normals, flux_w, area_m2, texel_size_m, landing = whole.sampled(
            flux_w, area_m2, texel_size_m, landing)
        lights = replace(lights, labels=lights.labels[whole.sample])
    texels = _Texels(positions_m, normals, flux_w, area_m2, texel_size_m, held_out=True,
                     landing=landing)
    ids = None
    if lights.count > _ESTIMATE_MAX_CLUSTERS:
        members, starts, found = texels.groups(lights.labels)
        pick = np.argsort(texels.key[members[starts]], kind="stable")[:_ESTIMATE_MAX_CLUSTERS]
        ids = found[pick]
    members, starts, found = texels.groups(lights.labels, ids)
    rectangles = None
    if model == light_models.AREA and area is not None and len(area.sides_m) == lights.count:
        rectangles = (area.clearance_m[found], area.edges[found], area.sides_m[found])
    light_m, direction = lights.positions_m[found], lights.directions[found]
    area_m2 = lights.area_m2[found]
    return held_out.held_out_error(
        members, starts, light_m, direction, texels.positions_m, texels.normals,
        texels.scalar_flux_w, texels.rx_m, texels.rx_n, model, area_m2, texels.texel_size_m,
        texels.visibility(members, starts, light_m, direction, area_m2, model), rectangles,
        None if returned_share is None else returned_share[found])


def budget_decision(report) -> Decision:
    """What an adaptive bake (settings.BakeReport) decided, for the panel, CLI and JSON."""
    settings = report.settings
    target = settings["error_target"]
    budget = settings["light_budget"] or default_budget(report.texels, settings["resolution"])
    return Decision(
        effect="light budget",
        decided=f"{report.lights} of at most {budget} lights, split where the estimated "
                f"error was largest" + (f", stopping at {target:.0%}" if target else ""),
        why=f"estimated error against one Lambertian light per texel "
            f"{report.estimated_error:.1%} "
            "(NumPy, no shadows)",
        figures={"light_budget": budget, "lights": report.lights,
                 "estimated_error": report.estimated_error, "error_target": target,
                 "light_model": settings["light_model"]})

