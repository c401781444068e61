"""What the sun's view frames: the level, not the strays around it. NumPy, no bpy.

The sun's orthographic view is fitted to a box, and its texels shrink as the box grows: a
forgotten 1 cm cube 2 km from an 8 m level would leave the level a handful of texels. So
the box is either the artist's bake volume (an object whose bounds say what to bake, as
Unreal's Lightmass Importance Volume does) or the bulk of the level's surface: the largest
objects holding CORE_AREA_SHARE of the surface, plus every smaller object that does not
stretch that core's diagonal by more than STRAY_STRETCH. Objects with non-finite or
absurdly distant bounds (a bad import) are never framed.

Geometry outside the frame still renders in the sun's view where the view sees it, so it
still shadows what lies inside; its texels are dropped (Framing.outside).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .decisions import Decision

CORE_AREA_SHARE = 0.95
"""The largest objects that together hold this share of the level's surface are its core.
At 0.99 a 30 cm cube 100 m from the 6 m test level (1% of its surface) was core, and the
level kept 474 texels of a 256² view (issue #36)."""
STRAY_STRETCH = 1.5
"""A smaller object that would stretch the core's diagonal by more than this factor is a
stray: it lies well outside the level, and the bake leaves it out and says so."""
MAX_COORDINATE_M = 1e7
"""Bounds beyond 10,000 km of the origin are taken as a broken import, like inf or NaN."""
FEW_TEXELS_SHARE = 0.02
"""A sun's view whose lit texels are fewer than this share of its resolution² is reported,
as a warning that --quiet does not hide (the 474 texels above were 0.7%):
the texels are coarse for the level (a frame stretched by what the bake could not tell is a
stray, such as a large backdrop far away)."""


@dataclass(frozen=True)
class Volume:
    """A bake volume: an object's local bounds (3,) m and its world matrix (4, 4)."""

    name: str
    matrix: np.ndarray
    local_min_m: np.ndarray
    local_max_m: np.ndarray

    @property
    def corners_m(self) -> np.ndarray:
        """(8, 3) m world space, the volume's corners."""
        local = _box_corners(self.local_min_m, self.local_max_m)
        return local @ self.matrix[:3, :3].T + self.matrix[:3, 3]


@dataclass
class Framing:
    """What the sun's view frames, and what was left out of it.

    corners_m : (c, 3) m world space, the corners to frame: the framed objects' bounding
        corners, or the bake volume's.
    depth_corners_m : (d, 3) m, the bounding corners of every object with sane bounds: the
        sun's view starts in front of all of them, so all of them can shadow what is framed.
    boxes_m : (s, 2, 3) m, the lowest and highest corner of every object with sane bounds.
    left_out : (name, why) of each object not framed (a stray, broken bounds, outside the
        volume).
    volume : the bake volume, or None (the bulk of the level is framed).
    """

    corners_m: np.ndarray
    depth_corners_m: np.ndarray
    left_out: list[tuple[str, str]] = field(default_factory=list)
    volume: Volume | None = None
    left_out_area_share: float = 0.0
    boxes_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    farthest: str = ""
    """The framed object without which the frame would shrink the most (the one to look at,
    or to leave out with a bake volume, where the texels come out coarse)."""

    def outside(self, positions_m: np.ndarray, margin_m: float) -> np.ndarray:
        """(n,) bool: positions (n, 3) m world space farther than margin_m outside what is
        framed (the volume's box, or the framed objects' bounding box)."""
        if self.volume is not None:
            inverse = np.linalg.inv(self.volume.matrix)
            local = positions_m @ inverse[:3, :3].T + inverse[:3, 3]
            # The margin in the volume's own units (it may be scaled).
            scale = np.linalg.norm(self.volume.matrix[:3, :3], axis=0)
            pad = margin_m / np.where(scale > 0, scale, 1.0)
            lo, hi = self.volume.local_min_m - pad, self.volume.local_max_m + pad
        else:
            local = positions_m
            lo = self.corners_m.min(axis=0) - margin_m
            hi = self.corners_m.max(axis=0) + margin_m
        return np.any((local < lo) | (local > hi), axis=1)

    def decisions(self) -> list[Decision]:
        """What the framing decided, for the report (none where it framed everything)."""
        if self.volume is None and not self.left_out:
            return []
        whys = {"far outside": "lies far outside the level", "broken bounds":
                "has broken bounds (inf, NaN or beyond 10,000 km)",
                "outside the volume": "lies outside the volume"}
        listed = "; ".join(f"'{name}' {whys[why]}" for name, why in self.left_out[:3])
        more = f"; {len(self.left_out) - 3} more" if len(self.left_out) > 3 else ""
        figures = {"left_out": [name for name, _ in self.left_out],
                   "left_out_area_share": self.left_out_area_share,
                   "volume": self.volume.name if self.volume else ""}
        if self.volume is not None:
            outside = f"; {listed}{more}" if self.left_out else ""
            return [Decision("framing", f"bake volume '{self.volume.name}'",
                             "the sun's view frames the volume; what lies outside still "
                             f"shadows, but gets no lights{outside}", figures)]
        return [Decision("framing", f"{len(self.left_out)} left out",
                         f"{listed}{more} ({self.left_out_area_share:.4%} of the surface): "
                         "no lights for it; set a bake volume to include it", figures)]


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    pick = np.array([[(i >> axis) & 1 for axis in range(3)] for i in range(8)], dtype=bool)
    return np.where(pick, hi, lo)


def frame_level(corners_m: np.ndarray, area_m2: np.ndarray, names: list[str],
                volume: Volume | None = None) -> Framing:
    """What to frame, from each rendering object's world bounding corners (o, 8, 3) m and
    surface area (o,) m²; names (o,) for the report. volume None frames the bulk of the
    level. Raises ValueError when no object has sane bounds."""
    corners = np.asarray(corners_m, np.float64).reshape(-1, 8, 3)
    area = np.nan_to_num(np.asarray(area_m2, np.float64), nan=0.0, posinf=0.0)
    sane = np.all(np.isfinite(corners) & (np.abs(corners) <= MAX_COORDINATE_M), axis=(1, 2))
    left_out = [(names[i], "broken bounds") for i in np.flatnonzero(~sane)]
    if not sane.any():
        raise ValueError("no object that renders has finite bounds")
    depth = corners[sane].reshape(-1, 3)
    boxes = np.stack([corners[sane].min(axis=1), corners[sane].max(axis=1)], axis=1)
    if volume is not None:
        vmin, vmax = volume.corners_m.min(axis=0), volume.corners_m.max(axis=0)
        outside = sane & (np.any(corners.min(axis=1) > vmax, axis=1)
                          | np.any(corners.max(axis=1) < vmin, axis=1))
        left_out += [(names[i], "outside the volume") for i in np.flatnonzero(outside)]
        return Framing(volume.corners_m, depth, left_out, volume,
                       _share(area, outside | ~sane), boxes)
    framed = _bulk(corners, area, sane)
    left_out += [(names[i], "far outside") for i in np.flatnonzero(sane & ~framed)]
    return Framing(corners[framed].reshape(-1, 3), depth, left_out, None,
                   _share(area, ~framed), boxes, _farthest(corners, framed, names))


def _farthest(corners: np.ndarray, framed: np.ndarray, names: list[str]) -> str:
    """The name of the framed object without which the frame would shrink the most (the
    diagonal of the other framed objects' bounds)."""
    rows = np.flatnonzero(framed)
    if len(rows) < 2:
        return names[rows[0]] if len(rows) else ""
    lo, hi = corners[rows].min(axis=1), corners[rows].max(axis=1)  # (f, 3)
    without_lo = _extreme_without(lo, np.min)
    without_hi = _extreme_without(hi, np.max)
    diagonal = np.linalg.norm(without_hi - without_lo, axis=1)
    return names[rows[int(np.argmin(diagonal))]]


def _extreme_without(values: np.ndarray, extreme) -> np.ndarray:
    """(f, 3): per row i, extreme (np.min or np.max) of values (f, 3) over the other rows."""
    sign = 1.0 if extreme is np.max else -1.0
    ordered = np.sort(sign * values, axis=0)
    best, second = ordered[-1], ordered[-2]
    return sign * np.where(sign * values == best, second, best)


def _share(area: np.ndarray, mask: np.ndarray) -> float:
    total = float(area.sum())
    return float(area[mask].sum()) / total if total > 0 else 0.0


def _bulk(corners: np.ndarray, area: np.ndarray, sane: np.ndarray) -> np.ndarray:
    """(o,) bool, the objects framed: the core by surface, and the smaller objects that do
    not stretch the core's diagonal by more than STRAY_STRETCH."""
    candidates = np.flatnonzero(sane)
    total = float(area[candidates].sum())
    if total <= 0.0:  # no surface to weigh by (points, lines): frame everything sane
        return sane.copy()
    order = candidates[np.argsort(-area[candidates], kind="stable")]
    held = np.cumsum(area[order]) / total
    core = order[: int(np.searchsorted(held, CORE_AREA_SHARE)) + 1]
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    core_lo, core_hi = lo[core].min(axis=0), hi[core].max(axis=0)
    diagonal = max(float(np.linalg.norm(core_hi - core_lo)), 1e-9)
    with np.errstate(invalid="ignore", over="ignore"):
        stretched = np.linalg.norm(np.maximum(hi, core_hi) - np.minimum(lo, core_lo), axis=1)
    framed = sane & (stretched <= STRAY_STRETCH * diagonal)
    framed[core] = True
    return framed


def few_texels_decision(texels: int, resolution: int, sun_name: str,
                        farthest: str = "") -> Decision | None:
    """A warning where a sun's view holds few lit texels for its resolution; farthest: the
    framed object reaching farthest out (Framing.farthest), named as the likely cause."""
    share = texels / float(resolution * resolution)
    if texels == 0 or share >= FEW_TEXELS_SHARE:
        return None
    cause = (f"'{farthest}' stretches the frame the most"
             if farthest else "the frame may be stretched by geometry far away")
    return Decision("texel size", "coarse",
                    f"sun '{sun_name}' sees the level in only {texels:,} texels "
                    f"({share:.2%} of {resolution}²; below {FEW_TEXELS_SHARE:.0%}), too few "
                    f"for good lights: {cause}; set a bake volume",
                    {"texels": texels, "resolution": resolution, "share": share,
                     "sun": sun_name, "farthest": farthest})
