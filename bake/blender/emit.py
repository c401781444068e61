"""Emit aggregate lights as Blender spot lights in their own collection (bpy).

A re-bake replaces the generated lights the artist left alone. Lights the artist kept or
changed in anything the bake set (edits.py) stay as they are, and so do the gaps where they
deleted one: the scene keeps a record of every light's *source* (where it was baked from)
so that the next bake leaves those surfaces to them (see ownership.py). A bake replaces only
the lights and records of the suns it baked (and of suns that light nothing any more): a
bake of one sun leaves the other suns' alone. Everything that can fail happens before the
first existing light changes, so a failed bake changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Quaternion, Vector

from ..core import light_models, light_records, ownership
from ..core.clustering import AggregateLights
from .edits import (BAKED, SEEDS, Members, generated_lights, is_protected, protected_of,
                    record_settings, seeds_of)

COLLECTION_NAME = "Indirect Spotlights"
SPOT_SIZE_RAD = math.pi  # 180 deg: the hemisphere in front of the surface
SPOT_BLEND = 1.0

_FRESH = {"diffuse_factor": 1.0, "transmission_factor": 1.0, "exposure": 0.0,
          "normalize": True, "use_temperature": False, "use_square": False,
          "use_soft_falloff": True,
          # EEVEE's shadows (4.2+), left at Blender's defaults on purpose:
          # - no jitter: it re-renders a light's shadow map every sample instead of caching it
          #   (Blender's manual: "a high performance impact"), for thousands of lights; and a
          #   spot of radius 0 has no shape to jitter over. Overblur only acts with jitter.
          # - the resolution limit stays 1 mm, relative to the shadowed pixel: a coarser one
          #   saves shadow memory but leaks light through walls thinner than a shadow-map
          #   pixel (the manual again), and light leaking into the next room is worse for
          #   bounce light than the memory. On the Cornell box (96-pixel images, 11 of 23
          #   lights shadowed) a limit of one RSM texel gave the same EEVEE error to four
          #   places at 64 and 128 texels: there it does not bind.
          # - the filter radius stays 1: a wider one blurs every shadow edge by the same
          #   amount; the softness of bounce light comes from many lights overlapping, each
          #   with its own shadow.
          # Contact shadows were EEVEE Legacy's (4.2 keeps an unused use_contact_shadow,
          # 4.5 has none): nothing to set.
          "use_shadow_jitter": False, "shadow_jitter_overblur": 10.0,
          "shadow_filter_radius": 1.0, "shadow_maximum_resolution": 0.001,
          "use_absolute_resolution": False}
"""What _apply gives a light beyond what it computes (Blender's defaults), where this
Blender has the setting: a reused light is then fresh."""


def _reach(diffuse_only: bool) -> tuple[dict, dict]:
    """(light data settings, object settings): what a generated light lights and who sees it.

    Diffuse Only (the default) keeps a bounce light out of glossy reflections and volumes.
    Real bounce light comes from a whole surface, so a glossy floor mirrors a soft, broad
    patch of it; a light that stands for that surface is a point or a small rectangle, and
    mirrored it is a sharp highlight that no bounce light makes (the reason Godot's manual
    tells users to set fake-GI lights' specular to 0). Volumes likewise: a point's light
    falls off as 1/r^2, so fog would glow in a bright speck at every light a texel off its
    surface, where a surface's real bounce light lights fog evenly and faintly beside the
    sun's own scattering.
    Cycles ignores the EEVEE factors (specular_factor, volume_factor) and takes the object's
    ray visibility instead; EEVEE honours both (measured on bpy 4.5: a spot over a mirror-like
    floor kept its Cycles highlight at specular 0 and lost it with glossy visibility off; fog
    likewise with volume visibility), so both are set. Transmission stays on either way:
    EEVEE's (factor and ray visibility alike) carries the light that refracting materials let
    through (measured: with either off, EEVEE lit nothing through a glass sphere), which
    bounce light does too. Translucent surfaces take diffuse light in both engines.
    Every light is unseen by camera rays: Cycles draws an area light, or a spot with a
    radius, as a glowing shape for the camera (measured), and a generated area light floats
    a twentieth of a texel over its surface, facing out: a bright patch over the surface that
    already shows its bounce. No engine needs to see a bounce light itself."""
    glossy = not diffuse_only
    factor = 1.0 if glossy else 0.0
    data = {"specular_factor": factor, "volume_factor": factor}
    seen = {"visible_camera": False, "visible_diffuse": True, "visible_glossy": glossy,
            "visible_transmission": True, "visible_volume_scatter": glossy}
    return data, seen


@dataclass(frozen=True)
class LightBatch:
    """The lights of one sun.

    offset_m : the RSM's texel size, metres: a plain spot sits this far off its surface
        (light_models.geometry gives every model's offset and size from it).
    reach_m : EEVEE custom cut-off distance, metres: one for all, or (k,) one per light.
    intensity : bounce intensity multiplier (global x per sun) on the lights' power.
    shadows : (k,) bool, whether each light casts shadows.
    bounce : which bounce of the sun's light the lights carry (1: the sun's first).
    """

    sun: bpy.types.Object
    lights: AggregateLights
    offset_m: float
    reach_m: float | np.ndarray
    intensity: float = 1.0
    shadows: np.ndarray | None = None
    bounce: int = 1
    light_model: str = light_models.SPOT
    clearance_m: np.ndarray | None = None
    """(k,) m an area light adds to its offset to clear its own surface
    (light_models.geometry)."""
    edge_directions: np.ndarray | None = None
    """(k, 3) unit, the direction an area light's first side runs along
    (area_lights.area_placement); None keeps the default turn."""
    area_sides_m: np.ndarray | None = None
    """(k, 2) m, an area light's sides (a rectangle; area_lights.area_placement); None: a square
    of the cluster's area."""
    sources: ownership.ClusterSources | None = None
    """Each cluster's extents and texel positions (world space), recorded so that a re-bake
    finds its texels again (ownership.claimed_texels); None records none (the thesis's
    nearest source within the thesis's limits)."""
    returned_share: np.ndarray | None = None
    """(k,) the share of each light's flux that lands back on its own surface
    (returning.py): a light with a share gets a return light, the same light turned round,
    carrying that share; the pair carries the cluster's flux. None: no return lights."""
    diffuse_only: bool = True
    """Keep the lights out of glossy reflections and volumes (_reach): no sharp highlight of
    a bounce light on a glossy floor."""


def output_collection(scene: bpy.types.Scene) -> bpy.types.Collection:
    """The scene's generated-light collection, made (and linked) if missing."""
    settings = scene.indirect_spotlights
    collection = settings.collection
    if collection is None:
        collection = bpy.data.collections.new(COLLECTION_NAME)
        settings.collection = collection
    if collection not in scene.collection.children_recursive:
        scene.collection.children.link(collection)
    return collection


def remove_generated(scene: bpy.types.Scene) -> int:
    """Delete every generated light (objects and their light data) and forget their
    sources: afterwards the scene is as before the first bake. Returns how many."""
    objects = generated_lights(scene)
    removed(objects, [ob.data for ob in objects if ob.data.users <= 1])
    scene.indirect_spotlights.sources.clear()
    return len(objects)


def removed(objects: list, data: list) -> None:
    """Delete the objects, then the light data (no other user) they held. Blender's
    batch_remove costs more than linearly in what it deletes at once; objects and their data
    in one call took twice as long (benchmarks/clear_speed.py)."""
    bpy.data.batch_remove(ids=list(objects))
    bpy.data.batch_remove(ids=list(dict.fromkeys(data)))


def _new_light(name: str) -> bpy.types.Object:
    return bpy.data.objects.new(name, bpy.data.lights.new(name, "SPOT"))


def _set_cycles_mis(data: bpy.types.Light, use: bool) -> None:
    """Cycles' multiple importance sampling of a light, where Cycles is there to have it.

    Off for the area lights: MIS also gathers an area light's light with BSDF rays, and those
    rays stop at the back of the area light that floats a twentieth of a texel over every lit
    surface. Their light then goes missing: a wall of disks lit the floor in front of it 6-18 %
    too dark (far-near), 1 % off once MIS was off. Light sampling alone is unbiased, and for a
    rectangle Cycles samples its solid angle, so the near field stays quiet (the model is
    square for that reason: light_models)."""
    settings = getattr(data, "cycles", None)
    if settings is not None and hasattr(settings, "use_multiple_importance_sampling"):
        settings.use_multiple_importance_sampling = use


def _apply(ob: bpy.types.Object, sun: bpy.types.Object, light: light_records.LightRecord,
           rotation: Quaternion, bake_id: int) -> None:
    """Make `ob` the light of one cluster (every field, so a reused light is fresh)."""
    if ob.data.type != light.light_type:
        ob.data.type = light.light_type
    data = ob.data  # after a type change Blender hands out the new type's struct
    _shape(data, light)
    data.energy = light.power_w
    data.color = light.color
    data.use_shadow = light.shadow
    light_settings, seen = _reach(light.diffuse_only)
    for name, value in (_FRESH | light_settings).items():
        if hasattr(data, name) and getattr(data, name) != value:
            setattr(data, name, value)
    for name, value in seen.items():
        if hasattr(ob, name) and getattr(ob, name) != value:
            setattr(ob, name, value)
    links = getattr(ob, "light_linking", None)  # empty (edits._LINKS)
    if links is not None:
        if links.receiver_collection is not None:
            links.receiver_collection = None
        if links.blocker_collection is not None:
            links.blocker_collection = None
    _set_cycles_mis(data, light.light_type != "AREA")
    # EEVEE cuts every light off at a radius set by its power; bounce lights are many and
    # weak, so they get an explicit reach instead of going silently black.
    data.use_custom_distance = True
    data.cutoff_distance = light.reach_m
    if ob.parent is not None:
        ob.parent = None
    ob.location = light.position_m
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = rotation
    ob.scale = (1.0, 1.0, 1.0)
    _tag(ob, sun, light, bake_id)


def _shape(data: bpy.types.Light, light: light_records.LightRecord) -> None:
    """An area light's shape and size, or a spot's cone and radius."""
    if light.light_type == "AREA":
        data.shape = "SQUARE" if light.size_y_m is None else "RECTANGLE"
        data.size = light.size_m
        if light.size_y_m is not None:
            data.size_y = light.size_y_m
        data.spread = math.pi
        return
    data.spot_size = SPOT_SIZE_RAD
    data.spot_blend = SPOT_BLEND
    data.show_cone = False
    # 0 (light_models.geometry): the model is a point a texel off its surface, and its
    # power and profile are those of a point (docs/light-units.md). A radius of the
    # cluster's size would soften its shadows as a surface's bounce light is soft, but
    # the sphere would reach through its own surface and light from behind it; the Area
    # model is the one whose shadows come from the cluster's extent.
    data.shadow_soft_size = light.size_m


def _tag(ob: bpy.types.Object, sun: bpy.types.Object, light: light_records.LightRecord,
         bake_id: int) -> None:
    """The generated light's tag: where it came from, and what the bake set on it."""
    tag = ob.indirect_spotlight
    tag.generated = True
    if tag.keep:  # only where set: its update callback recounts the kept lights
        tag.keep = False
    tag.bake_id = bake_id
    tag.sun = sun
    tag.flux_w = light.flux_w
    tag.texel_count = light.texel_count
    tag.area_m2 = light.area_m2
    tag.bounce = light.bounce
    tag.returns = light.returns
    tag.partner_id = 0
    # What the bake set: a difference later means the artist edited the light. Read back
    # from Blender, which stores these in single precision.
    tag.baked_location = ob.matrix_basis.to_translation()
    tag.baked_rotation = ob.matrix_basis.to_quaternion()
    tag.baked_energy = ob.data.energy
    tag.baked_color = ob.data.color


def _turned(direction: np.ndarray, edge: np.ndarray) -> Quaternion:
    """The rotation that aims a light's -Z along `direction` with its local X along `edge`
    (unit, at right angles to it)."""
    z = -np.asarray(direction, dtype=np.float64)
    x = np.asarray(edge, dtype=np.float64)
    y = np.cross(z, x)
    return Matrix(np.column_stack([x, y, z]).tolist()).to_quaternion()


def _rows(batches: list[LightBatch]) -> list[tuple]:
    """(sun, LightRecord, its rotation, SourceRecord) for every light with flux
    (light_records), all worked out before the scene changes (emit)."""
    return [(batch.sun, light, _rotation(light), source) for batch in batches
            for light, source in light_records.light_records(batch)]


def _rotation(light: light_records.LightRecord) -> Quaternion:
    """The turn that points a light's -Z along its direction (and an area light's first
    side along its edge)."""
    if light.edge is not None:
        return _turned(np.array(light.direction), np.array(light.edge))
    return Vector(light.direction).to_track_quat("-Z", "Y")


def _discard(objects: list[bpy.types.Object]) -> None:
    removed(objects, [ob.data for ob in objects])


def _shines(sun: bpy.types.Object | None) -> bool:
    """Whether a generated light's sun still lights anything: it exists, is a sun lamp, has a
    strength and a colour and is not hidden from renders."""
    if sun is None or sun.type != "LIGHT" or sun.data.type != "SUN" or sun.hide_render:
        return False
    return sun.data.energy * max(sun.data.color) > 0.0


def _replaced_suns(batches: list[LightBatch], every_sun: bool = False):
    """Whether a bake of these batches replaces the lights and records of a sun: it is one
    of the batches' suns, or one that no longer shines (_shines). The other suns' stay: a
    bake of one sun leaves the others' lights and records alone. A sun that is gone, dark or
    hidden lights nothing now, so its lights carry light the scene no longer has, and no bake
    of that sun could replace them (it stops at "nothing is lit"): any bake removes them, a
    bake of every sun that skips the dark one too. Kept, edited and deleted lights of such a
    sun stay the artist's, as for any sun."""
    baked = {batch.sun for batch in batches}
    return lambda sun: every_sun or sun is None or sun in baked or not _shines(sun)


def _moved_into(collection: bpy.types.Collection, reused: list[bpy.types.Object]) -> None:
    """Reused lights that are not in the bake's collection (the scene's collection setting
    changed) move into it, out of the one they were baked into."""
    members = Members()
    for ob in reused:
        if not members(ob, collection):
            record = ob.indirect_spotlight.get(BAKED)
            before = record.get("collection") if record is not None else None
            if isinstance(before, str):
                before = bpy.data.collections.get(before)
            if before is not None and members(ob, before):
                before.objects.unlink(ob)
            collection.objects.link(ob)


def _kept_of(existing: list[bpy.types.Object], protected: list | None) -> list:
    """Of the lights a bake replaces, the protected ones: looked up now, or those of
    `protected` (all the scene's, found earlier) among them (a light and its partner share
    a sun, so none of them depends on another sun's lights)."""
    if protected is None:
        return protected_of(existing)
    replaced = set(existing)
    return [ob for ob in protected if ob in replaced]


def emit(scene: bpy.types.Scene, batches: list[LightBatch], keep_edits: bool = True,
         every_sun: bool = False, protected: list[bpy.types.Object] | None = None
         ) -> list[bpy.types.Object]:
    """Replace the generated lights of the batches' suns (and of suns that light nothing any
    more: _replaced_suns), or with every_sun of all suns, by the batches' lights; returns
    the new lights. Other suns' lights and records stay as they are.

    keep_edits : lights the artist kept or edited stay, and so do the records of deleted
        ones; False replaces every generated light of those suns and forgets their records.
    protected : edits.protected_lights(scene) as the caller found it, still true now (a bake with
        no edit possible since it looked), or None to look now.
    The previous bake's free light objects are reused in name order (deleting and creating
    thousands of IDs costs seconds; updating them costs milliseconds); only the shortfall
    is created and only the surplus deleted.
    """
    rows = _rows(batches)
    settings = scene.indirect_spotlights
    replaced = _replaced_suns(batches, every_sun)
    everyone = generated_lights(scene)
    existing = sorted((ob for ob in everyone if replaced(ob.indirect_spotlight.sun)),
                      key=lambda ob: ob.name)
    protected = _kept_of(existing, protected) if keep_edits else []
    protected_set = set(protected)
    free = [ob for ob in existing if ob not in protected_set]
    reused = [ob for ob in free if ob.data.type in ("SPOT", "AREA")
              and ob.data.users == 1][:len(rows)]
    created: list[bpy.types.Object] = []
    try:
        taken = set(bpy.data.objects.keys())
        index = 0
        while len(reused) + len(created) < len(rows):
            name = f"Bounce.{index:05d}"
            index += 1
            if name not in taken:
                created.append(_new_light(name))
        collection = output_collection(scene)
    except BaseException:
        _discard(created)
        raise

    # From here on nothing can fail: the scene changes in one go.
    alive = {ob.indirect_spotlight.bake_id for ob in everyone}
    keep_ids = {ob.indirect_spotlight.bake_id for ob in protected}
    kept_records = [(s.bake_id, s.sun, light_records.SourceRecord(
        tuple(s.position_m), tuple(s.normal), s.radius_m, s.depth_m, s.turn, s.area_m2,
        seeds_of(s), s.bounce)) for s in settings.sources
        if not replaced(s.sun) or keep_edits and (s.bake_id in keep_ids or s.bake_id not in alive)]
    settings.sources.clear()
    for record in kept_records:
        _add_source(settings, *record)
    objects = reused + created
    previous = None
    for ob, (sun, light, rotation, source) in zip(objects, rows):
        bake_id = settings.next_bake_id
        settings.next_bake_id += 1
        _apply(ob, sun, light, rotation, bake_id)
        _add_source(settings, bake_id, sun, source)
        if (ob.indirect_spotlight.returns and previous is not None
                and not previous.indirect_spotlight.returns
                and (previous.location - ob.location).length < 1e-9):
            # A return light follows its cluster's light (_rows): the two are partners.
            ob.indirect_spotlight.partner_id = previous.indirect_spotlight.bake_id
            previous.indirect_spotlight.partner_id = bake_id
        previous = ob
    for ob in created:
        collection.objects.link(ob)
    _moved_into(collection, objects[:len(reused)])
    for ob in objects:
        record_settings(ob, collection)
    used = set(reused)
    surplus = [ob for ob in free if ob not in used]
    if surplus:
        removed(surplus, [ob.data for ob in surplus if ob.data.users <= 1])
    return objects


def _add_source(settings, bake_id: int, sun, source: light_records.SourceRecord) -> None:
    record = settings.sources.add()
    record.bake_id = bake_id
    record.sun = sun
    record.position_m = source.position_m
    record.normal = source.normal
    record.radius_m = source.radius_m
    record.depth_m = source.depth_m
    record.turn = source.turn
    record.area_m2 = source.area_m2
    if len(source.seeds_m):
        record[SEEDS] = np.ascontiguousarray(source.seeds_m, dtype=np.float32).ravel()
    record.bounce = source.bounce


def light_intensity(ob: bpy.types.Object, scene: bpy.types.Scene) -> float:
    """The bounce-intensity factor (global x the light's sun) a generated light is under."""
    sun = ob.indirect_spotlight.sun
    per_sun = sun.indirect_sun.bounce_intensity if sun is not None else 1.0
    return scene.indirect_spotlights.bounce_intensity * per_sun


def apply_intensity(scene: bpy.types.Scene) -> int:
    """Re-power the generated lights the artist has not taken over after an intensity change;
    no re-bake needed. Returns how many changed."""
    changed, members = 0, Members()
    for ob in generated_lights(scene):
        if is_protected(ob, members):
            continue
        tag = ob.indirect_spotlight
        energy = (light_models.POWER_PER_FLUX[ob.data.type] * max(tag.flux_w)
                  * light_intensity(ob, scene))
        ob.data.energy = energy
        tag.baked_energy = ob.data.energy
        changed += 1
    return changed


def emitted_flux_w(objects: list[bpy.types.Object]) -> np.ndarray:
    """Flux (3,) W per channel that the given generated lights (spots or area lights) emit, read
    back from Blender."""
    total = np.zeros(3)
    for light_type in ("SPOT", "AREA"):
        chosen = [ob for ob in objects if ob.data.type == light_type]
        if chosen:
            power = np.array([ob.data.energy for ob in chosen])
            color = np.array([tuple(ob.data.color) for ob in chosen])
            total += light_models.flux_of(light_type, power, color).sum(axis=0)
    return total


def baked_flux_w(scene: bpy.types.Scene, objects: list[bpy.types.Object]) -> np.ndarray:
    """The texels' flux (3,) W the given generated lights carry, read back from Blender's
    power and colour and divided by their bounce intensity (so it compares with the RSM's
    flux); a light at intensity 0 counts its stored flux."""
    by_factor: dict[float, list[bpy.types.Object]] = {}
    for ob in objects:  # a few factors (one per sun): the lights are read per factor at once
        by_factor.setdefault(light_intensity(ob, scene), []).append(ob)
    total = np.zeros(3)
    for factor, group in by_factor.items():
        total += (emitted_flux_w(group) / factor if factor > 0.0
                  else np.array([ob.indirect_spotlight.flux_w for ob in group]).sum(axis=0))
    return total
