"""Data the add-on stores in .blend files: the scene's bake settings and the tag on each
generated light; and the light counts the panel shows, kept up to date on change so that
drawing it never reads the scene's objects (count_lights, _on_depsgraph_update).

Labels and tooltips say what a setting does for the picture, in words a level designer
knows; the method's terms (texels, the reflective shadow map, the thesis) stay in docs/.
"""

from __future__ import annotations

import json
import math
import time

import bpy
from bpy.app.handlers import persistent
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty, StringProperty)

from ..bake.core import setting_table
from ..bake.blender import edits, emit, live, preview, render_scene
from ..bake.core.matching import MatchLimits
from ..bake.core.settings import BakeReport, BakeSettings
from . import presets
from .table_properties import enum_items, table_property

_MODE_ITEMS = enum_items(setting_table.MODE)
_SUN, _VOLUME = setting_table.setting("sun_name"), setting_table.setting("volume_name")
_LIMIT_NAMES = tuple(entry.name for entry in setting_table.BAKE if entry.group == "limits")
_HIDDEN = {"HIDDEN"}  # a record of the bake or the evaluation, not a setting


def _is_sun(_self, ob: bpy.types.Object) -> bool:
    return ob.type == "LIGHT" and ob.data.type == "SUN"


def _is_volume(_self, ob: bpy.types.Object) -> bool:
    return ob.type in {"EMPTY", "MESH"}


def _intensity_changed(self, _context) -> None:
    emit.apply_intensity(self.id_data)  # the scene that owns these settings


def _sun_intensity_changed(_self, _context) -> None:
    for scene in bpy.data.scenes:  # a sun can light several scenes
        emit.apply_intensity(scene)


def _preview_changed(self, _context) -> None:
    scene = self.id_data
    if self.preview_bounce:
        preview.switch_on(scene)
    else:
        preview.switch_off(scene)


def _preset_changed(self, _context) -> None:
    presets.apply(self)


def _quality_changed(self, _context) -> None:
    if not presets.matches(self):
        self.preset = "CUSTOM"


def _direction_degrees(self) -> float:
    return math.degrees(math.acos(min(max(1.0 - self.direction, -1.0), 1.0)))


def _set_direction_degrees(self, degrees: float) -> None:
    # The bake, the presets and the command line read `direction` (1 - cos of the angle).
    self.direction = min(max(1.0 - math.cos(math.radians(degrees)), setting_table.MIN_LIMIT),
                         setting_table.setting("direction").high)


def _keep_changed(self, context) -> None:
    """Keep the kept count right when Keep is switched. O(1) unless Keep goes off a kept
    light: every light the bake emits has Keep set off, and most were not kept."""
    scene = context.scene if context is not None else None
    counted = _counted.get(scene.name) if scene is not None else None
    if counted is None:  # not counted since the load or undo: the coming count sees it
        return
    key = self.id_data.session_uid
    if self.keep:
        counted.kept.add(key)
    elif key in counted.kept:
        _note(counted, self.id_data)  # still kept if edited by hand
    _write_counts(scene.indirect_spotlights, counted)


class IndirectSpotlightsSource(bpy.types.PropertyGroup):
    """Where one generated light was baked from (kept after the light is edited or deleted).
    Records of the bake only (docs/rebake.md), hidden from the interface."""

    bake_id: IntProperty(options=_HIDDEN)
    sun: PointerProperty(type=bpy.types.Object, options=_HIDDEN)
    position_m: FloatVectorProperty(size=3, subtype="TRANSLATION", unit="LENGTH",
                                    options=_HIDDEN)
    normal: FloatVectorProperty(size=3, subtype="DIRECTION", options=_HIDDEN)
    radius_m: FloatProperty(unit="LENGTH", options=_HIDDEN)
    depth_m: FloatProperty(unit="LENGTH", options=_HIDDEN,
                           description="The farthest its texels lay off the light's plane")
    turn: FloatProperty(options=_HIDDEN,
                        description="The largest 1 - cos of the angle between its texels' "
                                    "normals and the light's direction")
    area_m2: FloatProperty(unit="AREA", options=_HIDDEN,
                           description="Its texels' surface area")
    bounce: IntProperty(default=1, options=_HIDDEN,
                        description="Which bounce of the sun's light it carried")


class IndirectSpotlightsSun(bpy.types.PropertyGroup):
    """Per-sun bounce control, on sun lamps."""

    bounce_intensity: FloatProperty(
        name="Bounce Intensity", default=1.0, min=0.0, soft_max=4.0,
        update=_sun_intensity_changed,
        description="Brightens or dims this sun's bounce lights (as Unreal's Indirect "
                    "Lighting Intensity, Unity's Bounce Intensity); no re-bake needed")


class IndirectSpotlightsSettings(bpy.types.PropertyGroup):
    """Bake settings of a scene, and the last bake's figures."""

    sun: PointerProperty(type=bpy.types.Object, poll=_is_sun, name=_SUN.label,
                         description=_SUN.tooltip)
    volume: PointerProperty(type=bpy.types.Object, poll=_is_volume, name=_VOLUME.label,
                            description=_VOLUME.tooltip)
    engine: table_property("engine")
    resolution: table_property("resolution", update=_quality_changed)
    preset: EnumProperty(
        name="Preset", items=presets.ITEMS, default="MEDIUM", update=_preset_changed,
        description="Bake quality: resolution and matching together; Custom leaves them to "
                    "you")
    mode: table_property("mode")
    light_model: table_property("light_model")
    diffuse_only: table_property("diffuse_only")
    error_target: table_property("error_target")
    distance_m: table_property("distance_m", update=_quality_changed)
    direction: table_property("direction", update=_quality_changed)
    direction_deg: FloatProperty(
        name="Direction", min=0.1, max=180.0, soft_max=90.0, precision=1, step=100,
        get=_direction_degrees, set=_set_direction_degrees,
        description="Surfaces turned further apart than this angle never share a light, "
                    "which keeps corners and curves distinct")
    color: table_property("color", update=_quality_changed)
    depth_m: table_property("depth_m", update=_quality_changed)
    bounce_intensity: table_property("bounce_intensity", update=_intensity_changed)
    light_budget: table_property("light_budget")
    shadows: table_property("shadows")
    max_bounces: table_property("max_bounces")
    bounce_threshold: table_property("bounce_threshold")
    drop_outside: table_property("drop_outside")
    preview_bounce: BoolProperty(
        name="Preview Baked Bounce", default=False, update=_preview_changed,
        description="Render with the bounce lights in place of the renderer's own bounce, "
                    "which would add the same light twice; off puts your settings back")
    preview_saved: StringProperty(
        default="", options=_HIDDEN,
        description="The render settings Preview Baked Bounce changed, and their values "
                    "before (JSON)")
    collection: PointerProperty(
        name="Collection", type=bpy.types.Collection,
        description="The collection that holds the bounce lights")
    # The bake's records and figures: hidden, the panel draws them as text.
    sources: bpy.props.CollectionProperty(
        type=IndirectSpotlightsSource, options=_HIDDEN,
        description="Where each light was baked from, so that re-bakes leave kept, edited "
                    "and deleted lights' surfaces alone")
    next_bake_id: IntProperty(default=1, options=_HIDDEN)
    live: BoolProperty(name="Live", default=False, options=_HIDDEN,
                       description="Live is on: the bounce lights follow the sun")
    live_error: StringProperty(name="Live Error", default="", options=_HIDDEN,
                               description="Why Live stopped, if an error stopped it")
    last_lights: IntProperty(name="Lights", default=0, options=_HIDDEN)
    last_texels: IntProperty(name="Texels", default=0, options=_HIDDEN)
    last_seconds: FloatProperty(name="Seconds", default=0.0, unit="TIME_ABSOLUTE",
                                options=_HIDDEN)
    last_distance_m: FloatProperty(
        name="Distance Used", default=0.0, unit="LENGTH", options=_HIDDEN,
        description="The distance limit the last bake used (after clamping to the level)")
    last_depth_m: FloatProperty(
        name="Depth Used", default=0.0, unit="LENGTH", options=_HIDDEN,
        description="The depth limit the last bake used (after clamping to the level)")
    last_flux_error: FloatProperty(
        name="Flux Error", default=0.0, options=_HIDDEN,
        description="Largest relative difference between the lights' and the texels' flux")
    # The last bake's stages and settings, for the next-step cost estimate.
    last_capture_s: FloatProperty(name="Capture Seconds", default=0.0, unit="TIME_ABSOLUTE",
                                  options=_HIDDEN)
    last_cluster_s: FloatProperty(name="Cluster Seconds", default=0.0, unit="TIME_ABSOLUTE",
                                  options=_HIDDEN)
    last_emit_s: FloatProperty(name="Emit Seconds", default=0.0, unit="TIME_ABSOLUTE",
                               options=_HIDDEN)
    last_resolution: IntProperty(name="Baked Resolution", default=0, options=_HIDDEN)
    last_mode: EnumProperty(name="Baked Mode", items=_MODE_ITEMS, default="thesis",
                            options=_HIDDEN)
    last_max_bounces: IntProperty(name="Baked Bounces", default=0, options=_HIDDEN)
    last_kept: IntProperty(name="Kept Lights", default=0, options=_HIDDEN,
                           description="Lights the last bake kept as they were")
    last_estimated_error: FloatProperty(
        name="Estimated Error", default=0.0, subtype="FACTOR", options=_HIDDEN,
        description="The last bake's estimated error against one light per texel (no "
                    "rendering, no shadows)")
    last_estimated_range: FloatVectorProperty(
        name="Estimated Error Range", size=2, default=(0.0, 0.0), options=_HIDDEN,
        description="The error the last bake shows: the range renders measured against "
                    "its estimate")
    last_camera_error: FloatProperty(
        name="Error From the Camera", default=-1.0, options=_HIDDEN,
        description="The last bake's error where the scene's camera looks, with shadows; "
                    "-1 where it had no camera view")
    last_camera_range: FloatVectorProperty(
        name="Error From the Camera Range", size=2, default=(0.0, 0.0), options=_HIDDEN,
        description="The range shown for the error from the camera; low 0 where the figure "
                    "only says the error is under high")
    last_camera: StringProperty(
        name="Judged From", default="", options=_HIDDEN,
        description="The camera whose view the last bake's error was judged from")
    last_decisions: StringProperty(
        name="Decisions", default="", options=_HIDDEN,
        description="What the last bake decided to simulate and why, one line each")
    last_decision_heads: StringProperty(
        name="Decisions in Short", default="", options=_HIDDEN,
        description="The last bake's decisions without the reasons, one line each")
    last_suns: StringProperty(
        name="Suns", default="", options=_HIDDEN,
        description="The last bake's figures per sun (JSON: sun, lights, estimated error "
                    "and its range)")
    # The last evaluation (bake/evaluation/evaluate.py); relative figures (metrics.py).
    eval_done: BoolProperty(name="Evaluated", default=False, options=_HIDDEN)
    eval_error: FloatProperty(
        name="Error", default=0.0, options=_HIDDEN,
        description="Relative L1 error (4x4-pixel blocks) of the baked lights rendered with "
                    "Cycles against Cycles' one-bounce ground truth")
    eval_noise: FloatProperty(
        name="Ground-Truth Noise", default=0.0, options=_HIDDEN,
        description="The same figure between two ground-truth renders of different seeds")
    eval_energy_ratio: FloatProperty(
        name="Energy Ratio", default=0.0, options=_HIDDEN,
        description="Light the camera sees from the baked lights over the ground truth's")
    eval_hot_blocks: FloatProperty(
        name="Hot Spots", default=0.0, options=_HIDDEN,
        description="Share of the lit 4x4-pixel blocks more than 1.5 times as bright as the "
                    "ground truth")
    eval_dark_blocks: FloatProperty(
        name="Dark Patches", default=0.0, options=_HIDDEN,
        description="Share of the lit 4x4-pixel blocks less than 1/1.5 as bright as the "
                    "ground truth (corners the lights do not reach)")
    eval_eevee_error: FloatProperty(
        name="EEVEE Error", default=-1.0, options=_HIDDEN,
        description="The error of the lights rendered with EEVEE; negative: not rendered")
    eval_lights: IntProperty(name="Evaluated Lights", default=0, options=_HIDDEN)
    eval_resolution: IntProperty(name="Evaluated Resolution", default=0, options=_HIDDEN)
    eval_mode: EnumProperty(name="Evaluated Mode", items=_MODE_ITEMS, default="thesis",
                            options=_HIDDEN)
    eval_seconds: FloatProperty(name="Evaluation Seconds", default=0.0, unit="TIME_ABSOLUTE",
                                options=_HIDDEN)
    # The scene's generated lights as last counted (count_lights), for the panel.
    light_count: IntProperty(name="Generated Lights", default=0, options=_HIDDEN)
    kept_count: IntProperty(
        name="Kept or Edited", default=0, options=_HIDDEN,
        description="Generated lights marked Keep or edited by hand: re-bakes keep them")
    uncut_count: IntProperty(
        name="Without Custom Distance", default=0, options=_HIDDEN,
        description="Generated lights whose custom distance was turned off")
    counted_members: IntProperty(
        name="Counted Collection Size", default=0, options=_HIDDEN,
        description="Objects in the lights' collection when they were counted: a change "
                    "means lights were added or deleted")
    counted: BoolProperty(name="Counted", default=False, options=_HIDDEN)

    def to_bake_settings(self) -> BakeSettings:
        """The core's settings from these properties, one for each row of the table."""
        values = {"sun_name": self.sun.name if self.sun else "",
                  "volume_name": self.volume.name if self.volume else ""}
        for entry in setting_table.BAKE:
            values.setdefault(entry.name, getattr(self, entry.name, None))
        limits = {name: values.pop(name) for name in _LIMIT_NAMES}
        return BakeSettings(limits=MatchLimits(**limits), **values)

    def store_report(self, report: BakeReport) -> None:
        """Keep a finished bake's figures for the panel, and count the scene's lights."""
        self.last_lights = report.lights
        self.last_texels = report.texels
        self.last_seconds = report.seconds["total"]
        self.last_flux_error = report.flux_relative_error
        used = [sun["limits"] for sun in report.suns if "limits" in sun]
        if used:  # the largest over the suns: each sun's view has its own texel size
            self.last_distance_m = max(limits["distance_m"] for limits in used)
            self.last_depth_m = max(limits["depth_m"] for limits in used)
        self.last_capture_s = report.seconds["capture"]
        self.last_cluster_s = report.seconds["cluster"]
        self.last_emit_s = report.seconds["emit"]
        self.last_resolution = report.settings["resolution"]
        self.last_mode = report.settings["mode"]
        self.last_estimated_error = report.estimated_error
        self.last_estimated_range = report.estimated_range
        has_camera = report.camera_error is not None
        self.last_camera_error = report.camera_error if has_camera else -1.0
        self.last_camera_range = report.camera_range if has_camera else (0.0, 0.0)
        self.last_camera = report.camera if has_camera else ""
        self.last_decisions = "\n".join(report.decision_lines())
        self.last_max_bounces = report.settings.get("max_bounces", 1)
        self.last_kept = report.kept_lights
        self.last_decision_heads = "\n".join(f"{decision['effect']}: {decision['decided']}"
                                             for decision in report.decisions)
        self.last_suns = json.dumps([
            {"sun": sun.get("sun", ""), "lights": sun.get("lights", 0),
             "estimated_error": sun.get("estimated_error"),
             "estimated_range": sun.get("estimated_range"),
             "camera_range": sun.get("camera_range"), "skipped": sun.get("skipped", "")}
            for sun in report.suns])
        count_lights(self.id_data)

    def clear_report(self) -> None:
        """Forget every stored figure of the last bake and the last evaluation, and count
        the lights again: Clear calls it after deleting the lights, and the panel then
        shows nothing of that bake."""
        for name in _FIGURES:
            self.property_unset(name)
        count_lights(self.id_data)

    def store_evaluation(self, evaluation) -> None:
        """Keep an evaluation's headline figures (bake.evaluate.Evaluation) for the panel."""
        baked = evaluation.baked
        self.eval_done = True
        self.eval_error = baked.cycles.error.block_relative_l1
        self.eval_noise = evaluation.truth.noise.block_relative_l1
        self.eval_energy_ratio = baked.cycles.error.energy_ratio
        self.eval_hot_blocks = baked.cycles.error.hot_blocks
        self.eval_dark_blocks = baked.cycles.error.dark_blocks
        eevee = baked.eevee.error if baked.eevee is not None else None
        self.eval_eevee_error = eevee.block_relative_l1 if eevee is not None else -1.0
        self.eval_lights = baked.report.lights
        self.eval_resolution = baked.report.settings["resolution"]
        self.eval_mode = baked.report.settings["mode"]
        self.eval_seconds = evaluation.seconds["total"]


class IndirectSpotlightTag(bpy.types.PropertyGroup):
    """Marks a light as generated and keeps the data it was baked from."""

    generated: BoolProperty(name="Generated", default=False, options=_HIDDEN)
    keep: BoolProperty(
        name="Keep", default=False, update=_keep_changed,
        description="Keep this light as it is through re-bakes (edited lights are kept too)")
    bake_id: IntProperty(name="Bake ID", default=0, options=_HIDDEN)
    baked_location: FloatVectorProperty(size=3, options=_HIDDEN)
    baked_rotation: FloatVectorProperty(size=4, default=(1.0, 0.0, 0.0, 0.0), options=_HIDDEN)
    baked_energy: FloatProperty(options=_HIDDEN)
    baked_color: FloatVectorProperty(size=3, options=_HIDDEN)
    sun: PointerProperty(name="Sun", type=bpy.types.Object,
                         description="The sun whose bounce this light carries")
    flux_w: FloatVectorProperty(name="Flux", size=3, subtype="COLOR", soft_max=1.0,
                                description="The light it carries, W per RGB channel")
    texel_count: IntProperty(name="Texels", default=0,
                             description="How many texels of the sun's view it stands for")
    area_m2: FloatProperty(name="Area", default=0.0, unit="AREA",
                           description="The surface area it stands for")
    bounce: IntProperty(name="Bounce", default=1,
                        description="Which bounce of the sun's light this light carries")
    returns: BoolProperty(
        name="Faces Its Surface", default=False,
        description="Faces back onto the surface it stands for: carries the share of the "
                    "bounce light that lands back on that surface (a rough roof lighting "
                    "itself)")
    partner_id: IntProperty(
        name="Partner", default=0,
        description="Bake ID of this light's twin (one of the pair faces its own surface), "
                    "0 if none: keeping, editing or deleting one keeps the other through "
                    "re-bakes")


classes = (IndirectSpotlightsSource, IndirectSpotlightsSun, IndirectSpotlightsSettings,
           IndirectSpotlightTag)

_FIGURES = tuple(name for name in IndirectSpotlightsSettings.__annotations__
                 if name.startswith(("last_", "eval_")))
"""The stored figures of the last bake and evaluation (clear_report resets them)."""


# --- Light counts ------------------------------------------------------------------------
# The panel shows how many generated lights the scene has, how many re-bakes keep and how
# many lost their custom distance. Finding out reads every light (is_edited: 30 µs each,
# 0.3 s for 10,000), so it happens when lights change, never when the panel draws: a full
# count after a bake, a Clear, a file load or an undo, and for a few changed lights only
# those lights (the depsgraph handler below, and Keep's update). The per-light state lives
# here, per scene, keyed by session_uid (unique even for duplicated lights).

class _Counted:
    def __init__(self):
        self.kept: set[int] = set()
        self.uncut: set[int] = set()
        self.members = edits.Members()  # valid while no light changes collection
        self.names: dict[int, str] = {}  # bake_id -> object name, as last counted


_counted: dict[str, _Counted] = {}
_MANY_UPDATES = 64  # more changed datablocks than this: count everything again, later
_QUIET_S = 0.25  # the later count waits until the scene has been quiet this long
_pending: dict[str, float] = {}  # scene name -> when it last asked for a full count


def _put(settings, name: str, value) -> None:
    if getattr(settings, name) != value:  # a write tags the scene for an update
        setattr(settings, name, value)


def _members_now(settings) -> int:
    return len(settings.collection.objects) if settings.collection is not None else 0


def count_lights(scene: bpy.types.Scene) -> None:
    """Count the scene's generated lights (all, kept or edited, without custom distance)
    into its settings, reading every light once."""
    settings = scene.indirect_spotlights
    counted = _Counted()
    lights = emit.generated_lights(scene)
    for ob in lights:
        _note(counted, ob)
        counted.names[ob.indirect_spotlight.bake_id] = ob.name
    _counted[scene.name] = counted
    _pending.pop(scene.name, None)
    _put(settings, "light_count", len(lights))
    _put(settings, "counted_members", _members_now(settings))
    _put(settings, "counted", True)
    _write_counts(settings, counted)


def _note(counted: _Counted, ob: bpy.types.Object) -> None:
    key = ob.session_uid
    if edits.is_protected(ob, counted.members):
        counted.kept.add(key)
    else:
        counted.kept.discard(key)
    if ob.data.use_custom_distance:
        counted.uncut.discard(key)
    else:
        counted.uncut.add(key)


def _write_counts(settings, counted: _Counted) -> None:
    _put(settings, "kept_count", len(counted.kept))
    _put(settings, "uncut_count", len(counted.uncut))


def generated_light_of(scene: bpy.types.Scene, bake_id: int):
    """The scene's generated light of this bake ID, or None: by the name it had when the
    lights were last counted (a draw must not read every light: 27-50 ms at 10,000), else
    by reading them all."""
    counted = _counted.get(scene.name)
    name = counted.names.get(bake_id) if counted is not None else None
    ob = scene.objects.get(name) if name is not None else None
    if ob is not None and ob.indirect_spotlight.generated \
            and ob.indirect_spotlight.bake_id == bake_id:
        return ob
    settings = scene.indirect_spotlights
    if counted is not None and settings.counted_members == _members_now(settings) \
            and name is None:
        return None  # counted since the last light came or went, and not among them
    return next((light for light in emit.generated_lights(scene)
                 if light.indirect_spotlight.bake_id == bake_id), None)


def has_generated_lights(scene: bpy.types.Scene) -> bool:
    """Whether the scene may hold generated lights, cheaply enough for a poll: the stored
    count, unless the lights' collection changed size since it was counted (a bake that
    did not store its report, a light deleted by hand)."""
    settings = scene.indirect_spotlights
    if settings.light_count > 0:
        return True
    if settings.collection is None:  # never baked here: no lights of its own
        return False
    return not settings.counted or settings.counted_members != _members_now(settings)


def recheck_lights(scene: bpy.types.Scene, lights) -> None:
    """Count again after these generated lights of the scene changed (not added or deleted:
    those change the collection, and the handler counts everything then)."""
    counted = _counted.get(scene.name)
    if counted is None:
        count_lights(scene)
        return
    for ob in lights:
        if ob.type == "LIGHT" and ob.indirect_spotlight.generated:
            _note(counted, ob)
    _write_counts(scene.indirect_spotlights, counted)


def _count_later(scene: bpy.types.Scene) -> None:
    """A full count once the scene is quiet (a slider drag re-powers every light on every
    step); at once without a user interface, where nothing drags and no timers run."""
    if bpy.app.background and not live.is_running():
        count_lights(scene)
        return
    _pending[scene.name] = time.monotonic()
    if not bpy.app.timers.is_registered(_count_pending):
        bpy.app.timers.register(_count_pending, first_interval=_QUIET_S)


def _count_pending():
    waiting = [when for when in _pending.values() if time.monotonic() - when < _QUIET_S]
    if waiting:
        return _QUIET_S
    for name in list(_pending):
        scene = bpy.data.scenes.get(name)
        if scene is not None:
            count_lights(scene)
    _pending.clear()
    for window in getattr(bpy.context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()
    return None


@persistent
def _on_depsgraph_update(scene, depsgraph) -> None:
    """Keep the counts and the sun check up to date. Runs on every change, so it does
    little: it looks at the changed datablocks' types and, for a few changed generated
    lights, at those lights."""
    global _sun_seen
    settings = scene.indirect_spotlights
    if live.is_baking():
        # Live's drafts re-make the lights on every turn of the sun: one count once the
        # scene is quiet (headless, where no timer runs: the final bake's).
        _count_later(scene)
        return
    updates = depsgraph.updates
    many = len(updates) > _MANY_UPDATES  # a bake, a slider re-powering every light, a frame
    changed, structure = [], False
    for update in updates:
        found = update.id
        if isinstance(found, bpy.types.Object):
            ob = found.original
            if ob.type == "LIGHT":
                if not ob.indirect_spotlight.generated:
                    # A sun moved (a sun still) or a lamp changed (it may have been one).
                    _sun_seen = ob.data is not None and ob.data.type == "SUN"
                elif not many:
                    changed.append(ob)
                else:  # many lights: count them all once the scene is quiet
                    _sun_seen = False
                    _count_later(scene)
                    return
        elif isinstance(found, (bpy.types.Scene, bpy.types.Collection)):
            structure = structure or update.is_updated_geometry
    if structure:
        _sun_seen = False  # objects were deleted, perhaps the sun
        if settings.counted_members != _members_now(settings):
            _count_later(scene)
            return
    if changed:
        recheck_lights(scene, changed)


@persistent
def _on_load_or_undo(*_args) -> None:
    """After a file load, an undo or a redo the per-light state is gone or stale: count
    every scene that has generated lights again (the stored counts of an undo step may
    predate its last edit), put each scene's Live flag right (live.sync_flags), and remove
    any temporary render scene of Live's that the step or an autosave brought back
    (render_scene.remove_leftovers)."""
    global _sun_seen
    _sun_seen = False
    render_scene.remove_leftovers()
    live.sync_flags()
    _counted.clear()
    _pending.clear()
    for scene in bpy.data.scenes:
        settings = scene.indirect_spotlights
        if settings.counted or settings.collection is not None:
            _count_later(scene)


# --- Is there a sun to bake? -------------------------------------------------------------

_sun_seen = False
"""A sun lamp was found since the last change that could have removed one. A stale True
costs nothing: the bake then says there is no sun; False is looked up again."""


def scene_has_sun(scene: bpy.types.Scene) -> bool:
    """Whether the scene has a sun to bake, cheaply enough for a poll: the chosen sun, else
    any sun lamp in the file that something uses (suns of collection instances and linked
    libraries count; one of another scene only passes here, and the bake then says so)."""
    global _sun_seen
    if scene.indirect_spotlights.sun is not None or _sun_seen:
        return True
    lights = bpy.data.lights
    count = len(lights)
    if count:
        import numpy as np

        kinds = np.empty(count, dtype=np.int32)
        users = np.empty(count, dtype=np.int32)
        lights.foreach_get("type", kinds)
        lights.foreach_get("users", users)
        _sun_seen = bool(np.any((kinds == _SUN_TYPE) & (users > 0)))
    return _sun_seen


_SUN_TYPE = bpy.types.Light.bl_rna.properties["type"].enum_items["SUN"].value
_HANDLERS = ((bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
             (bpy.app.handlers.load_post, _on_load_or_undo),
             (bpy.app.handlers.undo_post, _on_load_or_undo),
             (bpy.app.handlers.redo_post, _on_load_or_undo))


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.indirect_spotlights = PointerProperty(type=IndirectSpotlightsSettings)
    bpy.types.Object.indirect_spotlight = PointerProperty(type=IndirectSpotlightTag)
    bpy.types.Object.indirect_sun = PointerProperty(type=IndirectSpotlightsSun)
    for handlers, handler in _HANDLERS:
        if handler not in handlers:
            handlers.append(handler)


def unregister() -> None:
    live.stop()
    for handlers, handler in _HANDLERS:
        if handler in handlers:
            handlers.remove(handler)
    if bpy.app.timers.is_registered(_count_pending):
        bpy.app.timers.unregister(_count_pending)
    _counted.clear()
    _pending.clear()
    del bpy.types.Object.indirect_sun
    del bpy.types.Object.indirect_spotlight
    del bpy.types.Scene.indirect_spotlights
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
