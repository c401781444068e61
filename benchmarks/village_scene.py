"""A 60 m village for benchmarks: houses with corrugated gable roofs (0.3 m ridges), a barrel
vault and a stepped terrace on a ground plane, grey diffuse, under an oblique sun.

Built for benchmarks/covered_cut.py as a scene outside the suite: its roofs' ridges are
finer than an RSM texel (0.47 m at RSM 128), as the monastery's tiles are.
"""

from __future__ import annotations

import math

import bpy

from indirect_spotlights.demo import scenes

OVERHANG_M = 0.4
"""Each roof reaches this far past its house's walls."""


def _tiled_gable(scene, name, x0, y0, width_m, depth_m, eave_m, pitch_deg, material,
                 period_m=0.3, ridge_m=0.08) -> bpy.types.Object:
    """Two slopes rising across x to a ridge along y, corrugated along y (ridges running down
    the slope, period_m apart and ridge_m high)."""
    half = width_m / 2.0 + OVERHANG_M
    rise = half * math.tan(math.radians(pitch_deg))
    middle = x0 + width_m / 2.0
    strips = int(round((depth_m + 2.0 * OVERHANG_M) / period_m * 2.0))
    verts, faces = [], []
    for side in (-1.0, 1.0):
        base = len(verts)
        for index in range(strips + 1):
            y = y0 - OVERHANG_M + index * (depth_m + 2.0 * OVERHANG_M) / strips
            lift = ridge_m if index % 2 else 0.0
            verts += [(middle + side * half, y, eave_m - 0.2 + lift),
                      (middle, y, eave_m - 0.2 + rise + lift)]
        for index in range(strips):
            a = base + 2 * index
            faces.append((a, a + 2, a + 3, a + 1) if side < 0 else (a, a + 1, a + 3, a + 2))
    return scenes.mesh_object(scene, name, verts, faces, material)


def _vault(scene, name, x_m, y0, radius_m, length_m, material, segments=24):
    """A half cylinder along y standing on the ground, centred at x_m."""
    verts, faces = [], []
    for index in range(segments + 1):
        angle = math.pi * index / segments
        x, z = x_m + radius_m * math.cos(angle), radius_m * math.sin(angle)
        verts += [(x, y0, z), (x, y0 + length_m, z)]
    faces = [(2 * i, 2 * i + 1, 2 * i + 3, 2 * i + 2) for i in range(segments)]
    return scenes.mesh_object(scene, name, verts, faces, material)


def _stairs(scene, name, x0, y0, width_m, steps, rise_m, run_m, material):
    verts, faces = [], []
    for step in range(steps):
        z0, z1, y = step * rise_m, (step + 1) * rise_m, y0 + step * run_m
        b = len(verts)
        verts += [(x0, y, z0), (x0 + width_m, y, z0), (x0 + width_m, y, z1), (x0, y, z1),
                  (x0, y + run_m, z1), (x0 + width_m, y + run_m, z1)]
        faces += [(b, b + 1, b + 2, b + 3), (b + 3, b + 2, b + 5, b + 4)]
    return scenes.mesh_object(scene, name, verts, faces, material)


def build_village() -> bpy.types.Scene:
    """The village in a fresh empty file: seven houses 3-5 m high under 28-36 degree roofs,
    a 3 m vault, a 3.6 m terrace of 12 steps; a sun from the south-west, 55 degree camera."""
    scene = scenes.reset((4, 3))
    grey = scenes.diffuse_material("Village grey", (0.6, 0.6, 0.6))
    scenes.mesh_object(scene, "Ground",
                       [(-30, -30, 0), (30, -30, 0), (30, 30, 0), (-30, 30, 0)],
                       [(0, 1, 2, 3)], grey)
    house = 0
    for x0 in (-20.0, -5.0, 10.0):
        for y0 in (-20.0, -4.0, 12.0):
            house += 1
            if (x0, y0) == (-5.0, -4.0):
                _vault(scene, "Vault", x0 + 3.0, y0, 3.0, 9.0, grey)
            elif (x0, y0) == (10.0, -20.0):
                _stairs(scene, "Terrace", x0, y0, 7.0, 12, 0.3, 0.45, grey)
            else:
                height_m = 3.0 + house % 3
                scenes.box(scene, f"House {house}", (x0, y0, 0.0),
                           (x0 + 6.0, y0 + 7.0, height_m), grey)
                _tiled_gable(scene, f"Roof {house}", x0, y0, 6.0, 7.0, height_m,
                             28.0 + 4.0 * (house % 3), grey)
    scenes.sun(scene, (0.4, -0.3, -0.85), 5.0)
    scenes.camera(scene, (-32.0, -38.0, 26.0), (0.0, 0.0, 0.0), 55.0)
    return scene
