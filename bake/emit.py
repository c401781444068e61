"""Emit aggregate lights as Blender spot lights in their own collection (bpy).

All or nothing: the new lights are built unlinked first; only when every one exists are the
previous bake's lights removed and the new ones linked. The user's own lights are never
touched: only objects tagged as generated are replaced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Vector

from .clustering import AggregateLights
from .units import emitted_flux_of_spot, spot_power_and_color

COLLECTION_NAME = "Indirect Spotlights"
SPOT_SIZE_RAD = math.pi  # 180 deg: the hemisphere in front of the surface
SPOT_BLEND = 1.0


@dataclass(frozen=True)
class LightBatch:
    """The lights of one sun. offset_m : how far off its surface each light sits, metres.
    reach_m : EEVEE custom cut-off distance, metres."""

    sun: bpy.types.Object
    lights: AggregateLights
    offset_m: float
    reach_m: float


def is_generated(ob: bpy.types.Object) -> bool:
    return ob.type == "LIGHT" and ob.indirect_spotlight.generated


def generated_lights(scene: bpy.types.Scene) -> list[bpy.types.Object]:
    """Every generated light object in the scene."""
    return [ob for ob in scene.objects if is_generated(ob)]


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
    """Delete the scene's generated lights (objects and their light data); returns how many."""
    objects = generated_lights(scene)
    data = {ob.data for ob in objects if ob.data.users <= 1}
    bpy.data.batch_remove(ids=list(objects) + list(data))
    return len(objects)


def _build(batch: LightBatch, first_index: int) -> list[bpy.types.Object]:
    lights = batch.lights
    power_w, color = spot_power_and_color(lights.flux_w)
    keep = np.flatnonzero(power_w > 0.0)
    positions = lights.positions_m + lights.directions * batch.offset_m
    # Setting a property through RNA queues a window-manager notifier that names the ID;
    # headless nothing drains that queue, and Blender scans all of it for every ID it later
    # deletes, so removing n such lights costs O(n^2) (21,000 lights: 18 s). The settings
    # shared by every light come from one template copied per light and the rest is written
    # in bulk with foreach_set, which queues nothing.
    template = bpy.data.lights.new("Bounce", "SPOT")
    template.spot_size = SPOT_SIZE_RAD
    template.spot_blend = SPOT_BLEND
    template.shadow_soft_size = 0.0
    template.show_cone = False
    # EEVEE cuts every light off at a radius set by its power; bounce lights are many and
    # weak, so they get an explicit reach instead of going silently black.
    template.use_custom_distance = True
    template.cutoff_distance = batch.reach_m
    staging = bpy.data.collections.new("IndirectSpotlights staging")
    created: list[bpy.types.Object] = []
    try:
        for row in keep:
            name = f"Bounce.{first_index + len(created):05d}"
            ob = bpy.data.objects.new(name, template.copy())
            created.append(ob)
            staging.objects.link(ob)
            tag = ob.indirect_spotlight
            tag.generated = True
            tag.sun = batch.sun
            tag.flux_w = lights.flux_w[row].tolist()
            tag.texel_count = int(lights.texel_count[row])
            tag.area_m2 = float(lights.area_m2[row])
        aims = [Vector(direction).to_track_quat("-Z", "Y") for direction in
                lights.directions[keep].tolist()]
        staging.objects.foreach_set("location", positions[keep].astype(np.float32).ravel())
        staging.objects.foreach_set("rotation_mode", np.zeros(len(keep), dtype=np.int32))  # QUATERNION
        staging.objects.foreach_set("rotation_quaternion",
                                    np.array(aims, dtype=np.float32).ravel())
        _set_light_values([ob.data for ob in created], power_w[keep], color[keep])
    except BaseException:
        _discard(created)
        raise
    finally:
        bpy.data.batch_remove(ids=[staging, template])
    return created


def _set_light_values(data: list[bpy.types.Light], power_w: np.ndarray,
                      color: np.ndarray) -> None:
    """Power (k,) W and colour (k, 3) of the light data blocks, in bulk (see _build)."""
    if not data:
        return
    every = bpy.data.lights
    row_of = {light.as_pointer(): index for index, light in enumerate(every)}
    rows = np.array([row_of[light.as_pointer()] for light in data])
    energy = np.empty(len(every), dtype=np.float32)
    every.foreach_get("energy", energy)
    energy[rows] = power_w
    every.foreach_set("energy", energy)
    colors = np.empty(3 * len(every), dtype=np.float32)
    every.foreach_get("color", colors)
    colors.reshape(-1, 3)[rows] = color
    every.foreach_set("color", colors)


def _discard(objects: list[bpy.types.Object]) -> None:
    data = [ob.data for ob in objects]
    bpy.data.batch_remove(ids=list(objects) + data)


def emit(scene: bpy.types.Scene, batches: list[LightBatch]) -> list[bpy.types.Object]:
    """Replace the scene's generated lights by the batches' lights; returns the new objects."""
    created: list[bpy.types.Object] = []
    try:
        for batch in batches:
            created.extend(_build(batch, len(created)))
        remove_generated(scene)
        collection = output_collection(scene)
        for ob in created:
            collection.objects.link(ob)
    except BaseException:
        _discard([ob for ob in created if ob.users_collection == ()])
        raise
    return created


def emitted_flux_w(objects: list[bpy.types.Object]) -> np.ndarray:
    """Flux (3,) W per channel that the given spot lights emit, read back from Blender."""
    if not objects:
        return np.zeros(3)
    power = np.array([ob.data.energy for ob in objects])
    color = np.array([tuple(ob.data.color) for ob in objects])
    return emitted_flux_of_spot(power, color).sum(axis=0)
