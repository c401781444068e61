"""Procedural scenes of the accuracy suite (bpy): a room lit through a window, an open
outdoor scene with coloured blocks, and the samurai monastery (an OBJ from the pybullet
wheel, fetched by benchmarks/accuracy_sweep.py, never committed).

Every builder resets to an empty file and returns the scene, with a sun, a camera, a black
world and pure diffuse materials (so a material's Diffuse Color pass is exactly its albedo).
"""

from __future__ import annotations

import math

import bpy
from mathutils import Vector

from ..bake.blender.render_scene import make_black


def diffuse_material(name: str, rgb) -> bpy.types.Material:
    """A pure Diffuse BSDF: its Diffuse Color pass is exactly `rgb`."""
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):  # 5.0 gives every new material a node tree
        material.use_nodes = True
    nodes = material.node_tree.nodes
    nodes.clear()
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*rgb, 1.0)
    output = nodes.new("ShaderNodeOutputMaterial")
    material.node_tree.links.new(bsdf.outputs["BSDF"], output.inputs["Surface"])
    return material


def mesh_object(scene, name: str, verts, faces, material) -> bpy.types.Object:
    """A mesh object of these vertices (metres) and faces with one material, in the scene."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(material)
    ob = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(ob)
    return ob


def box(scene, name: str, low, high, material) -> bpy.types.Object:
    """An axis-aligned box from corner `low` to corner `high` (metres), outward normals."""
    (x0, y0, z0), (x1, y1, z1) = low, high
    verts = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
             (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    return mesh_object(scene, name, verts, faces, material)


def reset(resolution=(1, 1)) -> bpy.types.Scene:
    """An empty file with a black world, its output 1000 x `resolution` pixels; the scene."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    world = make_black(bpy.data.worlds.new("Black"))
    scene.world = world
    scene.render.resolution_x, scene.render.resolution_y = (1000 * resolution[0],
                                                            1000 * resolution[1])
    return scene


def sun(scene, direction, strength_w_m2: float) -> bpy.types.Object:
    """A sharp sun (angle 0) shining along `direction` at this strength, in the scene."""
    data = bpy.data.lights.new("Sun", "SUN")
    data.energy = strength_w_m2
    data.angle = 0.0
    ob = bpy.data.objects.new("Sun", data)
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = Vector(direction).normalized().to_track_quat("-Z", "Y")
    scene.collection.objects.link(ob)
    return ob


def camera(scene, location, target, angle_deg: float) -> bpy.types.Object:
    """The scene's camera: at `location`, looking at `target`, with this field of view."""
    data = bpy.data.cameras.new("Camera")
    data.angle = math.radians(angle_deg)
    ob = bpy.data.objects.new("Camera", data)
    ob.location = location
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y")
    scene.collection.objects.link(ob)
    scene.camera = ob
    return ob


def build_interior() -> bpy.types.Scene:
    """A 6 x 4 x 3 m room with 0.2 m walls, a 1.6 x 1.4 m window in its south wall (-y), a
    table and a cabinet. The sun shines in through the window onto the floor; everything
    else is lit by the bounce."""
    scene = reset((4, 3))
    floor = diffuse_material("Oak floor", (0.55, 0.36, 0.2))
    plaster = diffuse_material("Plaster", (0.8, 0.78, 0.72))
    blue = diffuse_material("Blue wall", (0.15, 0.25, 0.6))
    red = diffuse_material("Red cabinet", (0.7, 0.12, 0.08))
    t = 0.2
    box(scene, "Floor", (-3 - t, -2 - t, -t), (3 + t, 2 + t, 0.0), floor)
    box(scene, "Ceiling", (-3 - t, -2 - t, 3.0), (3 + t, 2 + t, 3 + t), plaster)
    box(scene, "North wall", (-3, 2, 0), (3, 2 + t, 3), plaster)
    box(scene, "West wall", (-3 - t, -2, 0), (-3, 2, 3), blue)
    box(scene, "East wall", (3, -2, 0), (3 + t, 2, 3), plaster)
    # South wall around the window opening x in [-1.3, 0.3], z in [0.9, 2.3].
    for name, low, high in (("South wall left", (-3, -2 - t, 0), (-1.3, -2, 3)),
                            ("South wall right", (0.3, -2 - t, 0), (3, -2, 3)),
                            ("South wall below", (-1.3, -2 - t, 0), (0.3, -2, 0.9)),
                            ("South wall above", (-1.3, -2 - t, 2.3), (0.3, -2, 3))):
        box(scene, name, low, high, plaster)
    box(scene, "Table", (0.6, -0.2, 0.0), (1.8, 0.6, 0.75), plaster)
    box(scene, "Cabinet", (-2.9, 0.8, 0.0), (-2.4, 1.9, 1.8), red)
    sun(scene, (0.35, 0.8, -0.5), 5.0)
    camera(scene, (2.6, -1.7, 1.6), (-1.0, 1.2, 0.9), 75.0)
    return scene


def build_outdoor() -> bpy.types.Scene:
    """A 24 x 24 m grey-green ground with coloured blocks, under a sun 40 degrees high."""
    scene = reset((4, 3))
    ground = diffuse_material("Ground", (0.35, 0.4, 0.3))
    colours = {"Red": (0.75, 0.1, 0.08), "Yellow": (0.8, 0.7, 0.1), "Blue": (0.1, 0.2, 0.7),
               "White": (0.85, 0.85, 0.85), "Green": (0.15, 0.6, 0.2)}
    materials = {name: diffuse_material(name, rgb) for name, rgb in colours.items()}
    box(scene, "Ground", (-12, -12, -0.2), (12, 12, 0.0), ground)
    for name, low, high in (("Red", (-4, 1, 0), (-1, 2, 4)),
                            ("Yellow", (0, 2, 0), (3, 5, 1.5)),
                            ("Blue", (1, -1.5, 0), (2.5, 0, 2.5)),
                            ("White", (-3.5, -3, 0), (-1.5, -1, 1.0)),
                            ("Green", (3.5, -2, 0), (4.5, 3, 3.0))):
        box(scene, f"{name} block", low, high, materials[name])
    sun(scene, (-0.55, 0.45, -0.64), 5.0)
    camera(scene, (5.5, -9.0, 3.2), (0.0, 1.0, 1.0), 55.0)
    return scene


def build_samurai(obj_path: str) -> bpy.types.Scene:
    """The pybullet samurai monastery (about 125 x 121 x 30 m, 124,990 triangles), every
    material replaced by a pure diffuse one of its own Kd (a 0.64 grey: the file's specular
    Ks would add a glossy bounce that the baked lights do not model)."""
    scene = reset((4, 3))
    bpy.ops.wm.obj_import(filepath=obj_path)
    grey = diffuse_material("Monastery grey", (0.64, 0.64, 0.64))
    for ob in scene.objects:
        if ob.type == "MESH":
            ob.data.materials.clear()
            ob.data.materials.append(grey)
            ob.select_set(False)
    sun(scene, (0.45, 0.35, -0.82), 5.0)
    camera(scene, (-20.0, -30.0, 18.0), (10.0, 5.0, 2.0), 60.0)
    return scene
