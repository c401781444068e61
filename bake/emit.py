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
    positions = lights.positions_m + lights.directions * batch.offset_m
    created: list[bpy.types.Object] = []
    try:
        for row in range(lights.count):
            if power_w[row] <= 0.0:
                continue
            name = f"Bounce.{first_index + len(created):05d}"
            data = bpy.data.lights.new(name, "SPOT")
            ob = bpy.data.objects.new(name, data)
            created.append(ob)
            data.spot_size = SPOT_SIZE_RAD
            data.spot_blend = SPOT_BLEND
            data.energy = float(power_w[row])
            data.color = color[row].tolist()
            data.shadow_soft_size = 0.0
            data.show_cone = False
            # EEVEE cuts every light off at a radius set by its power; bounce lights are many
            # and weak, so they get an explicit reach instead of going silently black.
            data.use_custom_distance = True
            data.cutoff_distance = batch.reach_m
            ob.location = positions[row].tolist()
            ob.rotation_mode = "QUATERNION"
            ob.rotation_quaternion = Vector(lights.directions[row].tolist()).to_track_quat("-Z", "Y")
            tag = ob.indirect_spotlight
            tag.generated = True
            tag.sun = batch.sun
            tag.flux_w = lights.flux_w[row].tolist()
            tag.texel_count = int(lights.texel_count[row])
            tag.area_m2 = float(lights.area_m2[row])
    except BaseException:
        _discard(created)
        raise
    return created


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
        for index, ob in enumerate(created):
            collection.objects.link(ob)
            # Built while the old lights still held their names; take the plain name now.
            name = f"Bounce.{index:05d}"
            if ob.name != name:
                ob.name = ob.data.name = name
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
