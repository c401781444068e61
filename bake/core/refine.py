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

INITIAL_CLUSTERS = 6
"""Clusters an adaptive run starts from: one per dominant normal axis and sign."""

SPLIT_SHARE = 0.25
"""At most this share of the lights split in one round: the errors are re-estimated between
rounds, so the budget goes where the error still is."""

DEFAULT_BUDGET_SHARE = 0.02
"""Without a light budget, the adaptive mode spends 2% of the texel count."""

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


def default_budget(texel_count: int) -> int:
    return max(1, int(np.ceil(DEFAULT_BUDGET_SHARE * texel_count)))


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


def _split(texels: _Texels, group: np.ndarray) -> np.ndarray | None:
    """Boolean (len(group),) side of each texel (True leaves), or None if it cannot split.
    group : texel indices in ascending key order."""
    positions, normals = texels.positions_m[group], texels.normals[group]
    weight = texels.scalar_flux_w[group]
    if not weight.sum() > 0.0:
        weight = np.ones(len(group))
    weight = weight / weight.sum()
    centred = positions - weight @ positions
    spread = np.sqrt(max(float(weight @ np.einsum("ij,ij->i", centred, centred)), 1e-30))
    # A normal difference of one radian weighs like one spread of position.
    features = np.hstack([centred, (normals - weight @ normals) * spread])
    covariance = (features * weight[:, None]).T @ features
    _, vectors = np.linalg.eigh(covariance)
    side = features @ vectors[:, -1] > 0.0
    if side.all() or not side.any():
        return None
    # The part holding the smallest key keeps the cluster's number: independent of the
    # eigenvector's sign.
    return side != side[0]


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
        for ranked, moved in self.rounds:
            if k >= budget:
                break
            take = min(budget - k, max(1, int(SPLIT_SHARE * k)))
            chosen = ranked[:take]
            if take < len(ranked) and any(moved[int(cluster)] is None for cluster in chosen):
                return None
            # Splits go in label order, as the run makes them.
            for cluster in sorted(int(cluster) for cluster in chosen):
                if moved[cluster] is not None:
                    labels[moved[cluster]] = k
                    k += 1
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
                         history: list | None = None, report_error: bool = True):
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
    labels of smaller budgets).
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
    texels = _Texels(positions_m, normals, flux_w, area_m2, texel_size_m, receivers=steering,
                     landing=landing, reference=model)
    labels = _initial_labels(texels.normals, budget)
    splits = Splits(initial=labels.copy(), key=texels.key, steering=steering, budget=budget)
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

    Returns (changed: [parent, new cluster] per split, moved: per ranked cluster the texels
    that left it, or None, the next free label)."""
    members, starts, found = texels.groups(labels, ranked)
    ends = np.append(starts[1:], len(members))
    changed = []
    moved = {}
    for start, end, cluster in zip(starts, ends, found):
        side = _split(texels, members[start:end])
        moved[int(cluster)] = None if side is None else members[start:end][side]
        if side is None:
            splittable[cluster] = False
            continue
        labels[members[start:end][side]] = k
        changed += [cluster, k]
        k += 1
    return changed, moved, k


def anchored(lights: AggregateLights, positions_m: np.ndarray, normals: np.ndarray,
             texel_size_m: float) -> AggregateLights:
    """The same lights, each at its cluster's texel nearest the cluster's mean; radius_m
    measured from there. positions_m, normals : (n, 3) of the texels lights.labels index."""
    texels = _Anchoring(positions_m, texel_size_m)
    members, starts, found = texels.groups(lights.labels)
    anchor, _ = _Texels.anchors(texels, members, starts)
    position = np.empty_like(lights.positions_m)
    position[found] = positions_m[anchor]
    offset = positions_m - position[lights.labels]
    radius = np.zeros(lights.count)
    np.maximum.at(radius, lights.labels, np.sqrt(np.einsum("ij,ij->i", offset, offset)))
    return replace(lights, positions_m=position, radius_m=radius)


class _Anchoring(_Texels):
    """The part of _Texels that anchoring needs (no receivers)."""

    def __init__(self, positions_m, texel_size_m):  # noqa: D107 - no estimate needed
        self.positions_m = np.asarray(positions_m, dtype=np.float64)
        self.normals = np.zeros_like(self.positions_m)
        self.texel_size_m = float(texel_size_m)
        self.key = estimate.position_hash(self.positions_m)


def estimated_error(lights: AggregateLights, positions_m, normals, flux_w, area_m2,
                    texel_size_m: float, model: str = light_models.SPOT, landing=None,
                    area=None, returned_share: np.ndarray | None = None) -> float:
    """Estimated error (fraction) of emitted lights against one Lambertian light per texel
    (held_out.held_out_error), at the held-out receivers (not those that steered the adaptive
    splits): landing receivers of seed estimate.HELD_OUT_SEED if given, else texels.

    lights : the bake's lights over these texels (labels index them), positions where the
    light model's offset starts. With more than _ESTIMATE_MAX_CLUSTERS lights, a hash-chosen
    subset of them is compared with their own texels. area : the area lights' rectangles as
    emitted (solve.AreaShape, one per light) or None: then each area light is one softened
    point. returned_share : (k,) the share of each light's flux its return light sends back
    (solve.SunLights.returned_share), None for none.
    """
    if lights.count == 0:
        return 0.0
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
    budget = settings["light_budget"] or default_budget(report.texels)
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

