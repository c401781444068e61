"""Small scenes with answers known by hand, built with bpy.data (for the bpy tests)."""

from __future__ import annotations

import bpy
from mathutils import Vector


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
