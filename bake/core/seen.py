"""Where the level is seen: receivers on the surfaces the scene's camera looks at. NumPy.

A closed building's inside is a sliver of what the sun lights (the roof, the ground and the
outer walls take the rest), so receivers where the bounce light lands judge a bake by the
outside while the designer looks from inside. The camera's view says where the level is
seen: one ray through each cell of a grid over its frame, and the first surface each ray meets
is a receiver, its normal turned towards the camera. Shadows (shadows.py) and the bake's
self-estimate (estimate.py) judge the lights there too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rays import RayCaster, facing_rays

COLUMNS, ROWS = 48, 32
"""The grid of rays over the camera's frame: 1,536 receivers at most."""


@dataclass(frozen=True)
class View:
    """A camera's view, world space.

    frame_m : (4, 3) m, the corners of the camera's frame as Blender's Camera.view_frame
        gives them (top right, bottom right, bottom left, top left), moved into the world:
        the rays pass through its cells, row 0 at the top.
    eye_m : (3,) m the camera's position (a perspective camera: every ray leaves it), or
        None for an orthographic camera, whose rays leave the frame along `forward`.
    forward : (3,) unit, the way the camera looks.
    name : the camera object's name, for the report.
    """

    frame_m: np.ndarray
    eye_m: np.ndarray | None
    forward: np.ndarray
    name: str = "Camera"


@dataclass(frozen=True)
class Seen:
    """Receivers where the camera looks, relative to a frame origin.

    positions_m : (m, 3) m, the first surface under each grid ray; normals : (m, 3) unit,
    turned towards the camera; cells : (m,) int64, each receiver's grid cell (row-major in a
    grid of shape `grid` (rows, columns)); view : the camera's name; footprint_m : (m,) m,
    or None, the width of each receiver's cell where the ray meets the surface, across the
    ray (what one cell of the camera's view averages over there)."""

    positions_m: np.ndarray
    normals: np.ndarray
    cells: np.ndarray
    grid: tuple[int, int] = (ROWS, COLUMNS)
    view: str = "Camera"
    footprint_m: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.positions_m)


def view_rays(view: View, columns: int = COLUMNS, rows: int = ROWS):
    """(origins (r, 3) m, directions (r, 3) unit) of one ray through the centre of each of
    columns x rows cells of the view's frame, r = columns * rows."""
    u = (np.arange(columns) + 0.5) / columns
    v = (np.arange(rows) + 0.5) / rows
    uu, vv = (grid.ravel()[:, None] for grid in np.meshgrid(u, v))
    # Blender's frame runs top right, bottom right, bottom left, top left: columns go from
    # the left edge to the right, rows from the top down, as an image's pixels do. (Until
    # session 16 the columns ran down the frame: 48 rays across its height, 32 across its
    # width.)
    top_right, bottom_right, bottom_left, top_left = np.asarray(view.frame_m, np.float64)
    points = ((1 - uu) * (1 - vv) * top_left + uu * (1 - vv) * top_right
              + uu * vv * bottom_right + (1 - uu) * vv * bottom_left)
    if view.eye_m is None:
        directions = np.broadcast_to(np.asarray(view.forward, dtype=np.float64), points.shape)
        return points, np.array(directions)
    eye = np.asarray(view.eye_m, dtype=np.float64)
    offset = points - eye
    return np.broadcast_to(eye, points.shape).copy(), offset / np.maximum(
        np.linalg.norm(offset, axis=1, keepdims=True), 1e-12)


def seen_receivers(rays: RayCaster, view: View, distance_m: float, origin_m: np.ndarray,
                   columns: int = COLUMNS, rows: int = ROWS) -> Seen:
    """The first surface under each of the view's grid rays within distance_m (m), relative
    to origin_m (3,) m; rays that meet nothing give no receiver."""
    origins, directions = view_rays(view, columns, rows)
    hit, locations, normals = rays.cast(origins, directions, distance_m)
    facing = facing_rays(normals, directions)
    return Seen(locations[hit] - np.asarray(origin_m, dtype=np.float64), facing[hit],
                np.flatnonzero(hit), (rows, columns), view.name,
                _footprint_m(view, columns, origins[hit], locations[hit]))


def _footprint_m(view: View, columns: int, origins_m: np.ndarray,
                 locations_m: np.ndarray) -> np.ndarray:
    """(r,) m a cell's width at each hit (r, 3) m of rays from origins_m (r, 3) m: the
    frame's cell width, grown with the distance along the view for a perspective camera."""
    frame = np.asarray(view.frame_m, dtype=np.float64)
    cell_m = np.linalg.norm(frame[0] - frame[3]) / columns  # top right to top left
    if view.eye_m is None:
        return np.full(len(locations_m), cell_m)
    forward = np.asarray(view.forward, dtype=np.float64)
    frame_depth_m = float((frame.mean(axis=0) - np.asarray(view.eye_m, np.float64)) @ forward)
    depth_m = (locations_m - origins_m) @ forward
    return cell_m * np.abs(depth_m) / max(abs(frame_depth_m), 1e-12)


def shifted(seen: Seen, offset_m: np.ndarray) -> Seen:
    """The same receivers, positions moved by -offset_m (3,) m: into another frame."""
    return Seen(seen.positions_m - np.asarray(offset_m, dtype=np.float64), seen.normals,
                seen.cells, seen.grid, seen.view, seen.footprint_m)
