"""The adaptive clustering and self-estimate as they were before the speed-up (commit
7f9cabb), kept for benchmarks/adaptive_clustering.py to time against the product in the
same process: the estimate's kernel over (rows, receivers) in chunks, each cluster's samples
summed by reduceat, every split's halves estimated from scratch, the steering reference made
whether or not a target needs it. Not part of the product; nothing imports it but the
benchmark. Copied, not rewritten: the same arithmetic, so the lights can be compared.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from indirect_spotlights.bake.core import estimate, light_models
from indirect_spotlights.bake.core.area_lights import area_placement
from indirect_spotlights.bake.core.clustering import AggregateLights
from indirect_spotlights.bake.core.refine import (OUTSIDE_WEIGHT,
                                                  SPLIT_SHARE, Splits, _initial_labels,
                                                  _numbered, _steering)
from indirect_spotlights.bake.core.estimate import (LAMBERTIAN, REFERENCE_SAMPLES, SAMPLES_PER_CLUSTER,
                                                    _reference_rows)

_CHUNK_ELEMENTS = 65_536
_ESTIMATE_MAX_CLUSTERS = 20000


def irradiance(light_m: np.ndarray, direction: np.ndarray, flux_w: np.ndarray,
               radius2_m2: np.ndarray, lambertian: np.ndarray, receiver_m: np.ndarray,
               receiver_normal: np.ndarray, texel_size_m: float) -> np.ndarray:
    """Irradiance (s, m) W/m² at m receivers from s lights.

    light_m, direction : (s, 3) position m and unit axis; flux_w : (s,) W (one channel or a
    sum); radius2_m2 : (s,) the light's radius squared; lambertian : (s,) bool, profile c
    (else the spot's 3c^2 - 2c^3). receiver_m, receiver_normal : (m, 3).
    """
    # Dot products as matrix products (no (s, m, 3) array): d^2 = |q|^2 + |p|^2 - 2 p.q, and
    # positions are level-local, so the expansion loses nothing that matters against t^2.
    d2 = (np.einsum("ij,ij->i", light_m, light_m)[:, None]
          + np.einsum("ij,ij->i", receiver_m, receiver_m)[None, :] - 2.0 * light_m @ receiver_m.T)
    np.maximum(d2, 0.0, out=d2)
    inv = 1.0 / np.sqrt(np.maximum(d2, 1e-30))
    c = direction @ receiver_m.T
    c -= np.einsum("ij,ij->i", direction, light_m)[:, None]
    c *= inv
    np.clip(c, 0.0, 1.0, out=c)
    cos_r = light_m @ receiver_normal.T
    cos_r -= np.einsum("ij,ij->i", receiver_normal, receiver_m)[None, :]
    cos_r *= inv
    np.clip(cos_r, 0.0, None, out=cos_r)
    shape = np.where(lambertian[:, None], c, c * c * (3.0 - 2.0 * c))
    d2 += radius2_m2[:, None] + texel_size_m ** 2
    return (flux_w[:, None] / np.pi) * shape * cos_r / d2


def _chunked_irradiance(light_m, direction, flux_w, radius2, lambertian, rx_m, rx_n,
                        texel_size_m):
    rows = max(1, _CHUNK_ELEMENTS // max(len(rx_m), 1))
    out = np.empty((len(light_m), len(rx_m)))
    for start in range(0, len(light_m), rows):
        part = slice(start, start + rows)
        out[part] = irradiance(light_m[part], direction[part], flux_w[part], radius2[part],
                               lambertian[part], rx_m, rx_n, texel_size_m)
    return out


def reference_irradiance(positions_m, normals, flux_w, key, rx_m, rx_n, texel_size_m,
                         samples: int = REFERENCE_SAMPLES,
                         reference: str = LAMBERTIAN) -> np.ndarray:
    """One light per texel of model `reference` (_reference_rows): irradiance at the
    receivers (m,) W/m², from at most `samples` hash-chosen texels carrying the whole flux.
    flux_w : (n,) W."""
    chosen = np.argsort(key, kind="stable")[:samples]
    scale = flux_w.sum() / max(flux_w[chosen].sum(), 1e-300)
    rows_m, rows_lambertian = _reference_rows(positions_m[chosen], normals[chosen], texel_size_m,
                                        reference)
    return _chunked_irradiance(rows_m, normals[chosen], flux_w[chosen] * scale,
                               np.zeros(len(chosen)), rows_lambertian, rx_m, rx_n,
                               texel_size_m).sum(axis=0)


def cluster_differences(members: np.ndarray, starts: np.ndarray, light_m: np.ndarray,
                        direction: np.ndarray, positions_m, normals, flux_w, key, rx_m, rx_n,
                        model: str, area_m2: np.ndarray, texel_size_m: float,
                        reference: str = LAMBERTIAN,
                        visibility: np.ndarray | None = None) -> np.ndarray:
    """Difference vectors (k, m) W/m²: cluster light minus its texels (each one light of
    model `reference`) at the receivers. visibility : (k,) share of each cluster's light
    that gets out (cluster_visibility), None for all of it.

    members : texel indices grouped by cluster, each group in ascending key order;
    starts : (k,) where each group begins. light_m, direction : (k, 3) the emitted light's
    position (on its surface, before the model's offset) and axis; area_m2 : (k,).
    flux_w : (n,) W per texel (channel sum).
    """
    k = len(starts)
    counts = np.diff(np.append(starts, len(members)))
    group = np.repeat(np.arange(k), counts)
    within = np.arange(len(members)) - np.repeat(starts, counts)
    sampled = within < SAMPLES_PER_CLUSTER
    s_members, s_group = members[sampled], group[sampled]
    cluster_flux = np.bincount(group, weights=flux_w[members], minlength=k)
    sample_flux = np.bincount(s_group, weights=flux_w[s_members], minlength=k)
    scale = cluster_flux / np.where(sample_flux > 0, sample_flux, 1.0)
    offset_m, size_m = light_models.geometry(model, area_m2, texel_size_m)
    is_area = model == "AREA"
    # A spot's size is its radius; an area light's near field is softened by the radius of
    # a disk of its area.
    radius_m = light_models.equal_area_radius_m(area_m2) if is_area else size_m
    # Rows: every cluster's light (+), then every sampled texel's own emitter (-).
    texel_m, texel_lambertian = _reference_rows(positions_m[s_members], normals[s_members],
                                          texel_size_m, reference)
    rows_m = np.vstack([light_m + direction * offset_m[:, None], texel_m])
    rows_dir = np.vstack([direction, normals[s_members]])
    light_flux = cluster_flux if visibility is None else cluster_flux * visibility
    rows_flux = np.concatenate([light_flux, -flux_w[s_members] * scale[s_group]])
    rows_r2 = np.concatenate([radius_m ** 2, np.zeros(len(s_members))])
    rows_lambertian = np.concatenate([np.full(k, is_area), texel_lambertian])
    energy = _chunked_irradiance(rows_m, rows_dir, rows_flux, rows_r2, rows_lambertian, rx_m, rx_n,
                                 texel_size_m)
    # Every group has at least one sample, and groups are contiguous and ascending.
    sample_starts = np.flatnonzero(np.diff(s_group, prepend=-1))
    return energy[:k] + np.add.reduceat(energy[k:], sample_starts, axis=0)


class _Texels:
    """The texels with what every step needs: scalar flux (n,) W, hash keys (n,)."""

    def __init__(self, positions_m, normals, flux_w, area_m2, texel_size_m,
                 held_out: bool = False, receivers: int | None = None, landing=None,
                 reference: str = estimate.LAMBERTIAN):
        """landing : estimate.Landing, where the bounce light lands (landing.py), in the
        texels' frame, or None: the texels are the receivers.
        receivers : at most this many receivers (default estimate.RECEIVERS /
        HELD_OUT_RECEIVERS). reference : the model of the one light per texel compared
        against (estimate.LAMBERTIAN or "SPOT")."""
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
        self.reference = reference_irradiance(
            self.positions_m, self.normals, self.scalar_flux_w, self.key, self.rx_m, self.rx_n,
            self.texel_size_m, reference=reference)

    def groups(self, labels: np.ndarray, ids: np.ndarray | None = None):
        """(members, starts, group ids): the texels of clusters `ids` (all if None), grouped
        by label ascending, each group in ascending key order."""
        members = (np.arange(len(labels)) if ids is None
                   else np.flatnonzero(np.isin(labels, ids)))
        members = members[np.lexsort((self.key[members], labels[members]))]
        starts = np.flatnonzero(np.diff(labels[members], prepend=-1))
        return members, starts, labels[members[starts]]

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
        nearest = np.lexsort((self.key[members], rounded, group))[starts]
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
                            model: str) -> np.ndarray:
        """estimate.cluster_differences of lights on their surface at light_m (k, 3), each
        dimmed by the share of its texels' landing receivers that it cannot see."""
        visibility = None
        if self.landing is not None:
            offset_m, _ = light_models.geometry(model, area_m2, self.texel_size_m)
            visibility = estimate.cluster_visibility(
                self.landing, members, starts, light_m + direction * offset_m[:, None],
                len(self.positions_m))
        return cluster_differences(
            members, starts, light_m, direction, self.positions_m, self.normals,
            self.scalar_flux_w, self.key, self.rx_m, self.rx_n, model, area_m2,
            self.texel_size_m, self.reference_model, visibility)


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


def adaptive_label_steps(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                         area_m2: np.ndarray, texel_size_m: float, budget: int,
                         error_target: float = 0.0, model: str = "SPOT", landing=None,
                         history: list | None = None):
    """Generator: yields the fraction done, returns (labels (n,) int64, estimated error at
    the receivers that steered the splits; estimated_error reports on held-out ones).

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
    clusters.evaluate(labels, None)
    total = clusters.diffs[:k].sum(axis=0)
    error = estimate.relative_error(total, texels.reference)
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
        error = estimate.relative_error(total, texels.reference)
    return _numbered(labels, texels.key), error


class _Clusters:
    """What an adaptive run knows of each cluster, by label (capacity rows): its difference
    vector at the steering receivers, its split priority (estimated error, for area lights
    weighted by the share of its flux outside its rectangle), its smallest key, and whether it
    has texels to split."""

    def __init__(self, texels: _Texels, model: str, capacity: int):
        self.texels, self.model = texels, model
        self.diffs = np.zeros((capacity, len(texels.rx_m)))
        self.priority = np.zeros(capacity)
        self.first_key = np.zeros(capacity, dtype=np.uint64)
        self.splittable = np.ones(capacity, dtype=bool)

    def evaluate(self, labels: np.ndarray, ids: np.ndarray | None):
        """Estimate the clusters `ids` (all if None) of labels (n,) again."""
        texels = self.texels
        members, starts, found = texels.groups(labels, ids)
        anchors = texels.anchors(members, starts)
        self.diffs[found] = texels.differences(members, starts, self.model, anchors)
        self.priority[found] = np.abs(self.diffs[found]).sum(axis=1)
        if self.model == "AREA":
            self.priority[found] *= 1.0 + OUTSIDE_WEIGHT * texels.outside_share(members, starts,
                                                                                anchors)
        self.first_key[found] = texels.key[members[starts]]
        self.splittable[found] = np.diff(np.append(starts, len(members))) > 1

    def ranked(self, k: int, take: int) -> np.ndarray:
        """Up to `take` of clusters 0..k-1 that can split and have an error, the largest
        priority first, ties to the smallest key."""
        candidates = np.flatnonzero(self.splittable[:k] & (self.priority[:k] > 0.0))
        order = np.lexsort((self.first_key[candidates], -self.priority[candidates]))
        return candidates[order][:take]

    def resplit(self, labels: np.ndarray, changed: np.ndarray, total: np.ndarray):
        """After a round's splits, changed (parent, new cluster, ...): estimate them again
        and update total, the summed difference vectors, in place."""
        parents = changed[0::2]
        total -= self.diffs[parents].sum(axis=0)
        self.evaluate(labels, changed)
        total += self.diffs[changed].sum(axis=0)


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


def estimated_error(lights: AggregateLights, positions_m, normals, flux_w, area_m2,
                    texel_size_m: float, model: str = "SPOT", landing=None,
                    area=None) -> float:
    """(area: the bake's rectangles, which the estimate has taken since e8b796c; this copy
    from before it takes each area light as one point, so its figure for area bakes differs.)

    Estimated error (fraction) of emitted lights against one Lambertian light per texel,
    at the held-out receivers (not those that steered the adaptive splits): landing receivers of
    seed estimate.HELD_OUT_SEED if given, else texels.

    lights : the bake's lights over these texels (labels index them), positions where the
    light model's offset starts. With more than _ESTIMATE_MAX_CLUSTERS lights, a hash-chosen
    subset of them is compared with its share of the reference.
    """
    if lights.count == 0:
        return 0.0
    texels = _Texels(positions_m, normals, flux_w, area_m2, texel_size_m, held_out=True,
                     landing=landing)
    labels = lights.labels
    ids = None
    share = 1.0
    if lights.count > _ESTIMATE_MAX_CLUSTERS:
        members, starts, found = texels.groups(labels)
        pick = np.argsort(texels.key[members[starts]], kind="stable")[:_ESTIMATE_MAX_CLUSTERS]
        ids = found[pick]
        share = float(lights.flux_w[ids].sum() / max(lights.flux_w.sum(), 1e-300))
    members, starts, found = texels.groups(labels, ids)
    diffs = texels.cluster_differences(members, starts, lights.positions_m[found],
                                       lights.directions[found], lights.area_m2[found], model)
    return estimate.relative_error(diffs.sum(axis=0), texels.reference * share)
