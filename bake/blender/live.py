"""Live: while it is on, the bounce lights follow the sun as it turns (bpy).

A depsgraph handler only notes what changed: a sun's rotation, colour, strength or angle,
the level's geometry or its materials (what_changed). A timer does the work: after a change
it bakes a draft (DRAFT_RESOLUTION, the grid clustering of grid_clustering.py, first bounce
only, no self-estimate), and once nothing has changed for QUIET_S, one bake at the chosen settings,
a step per tick, which a newer
change cancels (a bake closed early emits nothing) and so wins. Each is the one bake
(pipeline.bake / bake_steps) with keep_edits, so hand edits, Keep, deleted lights, per-sun
intensity and the light budget behave exactly as in a re-bake. The ray-cast tree and the
temporary scene the sun's view renders in are reused from bake to bake until the geometry
changes (pipeline.Reuse); the scene is removed once the final bake is out, before a save and
when Live stops, so the file holds it only while the sun moves.

Undo: Live pushes no undo step. The change that moved the sun is the step (Blender's
transform pushes one when the mouse is released); the lights a Live bake emits ride along
in whatever step comes next, and after an undo or redo Live bakes again for the sun that
step brought back (on_undo), so the lights follow the sun both ways.

Errors never leave a handler or the timer: any error stops Live and its text goes to the
scene's live_error, which the panel shows. stop() removes every handler and timer Live
added and closes an unfinished bake (whose temporary scene is removed as it closes).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import bpy

from ..core.errors import BakeError, BakeInputError
from ..core.settings import BakeReport, BakeSettings
from . import edits, pipeline
from .capture import SURFACE_TYPES

DRAFT_RESOLUTION = 64
"""The sun's view of a draft, texels a side (or the chosen resolution, if lower)."""
QUIET_S = 0.4
"""After this long without a change, the draft is replaced by a bake at the chosen
settings."""
DRAFT_FIXED = ("reach",)
"""What a draft does the fixed way (scene_decisions.FIXED_EFFECTS): every light reaches
across the level and none is merged into its neighbour, instead of deciding each light's
reach (which cost as much as the clustering on the 12 m level)."""
BUSY_S = 0.0  # the timer's next call while a bake is under way: at once
IDLE_S = 0.05  # ... while Live waits (a change wakes it at once: _wake)


@dataclass
class _Session:
    """Live's state on one scene and view layer."""

    scene_name: str
    view_layer_name: str
    reuse: pipeline.Reuse = field(default_factory=pipeline.Reuse)
    changed: bool = True  # a change no draft has followed yet (True: bake on start)
    changed_at_s: float = 0.0  # time.monotonic() of the last change
    final_due: bool = False  # a draft is out and no final bake has replaced it yet
    final: object | None = None  # the final bake's steps (pipeline.bake_steps), under way
    busy: bool = False  # Live's own bake runs: the updates it makes are its own
    level_objects: frozenset[int] = frozenset()  # level_objects() at the last look
    drafts: int = 0
    finals: int = 0
    last_draft: BakeReport | None = None
    last_report: BakeReport | None = None  # the last final bake's


_session: _Session | None = None


def is_running(scene: bpy.types.Scene | None = None) -> bool:
    """Whether Live is on (for this scene, if given)."""
    return _session is not None and (scene is None or scene.name == _session.scene_name)


def is_baking() -> bool:
    """Whether one of Live's bakes is under way (the updates now are its own)."""
    return _session is not None and _session.busy


def session() -> _Session | None:
    """Live's state while it is on (the benchmark and the tests read its figures)."""
    return _session


def start(context: bpy.types.Context) -> None:
    """Turn Live on for the context's scene and view layer: the first timer call bakes a
    draft for the sun as it is, and after QUIET_S the final bake follows."""
    global _session
    if _session is not None:
        stop()
    _session = _Session(context.scene.name, context.view_layer.name,
                        changed_at_s=time.monotonic(),
                        level_objects=level_objects(context.scene))
    settings = context.scene.indirect_spotlights
    settings.live, settings.live_error = True, ""
    for handlers, handler in _handlers():
        if handler not in handlers:
            handlers.append(handler)
    bpy.app.timers.register(tick, first_interval=0.0)


def stop(error: str = "") -> None:
    """Turn Live off: close an unfinished bake, remove Live's handlers and timer, and say
    why in the scene's live_error where an error stopped it ('' for none)."""
    global _session
    held, _session = _session, None
    for handlers, handler in _handlers():
        while handler in handlers:
            handlers.remove(handler)
    if bpy.app.timers.is_registered(tick):
        bpy.app.timers.unregister(tick)
    if held is None:
        return
    if held.final is not None:
        held.final.close()
    held.reuse.close()
    scene = bpy.data.scenes.get(held.scene_name)
    if scene is not None:
        settings = scene.indirect_spotlights
        settings.live, settings.live_error = False, error


def sync_flags() -> None:
    """After a file load, an undo or a redo: each scene's live flag says whether Live runs
    on it (an undo step or a file may hold an old one). A file load removed Live's handlers
    and timer: Live is then off."""
    if _session is not None and not bpy.app.timers.is_registered(tick):
        stop()
    for scene in bpy.data.scenes:
        running = is_running(scene)
        if scene.indirect_spotlights.live != running:
            scene.indirect_spotlights.live = running


def what_changed(updates) -> set[str]:
    """What a depsgraph's updates changed, of what Live follows: "sun" (a sun lamp's object
    or data: rotation, colour, strength, angle; or a material), "geometry" (a surface
    object's), "lights" (a generated light edited or kept, or any other lamp's data changed:
    no bake, but the next run's re-bakes start from them and look again at which are kept),
    "objects" (objects added or removed, whichever they were: level_objects tells). Other
    lamps' objects change nothing Live bakes."""
    found = set()
    for update in updates:
        block = update.id
        if isinstance(block, bpy.types.Collection):
            if update.is_updated_geometry:
                found.add("objects")
        elif isinstance(block, bpy.types.Light):
            # Another lamp's data may be a generated light's (its power, say): an edit.
            found.add("sun" if block.type == "SUN" else "lights")
        elif isinstance(block, bpy.types.Material):
            found.add("sun")
        elif isinstance(block, bpy.types.Mesh):
            found.add("geometry")
        elif isinstance(block, bpy.types.Object):
            found |= _object_change(block.original, update)
    return found


def level_objects(scene: bpy.types.Scene) -> frozenset[int]:
    """The session_uid of each of the scene's objects but the generated lights: whether an
    object added or removed was the level's (a sun, a wall) or a bounce light."""
    return frozenset(ob.session_uid for ob in scene.objects if not edits.is_generated(ob))


def _object_change(ob: bpy.types.Object, update) -> set[str]:
    if ob.type == "LIGHT":
        if ob.indirect_spotlight.generated:
            return {"lights"}
        moved = update.is_updated_transform or update.is_updated_geometry
        return {"sun"} if moved and ob.data is not None and ob.data.type == "SUN" else set()
    if not (update.is_updated_transform or update.is_updated_geometry):
        return set()
    return {"geometry"} if ob.type in SURFACE_TYPES or ob.instance_type == "COLLECTION" else set()


def on_depsgraph_update(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph) -> None:
    """Note a change of Live's scene that it bakes again for; does nothing else."""
    held = _session
    if held is None or held.busy or scene.name != held.scene_name:
        return
    try:
        found = what_changed(depsgraph.updates)
        if "objects" in found:
            now = level_objects(scene)
            found.add("geometry" if now != held.level_objects else "lights")
            held.level_objects = now
    except Exception as error:  # never raise in a handler: Live stops and says why
        stop(f"Live stopped: {error}")
        return
    if "geometry" in found:
        held.reuse.forget()
    elif "lights" in found:
        held.reuse.forget_sources()
    if found & {"sun", "geometry"}:
        held.changed, held.changed_at_s = True, time.monotonic()
        _wake()


def _wake() -> None:
    """Have the timer run at once, not at its next call (up to IDLE_S later)."""
    if bpy.app.timers.is_registered(tick):
        bpy.app.timers.unregister(tick)
    bpy.app.timers.register(tick, first_interval=0.0)


def on_undo(*_args) -> None:
    """After an undo or redo the sun and the level may be as an older step held them, and
    the data Live held is gone: bake again, with a new ray-cast tree."""
    held = _session
    if held is not None:
        held.reuse.after_undo()
        held.changed, held.changed_at_s = True, time.monotonic()
        scene = bpy.data.scenes.get(held.scene_name)
        if scene is not None:
            held.level_objects = level_objects(scene)
        _wake()


def on_load(*_args) -> None:
    """Another file replaces this one: Live stops."""
    stop()


def on_save(*_args) -> None:
    """The file is about to be written: the temporary scene the drafts render in is not
    part of it (the next draft makes it anew)."""
    held = _session
    if held is not None:
        held.reuse.close()


def _handlers():
    handlers = bpy.app.handlers
    return ((handlers.depsgraph_update_post, on_depsgraph_update),
            (handlers.undo_post, on_undo), (handlers.redo_post, on_undo),
            (handlers.load_pre, on_load), (handlers.save_pre, on_save))


def tick() -> float | None:
    """The timer: a draft after a change, else a step of the final bake once the scene is
    quiet; returns when to be called again (None once Live is off). Any error stops Live
    with its text in the panel."""
    held = _session
    if held is None:
        return None
    try:
        scene = bpy.data.scenes.get(held.scene_name)
        view_layer = scene.view_layers.get(held.view_layer_name) if scene else None
        if view_layer is None:
            raise BakeInputError(f"the scene '{held.scene_name}' or its view layer "
                                 f"'{held.view_layer_name}' is gone")
        # Live bakes its own scene, whichever the window shows (a timer's context may have
        # no window at all).
        with bpy.context.temp_override(scene=scene, view_layer=view_layer):
            return _advance(held, bpy.context)
    except BakeError as error:
        stop(f"Live stopped: {error}")
    except Exception as error:  # never raise in a timer: Live stops and says why
        stop(f"Live stopped: {type(error).__name__}: {error}")
    return None


def _advance(held: _Session, context: bpy.types.Context) -> float:
    scene = context.scene
    settings = scene.indirect_spotlights.to_bake_settings()
    if held.changed:
        if held.final is not None:  # a newer change wins over the final bake under way
            held.final.close()
            held.final = None
        held.changed = False
        draft = draft_settings(settings)
        with _OwnUpdates(held, context):
            report = pipeline.bake(context, draft, estimate=False, reuse=held.reuse)
        held.drafts += 1
        held.last_draft = report
        held.final_due = True
        return IDLE_S
    if held.final is None:
        if not held.final_due or time.monotonic() - held.changed_at_s < QUIET_S:
            return IDLE_S
        held.final_due = False
        held.final = pipeline.bake_steps(context, settings, reuse=held.reuse)
    try:
        with _OwnUpdates(held, context):
            next(held.final)
    except StopIteration as finished:
        held.final = None
        held.finals += 1
        held.last_report = finished.value
        held.reuse.forget_sources()  # the next run's re-bakes start from these lights
        held.reuse.close()  # no temporary scene stays in the file while Live waits
        with _OwnUpdates(held, context):
            scene.indirect_spotlights.store_report(finished.value)
        return IDLE_S
    return BUSY_S


def draft_settings(settings: BakeSettings) -> BakeSettings:
    """A draft of these settings: the sun's view at DRAFT_RESOLUTION (or lower, as chosen),
    clustered into the cubes of a grid (mode "draft": at most
    grid_clustering.DRAFT_LIGHTS lights in one pass over the texels, where the thesis's
    clustering costs about 0.2 ms a light and the adaptive splits took 169 ms of a 213 ms
    draft of the Cornell box at RSM 64), the first bounce only, and every light casting
    shadows (deciding which need none casts rays from every light: a third of a draft's
    time on the 12 m level)."""
    return dataclasses.replace(settings, resolution=min(settings.resolution, DRAFT_RESOLUTION),
                               mode="draft", max_bounces=1, shadows="ON",
                               fixed_effects=frozenset(DRAFT_FIXED))


class _OwnUpdates:
    """While Live's own bake runs, the depsgraph updates it makes (its temporary scene, the
    lights it emits) are not changes to follow; the view layer is brought up to date before
    leaving, so that none of them arrives later."""

    def __init__(self, held: _Session, context: bpy.types.Context):
        self._held, self._context = held, context

    def __enter__(self):
        self._held.busy = True

    def __exit__(self, *_exc):
        try:
            view_layer = self._context.view_layer
            if view_layer is not None:
                view_layer.update()
        finally:
            self._held.busy = False
        return False
