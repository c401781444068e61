"""How a cluster of texels becomes one Blender light: its type, power, size and offset.

No bpy here. Two models (docs/light-units.md):
  * SPOT: 180 deg spot, blend 1, radius 0, power 4 x flux, one texel off the surface (the
    thesis's reflective spotlight; glTF KHR_lights_punctual takes it as it is);
  * AREA: a rectangular area light of the cluster's area (area_lights.area_placement shapes and
    turns it; a square without that), power = flux: an exact Lambertian emitter of the
    cluster's flux (profile cos theta instead of the spot's 3c^2 - 2c^3), a small fraction
    of a texel off the surface. Rectangle, not disk: Cycles samples a rectangle
    by its solid angle and a disk by its area, and with MIS off (emit._set_cycles_mis) the
    disks' near field was full of fireflies.
A third, the spot with the radius of the cluster's disk and that far off its surface, lost
to both on every suite scene and was removed. Figures: docs/adaptive.md.
"""

from __future__ import annotations

import numpy as np

from .units import SPOT_180_POWER_PER_FLUX, spot_power_and_color

SPOT, AREA = "SPOT", "AREA"
"""The two light models, the one spelling of each (settings, reports, the panel's enum)."""
LIGHT_MODELS = (SPOT, AREA)

POWER_PER_FLUX = {SPOT: SPOT_180_POWER_PER_FLUX, AREA: 1.0}
"""Blender power (W) per watt of emitted flux by light type: a 180 deg / blend-1 spot emits a
quarter of its power; an area light of spread 180 deg emits its power."""

AREA_OFFSET_TEXELS = 0.05
"""An area light sits this many texels off its surface: enough to clear it in float32 at 20 km
(texels of 0.1 m: 5 mm against 2 mm steps), close enough to light its contacts."""


def blender_type(model: str) -> str:
    """The Blender light type ('SPOT' or 'AREA') of a model."""
    check(model)
    return "AREA" if model == AREA else "SPOT"  # Blender's own names, as it happens


def check(model: str) -> str:
    if model not in LIGHT_MODELS:
        raise ValueError(f"unknown light model {model!r}: use {', '.join(LIGHT_MODELS)}")
    return model


def equal_area_radius_m(area_m2: np.ndarray) -> np.ndarray:
    """Radius (k,) m of a disk of the clusters' surface area (k,) m²."""
    return np.sqrt(np.maximum(np.asarray(area_m2, dtype=np.float64), 0.0) / np.pi)


def square_side_m(area_m2: np.ndarray) -> np.ndarray:
    """Side (k,) m of a square of the clusters' surface area (k,) m²."""
    return np.sqrt(np.maximum(np.asarray(area_m2, dtype=np.float64), 0.0))


def power_and_color(model: str, flux_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Blender power (k,) W and colour (k, 3) (max channel 1) emitting flux_w (k, 3) W.

    A light without flux gets power 0 and colour (1, 1, 1)."""
    spot_power_w, color = spot_power_and_color(flux_w)
    scale = POWER_PER_FLUX[blender_type(model)] / SPOT_180_POWER_PER_FLUX
    return spot_power_w * scale, color


def flux_of(light_type: str, power_w: np.ndarray, color: np.ndarray) -> np.ndarray:
    """Emitted flux (k, 3) W of Blender lights of one type ('SPOT' or 'AREA'), power (k,) W."""
    return (np.asarray(color, dtype=np.float64)
            * (np.asarray(power_w, dtype=np.float64)[:, None] / POWER_PER_FLUX[light_type]))


def geometry(model: str, area_m2: np.ndarray, texel_size_m: float,
             clearance_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per light: (offset along its normal (k,) m, Blender size (k,) m).

    Size is the spot's radius (shadow_soft_size, 0) for spots and, for AREA, the side of a
    square of the cluster's area (emit takes area_lights.area_placement's rectangle instead when
    the batch has one).
    clearance_m : (k,) m an area light must add to clear its own surface
    (area_lights.area_placement); a spot is a point one texel off and needs none.
    """
    area_m2 = np.asarray(area_m2, dtype=np.float64)
    check(model)
    if model == SPOT:
        return np.full(len(area_m2), texel_size_m), np.zeros(len(area_m2))
    offset = np.full(len(area_m2), AREA_OFFSET_TEXELS * texel_size_m)
    if clearance_m is not None:
        offset = offset + clearance_m
    return offset, square_side_m(area_m2)


def emitted_m(model: str, positions_m: np.ndarray, directions: np.ndarray, area_m2: np.ndarray,
              texel_size_m: float, clearance_m: np.ndarray | None = None) -> np.ndarray:
    """Where each light (k, 3) m is emitted: its position on its surface (k, 3) m moved along
    its unit direction (k, 3) by the model's offset (geometry)."""
    offsets_m, _ = geometry(model, area_m2, texel_size_m, clearance_m)
    return positions_m + directions * offsets_m[:, None]


def profile(model: str, cos_theta: np.ndarray) -> np.ndarray:
    """Intensity relative to on-axis at cos_theta (any shape), 0 behind the light."""
    c = np.clip(cos_theta, 0.0, 1.0)
    return c if model == AREA else c * c * (3.0 - 2.0 * c)
