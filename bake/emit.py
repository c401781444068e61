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


def _new_light(name: str) -> bpy.types.Object:
    return bpy.data.objects.new(name, bpy.data.lights.new(name, "SPOT"))


def _apply(ob: bpy.types.Object, sun: bpy.types.Object, position, rotation, power_w: float,
           color, flux_w, texel_count: int, area_m2: float, reach_m: float) -> None:
    """Make `ob` the spot light of one cluster (every field, so a reused light is fresh)."""
    data = ob.data
    data.spot_size = SPOT_SIZE_RAD
    data.spot_blend = SPOT_BLEND
    data.energy = power_w
    data.color = color
    data.shadow_soft_size = 0.0
    data.show_cone = False
    # EEVEE cuts every light off at a radius set by its power; bounce lights are many and
    # weak, so they get an explicit reach instead of going silently black.
    data.use_custom_distance = True
    data.cutoff_distance = reach_m
    ob.location = position
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = rotation
    ob.scale = (1.0, 1.0, 1.0)
    tag = ob.indirect_spotlight
    tag.generated = True
    tag.sun = sun
    tag.flux_w = flux_w
    tag.texel_count = texel_count
    tag.area_m2 = area_m2


def _rows(batches: list[LightBatch]) -> list[tuple]:
    """The arguments of _apply for every light that carries flux, in batch order."""
    rows = []
    for batch in batches:
        lights = batch.lights
        power_w, color = spot_power_and_color(lights.flux_w)
        positions = lights.positions_m + lights.directions * batch.offset_m
        values = (positions, lights.directions, power_w, color, lights.flux_w)
        if not all(np.all(np.isfinite(v)) for v in values):
            raise ValueError("refusing to emit lights with NaN or infinite values")
        for row in np.flatnonzero(power_w > 0.0):
            rotation = Vector(lights.directions[row].tolist()).to_track_quat("-Z", "Y")
            rows.append((batch.sun, positions[row].tolist(), rotation, float(power_w[row]),
                         color[row].tolist(), lights.flux_w[row].tolist(),
                         int(lights.texel_count[row]), float(lights.area_m2[row]),
                         batch.reach_m))
    return rows


def _discard(objects: list[bpy.types.Object]) -> None:
    data = [ob.data for ob in objects]
    bpy.data.batch_remove(ids=list(objects) + data)


def emit(scene: bpy.types.Scene, batches: list[LightBatch]) -> list[bpy.types.Object]:
    """Replace the scene's generated lights by the batches' lights; returns the lights.

    The previous bake's light objects are reused in name order (deleting and creating
    thousands of IDs costs seconds; updating them costs milliseconds); only the shortfall
    is created and only the surplus deleted. Everything that can fail (values, new IDs)
    happens before the first existing light is changed.
    """
    rows = _rows(batches)
    existing = sorted(generated_lights(scene), key=lambda ob: ob.name)
    reusable = [ob for ob in existing if ob.data.type == "SPOT" and ob.data.users == 1]
    reused = reusable[:len(rows)]
    created: list[bpy.types.Object] = []
    try:
        taken = set(bpy.data.objects.keys())
        index = 0
        while len(reused) + len(created) < len(rows):
            name = f"Bounce.{index:05d}"
            index += 1
            if name in taken:
                continue
            created.append(_new_light(name))
        collection = output_collection(scene)
    except BaseException:
        _discard(created)
        raise
    objects = reused + created
    for ob, row in zip(objects, rows):
        _apply(ob, *row)
    for ob in created:
        collection.objects.link(ob)
    kept = set(reused)
    surplus = [ob for ob in existing if ob not in kept]
    if surplus:
        data = [ob.data for ob in surplus if ob.data.users <= 1]
        bpy.data.batch_remove(ids=surplus + data)
    return objects


def emitted_flux_w(objects: list[bpy.types.Object]) -> np.ndarray:
    """Flux (3,) W per channel that the given spot lights emit, read back from Blender."""
    if not objects:
        return np.zeros(3)
    power = np.array([ob.data.energy for ob in objects])
    color = np.array([tuple(ob.data.color) for ob in objects])
    return emitted_flux_of_spot(power, color).sum(axis=0)
