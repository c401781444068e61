"""The temporary scenes the bake renders in (bpy): a copy of the user's scene that renders
only the level's geometry, through one collection instance moved to near the origin (exact
in float32: sun_camera.render_origin), with every lamp left out and a black world. The
user's scene is only read; the objects whose visibility a render needs changed (the sun sees
what casts shadows; instanced lamps stay dark) are changed for the render alone and put
back.

A bake opens one for each render and removes it afterwards (temporary_render_scene). A run
of bakes of one level (Live) holds one from render to render (HeldRenderScene), with Cycles'
persistent data on: each render after the first only moves the camera.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass

import bpy
import numpy as np

from ..core.errors import BakeError

TAG = "indirect_spotlights_temporary"
"""The ID property that marks a temporary scene and its helpers (remove_leftovers)."""

# Object types that light nothing and block nothing in the sun's view.
NOT_GEOMETRY = {"LIGHT", "CAMERA", "SPEAKER", "LIGHT_PROBE"}

MAX_INSTANCE_DEPTH = 16
"""Collection instances inside collection instances are followed this deep at most."""


def renderable_objects(view_layer: bpy.types.ViewLayer) -> list[bpy.types.Object]:
    """Objects that render in this view layer: not hidden for render, in a collection that is
    neither excluded nor hidden for render (objects reached by several paths come once)."""
    found: dict[str, bpy.types.Object] = {}

    def walk(layer_collection):
        if layer_collection.exclude or layer_collection.collection.hide_render:
            return
        for ob in layer_collection.collection.objects:
            if not ob.hide_render:
                found.setdefault(ob.name_full, ob)
        for child in layer_collection.children:
            walk(child)

    walk(view_layer.layer_collection)
    return list(found.values())


@contextlib.contextmanager
def render_log_silenced():
    """Headless, Blender prints a status line per render step on stdout; a batch bake's
    output should be its own. Redirects file descriptor 1 while the render runs."""
    if not bpy.app.background:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


@contextlib.contextmanager
def _seen_by_the_sun(objects: list[bpy.types.Object]):
    """While the RSM renders, the camera must see what the sun lights: every object that casts
    shadows, including those hidden from the render camera or set to holdout (they still block
    and reflect sunlight in the user's render), and nothing that casts no shadow (sunlight
    passes it). The objects are the user's, so each change is undone afterwards."""
    changed = []
    try:
        for ob in objects:
            wanted = {"visible_camera": bool(ob.visible_shadow), "is_holdout": False}
            for name, value in wanted.items():
                if getattr(ob, name) != value:
                    try:
                        setattr(ob, name, value)
                    except (AttributeError, TypeError, RuntimeError):
                        continue  # not editable (Python may edit linked data): as it is
                    changed.append((ob, name, not value))
        yield
    finally:
        for ob, name, value in reversed(changed):
            setattr(ob, name, value)


def instanced_lamps(objects) -> list[bpy.types.Object]:
    """The lamps that the collection instances among `objects` bring in, nested instances
    included (at most MAX_INSTANCE_DEPTH deep)."""
    found, seen = {}, set()

    def walk(collection, depth):
        if collection is None or depth >= MAX_INSTANCE_DEPTH or collection.name_full in seen:
            return
        seen.add(collection.name_full)
        for ob in collection.all_objects:
            if ob.type == "LIGHT":
                found.setdefault(ob.name_full, ob)
            if ob.instance_type == "COLLECTION":
                walk(ob.instance_collection, depth + 1)

    for ob in objects:
        if ob.instance_type == "COLLECTION":
            walk(ob.instance_collection, 0)
    return list(found.values())


@contextlib.contextmanager
def lamps_hidden(lamps: list[bpy.types.Object]):
    """These lamps hidden for render within the block; each change undone afterwards."""
    changed = []
    try:
        for ob in lamps:
            if not ob.hide_render:
                try:
                    ob.hide_render = True
                except (AttributeError, TypeError, RuntimeError):
                    continue  # not editable: it stays as it is
                changed.append(ob)
        yield
    finally:
        for ob in reversed(changed):
            ob.hide_render = False


def make_black(world: bpy.types.World) -> bpy.types.World:
    """Make `world` emit nothing in every supported Blender. From 5.0 a new world always has
    a node tree whose Background (0.05 grey) lights the scene, and use_nodes = False no
    longer turns it off: renders made "without sky" then carried sky light (Blender 5.3,
    Cornell box: further-bounce cameras 1.47x the light their lights landed, EEVEE 1.4x)."""
    world.color = (0.0, 0.0, 0.0)
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = False
    if world.node_tree is not None:
        for node in world.node_tree.nodes:
            if node.type == "BACKGROUND":
                node.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
                node.inputs["Strength"].default_value = 0.0
    return world


def _give_black_world(scene: bpy.types.Scene, name: str) -> bpy.types.World:
    """Give `scene` (a temporary copy) a new world that emits nothing, and no view layer
    world override; returns the world (the caller removes it)."""
    world = make_black(bpy.data.worlds.new(f"IndirectSpotlights {name} world"))
    scene.world = world
    for layer in scene.view_layers:
        if hasattr(layer, "world_override"):  # Blender 4.5+
            layer.world_override = None
    return world


@contextlib.contextmanager
def black_world(scene: bpy.types.Scene, name: str):
    """_give_black_world for a block; the world is removed on leaving."""
    world = _give_black_world(scene, name)
    try:
        yield world
    finally:
        bpy.data.worlds.remove(world)


@dataclass
class _Opened:
    """A temporary scene and the helpers it was made with; key: what it was made for."""

    scene: bpy.types.Scene
    content: bpy.types.Collection
    instancer: bpy.types.Object
    world: bpy.types.World
    key: tuple = ()


def geometry_of(view_layer: bpy.types.ViewLayer) -> list[bpy.types.Object]:
    """The objects of the view layer that render as geometry (lamps, cameras left out)."""
    return [ob for ob in renderable_objects(view_layer) if ob.type not in NOT_GEOMETRY]


def _open(scene: bpy.types.Scene, geometry: list[bpy.types.Object], origin_m, name: str,
          key: tuple = ()) -> _Opened:
    """A copy of `scene` whose top collection holds one instance of `geometry`, moved by
    -origin_m, and a black world of its own; every ID made here carries TAG."""
    temp_scene = scene.copy()
    content = bpy.data.collections.new(f"IndirectSpotlights {name} content")
    instancer = bpy.data.objects.new(f"IndirectSpotlights {name} content", None)
    world = _give_black_world(temp_scene, name)
    opened = _Opened(temp_scene, content, instancer, world, key)
    try:
        for block in (temp_scene, content, instancer, world):
            block[TAG] = True
        temp_scene.name = f"IndirectSpotlights {name}"
        # The copy's own top collection: emptied, it holds only the instance and the camera.
        for child in list(temp_scene.collection.children):
            temp_scene.collection.children.unlink(child)
        for ob in list(temp_scene.collection.objects):
            temp_scene.collection.objects.unlink(ob)
        for ob in geometry:
            content.objects.link(ob)
        instancer.instance_type = "COLLECTION"
        instancer.instance_collection = content
        instancer.location = (-np.asarray(origin_m, dtype=np.float64)).tolist()
        temp_scene.collection.objects.link(instancer)
    except BaseException:
        _close(opened)
        raise
    return opened


def _close(opened: _Opened) -> None:
    """Remove the temporary scene, whatever its callers linked into its top collection (and
    their data), and its helpers."""
    temp_scene = opened.scene
    added = [ob for ob in temp_scene.collection.objects if ob != opened.instancer]
    added_data = [ob.data for ob in added if ob.data is not None]
    bpy.data.scenes.remove(temp_scene)
    bpy.data.batch_remove(ids=added + added_data + [opened.instancer, opened.content,
                                                    opened.world])


@contextlib.contextmanager
def temporary_render_scene(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer,
                           origin_m: np.ndarray, name: str):
    """A temporary copy of `scene` that renders only the geometry of `view_layer` (see the
    module's docstring), for one block. Yields the scene; callers link their camera and
    lights into its top collection, at positions relative to origin_m (3,) m. The copy, its
    helpers and whatever the caller linked into it are removed on leaving, however that
    happens."""
    geometry = geometry_of(view_layer)
    opened = _open(scene, geometry, origin_m, name)
    try:
        with _seen_by_the_sun(geometry), lamps_hidden(instanced_lamps(geometry)):
            yield opened.scene
    finally:
        _close(opened)


class HeldRenderScene:
    """One temporary render scene held from render to render for a run of bakes of one
    level (Live), with Cycles' persistent data on, so that a render after the first only
    moves the camera and syncs what changed (the 12 m level's sun view at 64 texels,
    rendered and read: 5 ms against 15-20 ms in a scene made for it; the passes are the
    same to the bit). It is made anew when the level's geometry, the origin, the scene, the
    view layer or the frame differ from what it was made for, or after discard().

    Held between timer calls it is part of the file, so its holder closes it before a save
    and when the run ends, and calls forget() after an undo or redo (whose IDs may be gone);
    remove_leftovers() removes any copy that an undo step or an autosave brought back.
    discard() and forget() only take note (a depsgraph or undo handler may call them); the
    next render or close() removes what is left."""

    def __init__(self):
        self._opened: _Opened | None = None
        self._stale = False  # discard(): make it anew before the next render
        self._lost = False  # forget(): the file may hold copies no reference reaches

    @contextlib.contextmanager
    def scene_for(self, scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer,
                  origin_m: np.ndarray, name: str = "RSM"):
        """The held scene for this scene, view layer and origin (3,) m, for one render:
        as temporary_render_scene yields, except that it stays after the block."""
        geometry = geometry_of(view_layer)
        key = (scene.name_full, view_layer.name, scene.frame_current,
               tuple(ob.session_uid for ob in geometry),
               tuple(np.asarray(origin_m, dtype=np.float64).tolist()))
        if self._stale or self._lost or self._opened is None or self._opened.key != key:
            self.close()
            self._opened = _open(scene, geometry, origin_m, name, key)
            self._opened.scene.render.use_persistent_data = True
        try:
            with _seen_by_the_sun(geometry), lamps_hidden(instanced_lamps(geometry)):
                yield self._opened.scene
        except BaseException:
            self.close()  # a failed render leaves nothing half made behind
            raise

    def close(self) -> None:
        """Remove the held scene (none is held afterwards)."""
        opened, self._opened, self._stale = self._opened, None, False
        if self._lost:
            self._lost = False
            remove_leftovers()
        elif opened is not None:
            _close(opened)

    def discard(self) -> None:
        """The level changed: the next render makes the scene anew."""
        self._stale = True

    def forget(self) -> None:
        """After an undo or redo: drop the held scene without touching it (its IDs may be
        gone); the next render or close() removes whatever copy the file holds."""
        self._opened, self._lost = None, True


def remove_leftovers() -> int:
    """Remove every temporary scene (TAG) in the file, with what its top collection holds
    and its helpers: what an undo step, a redo or an autosave taken while one was held
    brought back. Returns how many scenes."""
    scenes = [scene for scene in bpy.data.scenes if scene.get(TAG)]
    for temp_scene in scenes:
        added = list(temp_scene.collection.objects)  # the instancer, the caller's camera
        added_data = [ob.data for ob in added if ob.data is not None]
        bpy.data.scenes.remove(temp_scene)
        bpy.data.batch_remove(ids=added + added_data)
    helpers = [block for blocks in (bpy.data.collections, bpy.data.worlds)
               for block in blocks if block.get(TAG)]
    if helpers:
        bpy.data.batch_remove(ids=helpers)
    return len(scenes)


def render_still(temp_scene: bpy.types.Scene, view_layer_name: str, path: str,
                 what: str) -> str:
    """Render the temporary scene's camera into `path` (set up by the caller), without
    Blender's status lines; raises BakeError if the render did not finish."""
    with render_log_silenced():
        result = bpy.ops.render.render(write_still=True, scene=temp_scene.name,
                                       layer=view_layer_name)
    if "FINISHED" not in result or not os.path.exists(path):
        raise BakeError(f"the {what} did not finish")
    return path


