"""The level's surfaces that render, in one BVH tree: what the bake's ray casts hit (bpy).

Receivers, return rays, covered area lights, the self-estimate and the further bounces all
cast rays against the level. scene.ray_cast would serve them, but it visits every object in
the view layer on every ray, lights included, so a re-bake among the previous bake's lights
paid for every one of them. It also sees what the viewport shows, so a helper hidden for
render would stop rays that the renders let through, and a wall hidden in the viewport would
not. One tree of the triangles that render, built once per bake, costs the same whatever the
scene holds besides, and holds what renders, shown or not.

The triangles are held relative to the level's centre: Blender keeps a tree's coordinates in
float32, and a level 20 km from the origin would otherwise hold its vertices to 2 mm. The
tree holds every instance's triangles; a level with more than MAX_TRIANGLES of them is ray
cast with scene.ray_cast as before (_ViewportRays), and the bake says so.

Figures (benchmarks/rebake_rays.py: rays with and without 2,000 lights, re-bakes, instanced
levels): docs/performance.md, "Ray casts".
"""

from __future__ import annotations

import contextlib
import gc

import bpy
import numpy as np
from mathutils import Vector
from mathutils.bvhtree import BVHTree

from ..core.rays import ray_offset_m
from . import capture

_MESHABLE = {"CURVE", "SURFACE", "FONT", "META"}
"""Object types that render as the mesh Blender makes of them (Object.to_mesh)."""


def _triangulated(mesh: bpy.types.Mesh) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (v, 3) in the mesh's space, triangles (t, 3) indices into them)."""
    co = np.empty(3 * len(mesh.vertices), dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    mesh.calc_loop_triangles()
    corners = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", corners)
    return co.reshape(-1, 3), corners.reshape(-1, 3)


MAX_TRIANGLES = 8_000_000
"""At most this many triangles (instances counted each time) go into the tree: about 1.5 GB
of tree, 3 GB while it is built, 13 s (measured 1.7 s and 370 MB for 1,000,000). A level
with more, such as dense instanced scatter, is ray cast with scene.ray_cast (_ViewportRays)."""


def rendered_triangles(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
                       origin_m: np.ndarray, max_triangles: int):
    """(vertices (v, 3) m relative to origin_m, triangles (t, 3) indices into them) of every
    surface that renders in the view layer, as evaluated: modifiers, geometry nodes,
    instances, curves, text, surfaces and metaballs as Blender meshes them, and what the
    viewport hides (capture.rendered_instances). A mirrored instance's triangles are wound
    back, so that each keeps the side it renders as front. None if there are more than
    max_triangles."""
    origin_m = np.asarray(origin_m, dtype=np.float64)
    meshes: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    vertices, triangles, count, triangle_count = [], [], 0, 0
    for ob, matrix, hidden in capture.rendered_instances(view_layer, depsgraph):
        if ob.type == "MESH":
            key = ob.data.as_pointer()  # instances of one mesh share its triangulation
            if key not in meshes:
                meshes[key] = _triangulated(ob.data)
        elif hidden and ob.type in _MESHABLE:
            # A curve or text the viewport hides has no mesh instance of its own.
            key = ob.as_pointer()
            meshes[key] = _triangulated(ob.to_mesh())
            ob.to_mesh_clear()
        else:
            continue
        co, corners = meshes[key]
        if len(corners) == 0:
            continue
        triangle_count += len(corners)
        if triangle_count > max_triangles:
            return None
        linear = matrix[:3, :3]
        vertices.append(co @ linear.T + (matrix[:3, 3] - origin_m))
        triangles.append((corners[:, ::-1] if np.linalg.det(linear) < 0.0 else corners) + count)
        count += len(co)
    if not triangles:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(vertices), np.concatenate(triangles)


class RenderedSurfaces:
    """Ray casts against the surfaces that render in a view layer (rendered_triangles). The
    tree is built on the first cast, so that a bake holds it only after its capture's render
    (0.2-0.3 s for the monastery's 125,000 triangles); the lights a bake emits change nothing
    in it. Over max_triangles, or where the copies for the tree do not fit in memory, the
    rays go to scene.ray_cast instead (_ViewportRays)."""

    def __init__(self, view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
                 origin_m: np.ndarray, max_triangles: int | None = None):
        """origin_m : (3,) m, world space, near the level's centre (capture.render_origin);
        max_triangles : MAX_TRIANGLES unless given."""
        self.origin_m = np.asarray(origin_m, dtype=np.float64)
        self.max_triangles = MAX_TRIANGLES if max_triangles is None else int(max_triangles)
        self._view_layer, self._depsgraph = view_layer, depsgraph
        self.view_layer_name = view_layer.name
        self._tree, self._viewport = None, None
        self.tree: bool | None = None
        """True once built as a tree, False once cast through scene.ray_cast, None before
        the first cast."""
        self.triangle_count = 0

    def build(self) -> "RenderedSurfaces":
        """Build now, if no cast has yet (a benchmark times it); returns self."""
        if self.tree is not None:
            return self
        try:
            found = rendered_triangles(self._view_layer, self._depsgraph, self.origin_m,
                                       self.max_triangles)
            if found is not None and len(found[1]):
                self._tree = BVHTree.FromPolygons(found[0].tolist(), found[1].tolist(),
                                                  all_triangles=True)
        except MemoryError:  # the copies for the tree do not fit: cast as Blender does
            found, self._tree = None, None
        self.tree = found is not None
        if found is None:
            self._viewport = _ViewportRays(self._depsgraph)
        else:
            self.triangle_count = len(found[1])
        return self

    def first_hit(self, start_m: np.ndarray, direction: np.ndarray,
                  distance_m: float) -> tuple[bool, np.ndarray, np.ndarray]:
        """(found, location (3,) m world space, normal (3,) of the surface's front) of the
        first surface along one ray from exactly start_m (3,) m world space, direction (3,)
        a unit vector, within distance_m."""
        hit, locations, normals = self.cast_from(np.reshape(start_m, (1, 3)),
                                                 np.reshape(direction, (1, 3)), distance_m)
        return bool(hit[0]), locations[0], normals[0]

    def cast(self, origins_m: np.ndarray, directions: np.ndarray,
             distance_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """cast_from, each ray starting offset_m (of all the origins) along its direction
        from origins_m (r, 3) m world space, so that it does not hit the surface it leaves."""
        origins_m = np.asarray(origins_m, dtype=np.float64)
        directions = np.asarray(directions, dtype=np.float64)
        return self.cast_from(origins_m + directions * self.offset_m(origins_m), directions,
                              distance_m)

    def offset_m(self, points_m: np.ndarray) -> float:
        """ray_offset_m of world points (r, 3) m in the frame the casts are made in: the
        tree's, relative to origin_m, or world space where scene.ray_cast answers them. A
        level 40 km out then starts its rays as far off its surfaces as at the origin (4
        float32 steps of world coordinates there are 16 mm, and moved landing receivers
        and the adaptive splits after them)."""
        self.build()
        points_m = np.asarray(points_m, dtype=np.float64)
        return ray_offset_m(points_m if self._viewport is not None else points_m - self.origin_m)

    def cast_from(self, starts_m: np.ndarray, directions: np.ndarray,
                  distance_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(hit (r,) bool, locations (r, 3) m world space, normals (r, 3) of the surfaces'
        fronts) of rays from starts_m (r, 3) m world space along directions (r, 3) unit
        vectors, each travelling at most distance_m (a number, or (r,) m); zeros where a ray
        hits nothing."""
        starts_m = np.asarray(starts_m, dtype=np.float64).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        reach_m = np.broadcast_to(np.asarray(distance_m, dtype=np.float64), len(starts_m))
        hit = np.zeros(len(starts_m), dtype=bool)
        locations, normals = np.zeros((len(starts_m), 3)), np.zeros((len(starts_m), 3))
        self.build()
        # The tree holds the level relative to origin_m; scene.ray_cast takes world space.
        caster, shift_m = ((self._viewport, np.zeros(3)) if self._viewport is not None
                           else (self._tree, self.origin_m))
        if caster is None:
            return hit, locations, normals
        live = np.flatnonzero(reach_m > 0.0)
        with _collector_paused():
            found = list(map(caster.ray_cast, (starts_m[live] - shift_m).tolist(),
                             directions[live].tolist(), reach_m[live].tolist()))
            got = np.fromiter((result[0] is not None for result in found), dtype=bool,
                              count=len(found))
            flat = np.array([(*location, *normal) for location, normal, _, _ in found
                             if location is not None], dtype=np.float64).reshape(-1, 6)
        rows = live[got]
        hit[rows], locations[rows], normals[rows] = True, flat[:, :3], flat[:, 3:]
        locations[hit] += shift_m
        return hit, locations, normals


@contextlib.contextmanager
def _collector_paused():
    """Python's cyclic garbage collector off for a batch of casts. Each cast makes a tuple
    and two Vectors, and the collections those allocations set off scan all of Blender's
    Python objects: a third of a batch's time (benchmarks/ray_cast_rate.py). The batch makes
    no cycles; the collector is back on, if it was on, when the batch ends or fails."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


class _ViewportRays:
    """scene.ray_cast for a level too big for one tree. It sees what the viewport shows: it
    visits every object on every ray, lights included, and misses what the viewport hides;
    a ray passes on through surfaces that do not render (at most MAX_PASSES)."""

    MAX_PASSES = 8

    def __init__(self, depsgraph: bpy.types.Depsgraph):
        self._scene, self._depsgraph = depsgraph.scene, depsgraph
        self._renders: dict[int, bool] = {}

    def _rendering(self, ob: bpy.types.Object) -> bool:
        """Not hidden for render, in at least one collection that is not (excluded
        collections count: an instanced collection's objects often live in one)."""
        key = ob.as_pointer()
        if key not in self._renders:
            self._renders[key] = not ob.hide_render and any(
                not collection.hide_render for collection in ob.users_collection)
        return self._renders[key]

    def ray_cast(self, start: list, direction: list, distance_m: float):
        """As BVHTree.ray_cast: (location, normal, None, None), m world space, of the first
        surface that renders along the ray within distance_m; location None if none."""
        start, direction = Vector(start), Vector(direction)
        for _ in range(self.MAX_PASSES):
            found, location, normal, _, ob, _ = self._scene.ray_cast(
                self._depsgraph, start, direction, distance=distance_m)
            if not found:
                break
            if ob is None or self._rendering(ob):
                return location, normal, None, None
            offset_m = ray_offset_m(np.array([tuple(location)]))
            distance_m -= (location - start).length + offset_m
            if distance_m <= 0.0:
                break
            start = location + direction * offset_m
        return None, None, None, None
