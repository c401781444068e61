"""The reported estimate: a bake's lights against one Lambertian light per texel at the
held-out receivers, with the near field counted texel by texel (NumPy, no bpy).

A light per texel lights a receiver as 1 / d² close by and smoothly farther away. So each
cluster's texels are counted in two parts at each receiver: every texel within
estimate.NEAR_TEXELS texel edges with its own light (the pairs come from a cell index of the
texels, spatial.CellIndex), and the rest through a hash-chosen sample of the cluster's
texels (estimate.HELD_OUT_SAMPLES), scaled to the flux of its texels beyond that distance.
The reference (the denominator) is the sum of the same parts over the clusters, so it needs
no texels of its own. Before, each cluster was its first 64 texels wherever the receiver was,
and the reference 16,384 further texels: a receiver beside a large cluster saw its few
nearest samples as noise (tests/core/test_held_out.py), and the reference alone took three
quarters of a thesis bake's estimate. Figures: docs/adaptive.md, "The self-estimate".
"""

from __future__ import annotations

import numpy as np

from . import estimate, light_models
from .spatial import NEIGHBOURS, CellIndex


def near_pairs(positions_m: np.ndarray, receiver_m: np.ndarray,
               radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Every (receiver (p,), texel (p,)) int64 pair closer than radius_m: positions_m (n, 3)
    m the texels, receiver_m (m, 3) m."""
    if len(positions_m) == 0 or len(receiver_m) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    index = CellIndex(positions_m, radius_m)
    found = [index.pairs_near(receiver_m, offset) for offset in NEIGHBOURS]
    rows = np.concatenate([row for row, _ in found])
    texels = index.order[np.concatenate([at for _, at in found])]
    apart = positions_m[texels] - receiver_m[rows]
    close = np.einsum("ij,ij->i", apart, apart) < radius_m ** 2
    return rows[close], texels[close]


def pair_irradiance(positions_m, normals, flux_w, receiver_m, receiver_normal, rows, texels,
                    texel_size_m: float) -> np.ndarray:
    """(p,) W/m²: what texel texels[i]'s light (a Lambertian point just off it, as
    estimate._reference_rows places it) gives receiver rows[i]. flux_w : (n,) W."""
    light_m = positions_m[texels] + normals[texels] * (light_models.AREA_OFFSET_TEXELS
                                                         * texel_size_m)
    apart = receiver_m[rows] - light_m
    d2 = np.maximum(np.einsum("ij,ij->i", apart, apart), 1e-30)
    emitted = np.maximum(np.einsum("ij,ij->i", normals[texels], apart), 0.0)
    received = np.maximum(-np.einsum("ij,ij->i", receiver_normal[rows], apart), 0.0)
    return flux_w[texels] / np.pi * emitted * received / (d2 * (d2 + texel_size_m ** 2))


def texel_side(members: np.ndarray, starts: np.ndarray, positions_m, normals, flux_w,
               receiver_m, receiver_normal, texel_size_m: float) -> np.ndarray:
    """(k, m) W/m²: per cluster, its texels' irradiance at the receivers, each texel one
    Lambertian light: exact within NEAR_TEXELS of a receiver, a sample (HELD_OUT_SAMPLES)
    scaled to the rest of the cluster's flux beyond. members, starts :
    texel indices grouped by cluster, each group in ascending key order, and where each group
    begins; flux_w : (n,) W per texel (channel sum)."""
    counts = np.diff(np.append(starts, len(members)))
    per_cluster = np.maximum(estimate.HELD_OUT_SAMPLES,
                             np.ceil(counts * estimate.FAR_SHARE).astype(np.int64))
    s_members, s_group, scale, cluster_flux = estimate.samples(members, starts, flux_w,
                                                               per_cluster)
    sums = estimate.texel_sums(s_members, s_group, positions_m, normals, flux_w, receiver_m,
                               receiver_normal, texel_size_m)
    side = scale[:, None] * sums
    m, n = len(receiver_m), len(positions_m)
    rows, texels = near_pairs(positions_m, receiver_m, estimate.NEAR_TEXELS * texel_size_m)
    cluster = estimate.cluster_of(members, starts, n)[texels]
    rows, texels, cluster = rows[cluster >= 0], texels[cluster >= 0], cluster[cluster >= 0]
    if len(rows) == 0:
        return side
    entries, slot = np.unique(cluster * m + rows, return_inverse=True)
    entry_cluster, entry_row = entries // m, entries % m
    sampled = np.zeros(n, dtype=bool)
    sampled[s_members] = True
    light = pair_irradiance(positions_m, normals, flux_w, receiver_m, receiver_normal, rows,
                            texels, texel_size_m)
    near, near_sampled, flux_near, flux_near_sampled = (
        np.bincount(slot, weights=weights, minlength=len(entries))
        for weights in (light, light * sampled[texels], flux_w[texels],
                        flux_w[texels] * sampled[texels]))
    sample_flux = cluster_flux / np.where(scale > 0.0, scale, 1.0)
    far_sampled = sample_flux[entry_cluster] - flux_near_sampled
    # Where every sample is near (a cluster mostly within reach), nothing stands for the
    # texels beyond: they are left out, as texels far from any sample are.
    far_scale = np.where(far_sampled > 1e-12 * sample_flux[entry_cluster],
                         (cluster_flux[entry_cluster] - flux_near)
                         / np.where(far_sampled > 0.0, far_sampled, 1.0), 0.0)
    side[entry_cluster, entry_row] = near + far_scale * (sums[entry_cluster, entry_row]
                                                         - near_sampled)
    return side


def held_out_error(members, starts, light_m, direction, positions_m, normals, flux_w,
                   receiver_m, receiver_normal, model: str, area_m2, texel_size_m: float,
                   visibility: np.ndarray | None = None, rectangles=None,
                   returned_share: np.ndarray | None = None) -> float:
    """Estimated error (fraction): sum_r |sum_c light_c - texels_c| / sum_r sum_c texels_c
    at the receivers (m, 3), texels_c from texel_side. light_m, direction : (k, 3) each
    cluster's light on its surface and its axis; area_m2 : (k,); visibility : (k,) the share
    of each light's flux that gets out (estimate.cluster_visibility), None for all of it;
    rectangles as in estimate.light_irradiance; returned_share : (k,) the share of each
    light's flux its return light sends back the other way from the same place
    (returning.py), None for none; the rest as texel_side."""
    side = texel_side(members, starts, positions_m, normals, flux_w, receiver_m,
                      receiver_normal, texel_size_m)
    light_flux = np.add.reduceat(flux_w[members], starts)
    if visibility is not None:
        light_flux = light_flux * visibility
    share = np.zeros(len(light_m)) if returned_share is None else returned_share
    light = estimate.light_irradiance(light_m, direction, light_flux * (1.0 - share), model,
                                      area_m2, texel_size_m, receiver_m, receiver_normal,
                                      rectangles)
    if np.any(share > 0.0):
        light += _returned(light_m, direction, light_flux * share, model, area_m2,
                           texel_size_m, receiver_m, receiver_normal, rectangles)
    return estimate.relative_error((light - side).sum(axis=0), side.sum(axis=0))


def _returned(light_m, direction, flux_w, model, area_m2, texel_size_m, receiver_m,
              receiver_normal, rectangles) -> np.ndarray:
    """(k, m) W/m² of the return lights: each at its light's emitted place, turned round."""
    offset_m, _ = light_models.geometry(model, area_m2, texel_size_m)
    if rectangles is not None:
        offset_m = offset_m + rectangles[0]
    # light_irradiance moves a light along its axis by the offset: from twice as far out,
    # turned round, it lands where its partner is emitted.
    start_m = light_m + direction * (2.0 * offset_m)[:, None]
    turned = None if rectangles is None else (rectangles[0], rectangles[1], rectangles[2])
    return estimate.light_irradiance(start_m, -direction, flux_w, model, area_m2,
                                     texel_size_m, receiver_m, receiver_normal, turned)
