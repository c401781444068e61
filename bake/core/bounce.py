"""Further bounces (the thesis's future work), the NumPy part: no bpy here.

Each bounce's lights light the scene in turn. A panoramic (equirectangular) Cycles camera at
the centre of a group of those lights sees the surfaces they reach; from its passes every
pixel is a texel of the next bounce that reflects

    flux = albedo x pi x DiffDir x area,   area = pixel solid angle x distance² / |cos|,

(DiffDir holds irradiance / pi; docs/light-units.md), with |cos| the angle between the
view ray and the surface normal, clamped at grazing views. Those texels are clustered like a
reflective shadow map into the next bounce's lights.

Whether a further bounce is worth it is estimated before rendering: the light a bounce puts on
the receivers, relative to the first bounce's, is about (the previous bounce's fraction) x
(the receivers' albedo) x (how much of the light reflected where the previous bounce's light
lands hits geometry again: the lit region's enclosure, from ray casts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .decisions import Decision

MAX_BOUNCES = 4
"""The most bounces a bake simulates (the first, from the sun, included)."""

DEFAULT_THRESHOLD = 0.05
"""A further bounce is simulated when its estimated light on the receivers is more than this
fraction of the first bounce's."""

MIN_COS_VIEW = 0.1
"""A pixel that sees its surface at a grazing angle covers distance² x solid angle / cos of
it; below this cosine the area is clamped (the pixel's flux is then underestimated; the
capture reports how much of the flux such pixels carry)."""


def equirect_row_solid_angle_sr(height: int, width: int) -> np.ndarray:
    """Solid angle (height,) sr of one pixel in each row of a full-sphere equirectangular
    image (latitude +90° at the top row's upper edge to -90° at the bottom); sums to 4 pi over
    the image."""
    edges = np.pi / 2.0 - np.pi * np.arange(height + 1) / height
    return (2.0 * np.pi / width) * (np.sin(edges[:-1]) - np.sin(edges[1:]))


@dataclass(frozen=True)
class BounceTexels:
    """Surfaces a group of lights reaches, seen from its panoramic camera.

    positions_m : (n, 3) metres; normals : (n, 3) unit, facing the camera.
    flux_w : (n, 3) reflected flux, W per RGB channel (albedo x received).
    received_w : (n, 3) flux the surface receives from the group's lights, W per channel.
    surface_area_m2 : (n,) surface each pixel covers.
    albedo : (n, 3) diffuse colour.
    grazing : (n,) bool, pixels whose area was clamped (MIN_COS_VIEW).
    pixel_index : (n,) row-major index into the panoramic image.
    """

    positions_m: np.ndarray
    normals: np.ndarray
    flux_w: np.ndarray
    received_w: np.ndarray
    surface_area_m2: np.ndarray
    albedo: np.ndarray
    grazing: np.ndarray
    pixel_index: np.ndarray

    @property
    def count(self) -> int:
        return len(self.positions_m)

    def without(self, drop: np.ndarray) -> "BounceTexels":
        keep = ~np.asarray(drop, dtype=bool)
        return BounceTexels(*(getattr(self, name)[keep] for name in (
            "positions_m", "normals", "flux_w", "received_w", "surface_area_m2", "albedo",
            "grazing", "pixel_index")))

    def scaled(self, factor: float) -> "BounceTexels":
        """The same texels with flux and received flux times factor."""
        return BounceTexels(self.positions_m, self.normals, self.flux_w * factor,
                            self.received_w * factor, self.surface_area_m2, self.albedo,
                            self.grazing, self.pixel_index)

    @staticmethod
    def concatenate(parts: list["BounceTexels"]) -> "BounceTexels":
        if not parts:
            return BounceTexels(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                                np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)),
                                np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64))
        return BounceTexels(*(np.concatenate([getattr(part, name) for part in parts]) for name in (
            "positions_m", "normals", "flux_w", "received_w", "surface_area_m2", "albedo",
            "grazing", "pixel_index")))


def reflected_texels(positions_m: np.ndarray, normals: np.ndarray, albedo: np.ndarray,
                     diffuse_direct: np.ndarray, camera_m: np.ndarray,
                     solid_angle_sr: np.ndarray, pixel_index: np.ndarray | None = None,
                     min_cos: float = MIN_COS_VIEW) -> BounceTexels:
    """Texels of the next bounce from a panoramic camera's passes, one per surface pixel.

    positions_m, normals, albedo, diffuse_direct : (n, 3) the Position, Normal, DiffCol and
    DiffDir passes at the pixels that see a surface (DiffDir = irradiance / pi from the lights
    that render). camera_m : (3,) the camera's position, in the positions' frame.
    solid_angle_sr : (n,) each pixel's solid angle. Pixels that receive no light, or whose
    passes are not finite, are left out.
    """
    positions_m = np.asarray(positions_m, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    albedo = np.clip(np.asarray(albedo, dtype=np.float64), 0.0, None)
    diffuse_direct = np.clip(np.asarray(diffuse_direct, dtype=np.float64), 0.0, None)
    n = len(positions_m)
    pixel_index = np.arange(n) if pixel_index is None else np.asarray(pixel_index)
    view = positions_m - np.asarray(camera_m, dtype=np.float64)
    distance2 = np.einsum("ij,ij->i", view, view)
    length = np.linalg.norm(normals, axis=1)
    finite = (np.all(np.isfinite(positions_m), axis=1) & np.all(np.isfinite(normals), axis=1)
              & np.all(np.isfinite(albedo), axis=1) & np.all(np.isfinite(diffuse_direct), axis=1)
              & (length > 1e-6) & (distance2 > 0.0))
    safe_length = np.where(finite, length, 1.0)
    unit = normals / safe_length[:, None]
    distance = np.sqrt(np.where(finite, distance2, 1.0))
    facing = np.einsum("ij,ij->i", unit, view) / distance  # cos, negative facing the camera
    unit = np.where(facing[:, None] > 0.0, -unit, unit)  # the side the camera (and lights) see
    cos_view = np.abs(facing)
    grazing = cos_view < min_cos
    area_m2 = solid_angle_sr * distance * distance / np.maximum(cos_view, min_cos)
    received_w = np.pi * diffuse_direct * area_m2[:, None]
    flux_w = albedo * received_w
    keep = finite & (received_w.max(axis=1) > 0.0)
    return BounceTexels(positions_m[keep], unit[keep], flux_w[keep], received_w[keep],
                        area_m2[keep], albedo[keep], grazing[keep], pixel_index[keep])


def flux_weighted_albedo(flux_w: np.ndarray, albedo: np.ndarray) -> float:
    """Mean albedo of texels (n, 3) weighted by the flux (n, 3) they reflect, over all three
    channels (0 when nothing reflects)."""
    flux_w = np.asarray(flux_w, dtype=np.float64)
    total = float(flux_w.sum())
    return float((np.asarray(albedo, dtype=np.float64) * flux_w).sum() / total) if total > 0 else 0.0


def light_groups(positions_m: np.ndarray, directions: np.ndarray, flux_w: np.ndarray,
                 count: int, level_size_m: float, iterations: int = 8) -> np.ndarray:
    """Labels (k,) int64 in 0..groups-1: lights grouped by position and facing (flux-weighted
    k-means, seeded deterministically at the strongest light and then the farthest ones).

    A group's panoramic camera sits at its flux-weighted centre, so a group should not mix
    lights that face different ways: unit directions count as positions level_size_m apart.
    positions_m, directions, flux_w : (k, 3).
    """
    k = len(positions_m)
    count = max(1, min(int(count), k))
    weight = np.asarray(flux_w, dtype=np.float64).sum(axis=1)
    features = np.hstack([np.asarray(positions_m, dtype=np.float64),
                          np.asarray(directions, dtype=np.float64) * level_size_m])
    seeds = [int(np.argmax(weight))]
    nearest2 = np.sum((features - features[seeds[0]]) ** 2, axis=1)
    while len(seeds) < count:
        seeds.append(int(np.argmax(nearest2 * (weight > 0.0))))
        if nearest2[seeds[-1]] <= 0.0:
            seeds.pop()
            break
        nearest2 = np.minimum(nearest2, np.sum((features - features[seeds[-1]]) ** 2, axis=1))
    centres = features[seeds]
    labels = np.zeros(k, dtype=np.int64)
    for _ in range(iterations):
        distance2 = np.sum((features[:, None, :] - centres[None, :, :]) ** 2, axis=2)
        labels = np.argmin(distance2, axis=1)
        for group in range(len(centres)):
            member = labels == group
            total = weight[member].sum()
            if total > 0.0:
                centres[group] = (features[member] * weight[member, None]).sum(axis=0) / total
    # Groups that ended up empty are dropped and the labels made contiguous.
    _, labels = np.unique(labels, return_inverse=True)
    return labels.astype(np.int64)


def _spot_directions(count: int, rng: np.random.Generator) -> np.ndarray:
    """Directions (count, 3) round +Z distributed as a 180°/blend-1 spot's intensity
    smoothstep(cos) (docs/light-units.md), by rejection from cosine-weighted ones."""
    local = np.zeros((0, 3))
    while len(local) < count:
        u1, u2, u3 = rng.random((3, 4 * count + 16))
        cos = np.sqrt(u1)  # cosine-weighted
        accept = u3 < (3.0 * cos - 2.0 * cos * cos) / 1.125  # smoothstep(c) / c, max 1.125
        sin = np.sqrt(1.0 - cos * cos)
        phi = 2.0 * np.pi * u2
        batch = np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=1)[accept]
        local = np.vstack([local, batch])
    return local[:count]


def emitted_rays(positions_m: np.ndarray, directions: np.ndarray, flux_w: np.ndarray,
                 count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Rays (origins (count, 3) m, directions (count, 3) unit) distributed as the light that
    180°/blend-1 spot lights emit: a light is picked in proportion to its flux and a
    direction from its intensity profile. Deterministic for a seed."""
    weight = np.asarray(flux_w, dtype=np.float64).sum(axis=1)
    if len(weight) == 0 or weight.sum() <= 0.0 or count < 1:
        return np.zeros((0, 3)), np.zeros((0, 3))
    rng = np.random.default_rng(seed)
    picked = rng.choice(len(weight), size=count, p=weight / weight.sum())
    rays = around(_spot_directions(count, rng), np.asarray(directions, dtype=np.float64)[picked])
    return np.asarray(positions_m, dtype=np.float64)[picked], rays


def rays_per_light(positions_m: np.ndarray, directions: np.ndarray, per_light: int,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """per_light rays from every light (k, 3), distributed as its light: (origins (k*m, 3),
    directions (k*m, 3), the light of each ray (k*m,) int64). Deterministic for a seed."""
    k = len(positions_m)
    owner = np.repeat(np.arange(k), per_light)
    rays = around(_spot_directions(k * per_light, np.random.default_rng(seed)),
                   np.asarray(directions, dtype=np.float64)[owner])
    return np.asarray(positions_m, dtype=np.float64)[owner], rays, owner


def reflected_rays(normals: np.ndarray, seed: int = 0) -> np.ndarray:
    """One cosine-weighted direction (m, 3) round each unit normal (m, 3): the directions
    diffuse (Lambertian) reflection sends light in. Deterministic for a seed."""
    normals = np.asarray(normals, dtype=np.float64)
    u1, u2 = np.random.default_rng(seed).random((2, len(normals)))
    cos, phi = np.sqrt(u1), 2.0 * np.pi * u2
    sin = np.sqrt(1.0 - cos * cos)
    return around(np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=1), normals)


def around(local: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Directions (m, 3) given in a frame whose +Z is each normal (m, 3), in world space."""
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    tangent = np.cross(helper, normals)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    bitangent = np.cross(normals, tangent)
    return local[:, :1] * tangent + local[:, 1:2] * bitangent + local[:, 2:] * normals


def bounce_decision(bounce: int, estimate: float, threshold: float, figures: dict,
                    reason: str = "") -> Decision:
    """The decision on one further bounce: simulated when the estimated fraction of the first
    bounce's light on the receivers exceeds the threshold. reason: why the estimate is what
    it is, in a few words."""
    simulated = estimate > threshold
    why = (f"estimated {estimate:.1%} of the first bounce's light on the receivers, "
           f"{'above' if simulated else 'not above'} the {threshold:.0%} threshold")
    if reason:
        why += f"; {reason}"
    return Decision(effect=f"bounce {bounce}", decided="simulated" if simulated else "skipped",
                    why=why, figures={"estimated_fraction": estimate, "threshold": threshold,
                                      **figures})
