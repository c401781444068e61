"""The reflective shadow map (RSM) as plain arrays: the hand-over from capture to clustering.

No bpy here. A texel is one sample of the first surface the sun's rays hit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A texel's surface area is its sun-perpendicular footprint divided by cos(theta). At grazing
# incidence that ratio diverges; the stored area is clamped here. Flux does not depend on it.
MIN_COS_INCIDENCE = 0.05


@dataclass(frozen=True)
class ReflectiveShadowMap:
    """Lit texels of one sun, in world space.

    positions_m : ndarray, shape (n, 3), float64, metres (world space).
    normals : ndarray, shape (n, 3), float64, unit length, each facing the sun.
    flux_w : ndarray, shape (n, 3), float64, reflected flux per texel in W per RGB channel
        (albedo x sun strength x sun colour x texel footprint).
    surface_area_m2 : ndarray, shape (n,), float64, the surface area each texel covers.
    texel_size_m : float, edge of one square texel perpendicular to the sun.
    sun_direction : ndarray, shape (3,), unit vector the sun's light travels along.
    resolution : int, texels along each side of the map.
    sun_name : str, the sun lamp object's name.
    """

    positions_m: np.ndarray
    normals: np.ndarray
    flux_w: np.ndarray
    surface_area_m2: np.ndarray
    texel_size_m: float
    sun_direction: np.ndarray
    resolution: int
    sun_name: str

    def __post_init__(self):
        n = len(self.positions_m)
        for name in ("positions_m", "normals", "flux_w"):
            arr = getattr(self, name)
            if arr.shape != (n, 3):
                raise ValueError(f"{name} must have shape ({n}, 3), got {arr.shape}")
        if self.surface_area_m2.shape != (n,):
            raise ValueError(f"surface_area_m2 must have shape ({n},), got {self.surface_area_m2.shape}")

    @property
    def texel_count(self) -> int:
        return len(self.positions_m)

    def without(self, drop: np.ndarray) -> "ReflectiveShadowMap":
        """The map without the texels flagged in drop (n,) bool."""
        keep = ~drop
        return ReflectiveShadowMap(
            positions_m=self.positions_m[keep], normals=self.normals[keep],
            flux_w=self.flux_w[keep], surface_area_m2=self.surface_area_m2[keep],
            texel_size_m=self.texel_size_m, sun_direction=self.sun_direction,
            resolution=self.resolution, sun_name=self.sun_name)

    @property
    def total_flux_w(self) -> np.ndarray:
        """Summed flux, shape (3,), W per RGB channel."""
        return self.flux_w.sum(axis=0)


def surface_area_from_footprint(normals: np.ndarray, sun_direction: np.ndarray,
                                footprint_m2: float) -> np.ndarray:
    """Surface area per texel, shape (n,), m², from the footprint perpendicular to the sun.

    normals : (n, 3) unit, facing the sun; sun_direction : (3,) unit, direction light travels.
    """
    cos_incidence = np.clip(-(normals @ sun_direction), MIN_COS_INCIDENCE, 1.0)
    return footprint_m2 / cos_incidence
