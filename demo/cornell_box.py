"""The Cornell box lit by a sun through its open front.

Geometry and materials: CornellBox-Original.obj by Guedis Cardenas and Morgan McGuire,
Williams College, 2011, CC BY 3.0 (see cornell_box/copyright.txt).
"""

from __future__ import annotations

import math
import os

import bpy
from mathutils import Vector

from ..bake.blender.render_scene import make_black

OBJ_PATH = os.path.join(os.path.dirname(__file__), "cornell_box", "CornellBox-Original.obj")

# Travels in through the open front (-Y after import), down onto the floor, the back wall and
# the green wall: strong colour bleeding.
SUN_DIRECTION = (0.3, 0.75, -0.6)
SUN_STRENGTH_W_M2 = 5.0


def build(sun_direction=SUN_DIRECTION, sun_strength=SUN_STRENGTH_W_M2) -> bpy.types.Scene:
    """Reset to an empty file and build the sun-lit box; returns the scene."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.wm.obj_import(filepath=OBJ_PATH)  # Y-up OBJ: the open front faces -Y in Blender
    for material in bpy.data.materials:
        # The box's own ceiling lamp is an emissive material: switch it off, the sun lights it.
        bsdf = material.node_tree.nodes.get("Principled BSDF") if material.node_tree else None
        if bsdf is not None:
            bsdf.inputs["Emission Strength"].default_value = 0.0
    for ob in scene.objects:
        ob.select_set(False)

    sun_data = bpy.data.lights.new("Sun", "SUN")
    sun_data.energy = sun_strength
    sun_data.angle = 0.0
    sun = bpy.data.objects.new("Sun", sun_data)
    sun.rotation_mode = "QUATERNION"
    sun.rotation_quaternion = Vector(sun_direction).normalized().to_track_quat("-Z", "Y")
    sun.location = (0.0, -3.0, 3.0)
    scene.collection.objects.link(sun)

    camera_data = bpy.data.cameras.new("Camera")
    camera_data.angle = math.radians(40.0)
    camera = bpy.data.objects.new("Camera", camera_data)
    camera.location = (0.0, -3.9, 1.0)
    camera.rotation_euler = (math.radians(90.0), 0.0, 0.0)
    scene.collection.objects.link(camera)
    scene.camera = camera

    world = make_black(bpy.data.worlds.new("Black"))
    scene.world = world
    return scene
