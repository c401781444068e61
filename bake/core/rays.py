"""What the bake's ray casts need from a level, and the offsets that keep a ray off the
surface it leaves. NumPy, no bpy: bake/blender/surfaces.py answers the casts in Blender."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class RayCaster(Protocol):
    """The surfaces a level renders, as the core's ray casts see them (world space, m)."""

    def cast(self, origins_m: np.ndarray, directions: np.ndarray,
             distance_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """cast_from, each ray starting offset_m(origins_m) along its direction from
        origins_m."""

    def offset_m(self, points_m: np.ndarray) -> float:
        """How far (m) rays from these world-space points (r, 3) start off them: ray_offset_m
        of the points in the frame the casts are made in, so that the same level gives the
        same rays wherever it stands in the world."""

    def cast_from(self, starts_m: np.ndarray, directions: np.ndarray,
                  distance_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(hit (r,) bool, locations (r, 3) m, normals (r, 3) of the surfaces' fronts) of
        rays from starts_m (r, 3) m along directions (r, 3) unit vectors, each travelling at
        most distance_m (a number, or (r,) m); zeros where a ray hits nothing."""


EPSILON_M = 1e-4
"""Rays start at least this far along their direction and the texel's normal (ray_offset_m)."""
FLOAT32_STEPS = 4
"""...and at least this many float32 steps of their coordinates (ray_offset_m)."""


def ray_offset_m(points_m: np.ndarray) -> float:
    """How far (m) rays from these world-space points (r, 3) m start off them: EPSILON_M, or
    FLOAT32_STEPS float32 steps at their largest coordinate where that is more. Blender holds
    positions in float32: 20 km from the origin a step is 2 mm, and a ray started 0.1 mm off
    its surface could start behind it and hit that surface (an adaptive bake there estimated
    35 % error against 6 % at the origin, and split its clusters after that)."""
    points_m = np.asarray(points_m, dtype=np.float64)
    if points_m.size == 0:
        return EPSILON_M
    largest = np.float32(min(float(np.abs(points_m).max()), 3e38))
    return max(EPSILON_M, FLOAT32_STEPS * float(np.spacing(largest)))


def facing_rays(hit_normals: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """The hit surfaces' normals (r, 3), each turned to face the ray (r, 3) that hit it."""
    return np.where(np.einsum("ij,ij->i", hit_normals, directions)[:, None] > 0.0,
                    -hit_normals, hit_normals)
