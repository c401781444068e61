"""Small scenes with answers known by hand, built with bpy.data (for the bpy tests)."""

from __future__ import annotations

import math

import bpy
from mathutils import Vector


def diffuse_material(name: str, rgb) -> bpy.types.Material:
    """A pure Diffuse BSDF: its Diffuse Color pass is exactly `rgb`. (demo/scenes.py has the
    same; this copy stays because the install test runs builders without the checkout.)"""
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


def plane(scene, name="Plane", size=4.0, location=(0.0, 0.0, 0.0), rgb=(0.5, 0.25, 0.1),
          flip=False) -> bpy.types.Object:
    """A square of edge `size` m in the XY plane, normal +Z (or -Z with flip)."""
    h = size / 2.0
    verts = [(-h, -h, 0.0), (h, -h, 0.0), (h, h, 0.0), (-h, h, 0.0)]
    face = (0, 3, 2, 1) if flip else (0, 1, 2, 3)
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], [face])
    mesh.materials.append(diffuse_material(name + " material", rgb))
    ob = bpy.data.objects.new(name, mesh)
    ob.location = location
    scene.collection.objects.link(ob)
    return ob


def sun(scene, direction=(0.0, 0.0, -1.0), strength=3.0, color=(1.0, 1.0, 1.0),
        name="Sun") -> bpy.types.Object:
    """A sun whose light travels along `direction`."""
    data = bpy.data.lights.new(name, "SUN")
    data.energy = strength
    data.color = color
    ob = bpy.data.objects.new(name, data)
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = Vector(direction).normalized().to_track_quat("-Z", "Y")
    scene.collection.objects.link(ob)
    return ob


def point_light(scene, name="Key", location=(0.0, 0.0, 3.0), power=100.0) -> bpy.types.Object:
    data = bpy.data.lights.new(name, "POINT")
    data.energy = power
    ob = bpy.data.objects.new(name, data)
    ob.location = location
    scene.collection.objects.link(ob)
    return ob


def small_level(scene, shift=(0.0, 0.0, 0.0)) -> None:
    """A 6 m floor, a red wall and a blue box, lit by a sun, moved by `shift` (m). The parts
    sit at locations that stay exact in float32 for any shift that is a multiple of 1/64 m
    up to 130 km, so the level far away is exactly the level at the origin, shifted."""
    def at(x, y, z):
        return (shift[0] + x, shift[1] + y, shift[2] + z)

    plane(scene, "Floor", size=6.0, location=at(0.0, 0.0, 0.0), rgb=(0.6, 0.6, 0.6))
    wall = plane(scene, "Wall", size=3.0, location=at(2.5, 0.0, 1.5), rgb=(0.8, 0.1, 0.1))
    wall.rotation_euler = (0.0, math.radians(-90.0), 0.0)
    mesh = bpy.data.meshes.new("Box")
    corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)]
    mesh.from_pydata(corners, [], [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6),
                                   (0, 2, 6, 4), (1, 5, 7, 3)])
    mesh.materials.append(diffuse_material("Box material", (0.2, 0.3, 0.7)))
    box = bpy.data.objects.new("Box", mesh)
    box.location = at(-1.0, 0.5, 0.0)
    scene.collection.objects.link(box)
    sun(scene, direction=(0.45, 0.3, -0.84))


ROOF_SUN_DIRECTION = (0.3, 0.2, -1.0)
"""The sun of the conftest `roof` fixture (over ribbed_roof)."""


def ribbed_roof(scene, size=8.0, period=0.25, height=0.12, rgb=(0.8, 0.8, 0.8)):
    """A square corrugated roof of edge `size` m in the XY plane: ridges along Y, `period` m
    apart and `height` m high (faces about 44 degrees steep at the defaults), facing up."""
    h = size / 2.0
    strips = int(round(size / period * 2.0))
    verts = []
    for index in range(strips + 1):
        x = -h + index * size / strips
        z = height if index % 2 else 0.0
        verts += [(x, -h, z), (x, h, z)]
    faces = [(2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1) for i in range(strips)]
    mesh = bpy.data.meshes.new("Roof")
    mesh.from_pydata(verts, [], faces)
    mesh.materials.append(diffuse_material("Roof material", rgb))
    ob = bpy.data.objects.new("Roof", mesh)
    scene.collection.objects.link(ob)
    return ob


def camera(scene, location=(0.0, 0.0, 9.0)) -> bpy.types.Object:
    """The scene camera at `location`, looking straight down."""
    ob = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    ob.location = location
    scene.collection.objects.link(ob)
    scene.camera = ob
    return ob


def cycles_error(bake_settings, image_px: int = 48, samples: int = 64):
    """The Cycles comparison (metrics.Comparison) of a bake of the context's scene with these
    settings against its one-bounce truth: a small evaluation, no EEVEE, no per-texel run."""
    from indirect_spotlights.bake.evaluation.evaluate import EvaluateSettings, evaluate

    return evaluate(bpy.context, EvaluateSettings(
        bake=bake_settings, image_px=image_px, truth_samples=samples, light_samples=samples,
        eevee=False, texel_resolution=0, light_noise=False)).baked.cycles.error

