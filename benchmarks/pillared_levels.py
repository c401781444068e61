"""Two closed, pillared buildings lit through many small openings (issue #32), for benchmarks.

basilica: a nave 40 m long and 12 m wide between two arcades of octagonal columns, an
    aisle 5 m wide beyond each arcade, 1.2 m thick outer walls pierced by small windows
    (1 x 2 m, every 4 m), a clerestory of small windows above the arcades, a west facade
    with a rose window (a 4.4 m round opening cut by eight radial bars), a closed flat
    ceiling under a pitched roof over the nave and lean-to roofs over the aisles, on 80 x 80 m
    of sunlit ground. The sun comes from the south-west, through the south aisle's windows,
    the clerestory and the rose; the camera stands in the nave at the east end looking west.
castle: a castle hall 30 x 12 m inside with 2 m thick walls, five deep window bays in its
    south wall and two in its east gable (each 1.2 x 2.4 m, with a window seat), a row of
    four square pillars down its middle, and a timber roof: a pitched covering over nine tie
    beams and pairs of rafters, on 70 x 70 m of ground. The camera stands at the west end.

Diffuse coloured materials, no more than a few thousand polygons each. `build(name)` returns
the scene, camera set.
"""

from __future__ import annotations

import math

import bpy

from indirect_spotlights.demo import scenes


def _materials() -> dict:
    colours = {"stone": (0.7, 0.65, 0.55), "floor": (0.55, 0.45, 0.35),
               "ochre": (0.75, 0.5, 0.2), "plaster": (0.8, 0.78, 0.72),
               "blue": (0.25, 0.3, 0.55), "ground": (0.35, 0.4, 0.3),
               "timber": (0.45, 0.3, 0.18), "tile": (0.6, 0.3, 0.22)}
    return {name: scenes.diffuse_material(name, rgb) for name, rgb in colours.items()}


def _pierced_wall(scene, name, axis, across, along, z, openings, material):
    """A wall of boxes with rectangular openings. axis 'x': the wall runs along x, its
    thickness across y (across = (y0, y1)); 'y': along y, thickness across x. along =
    (a0, a1), z = (z0, z1) m; openings: (a_low, a_high, z_low, z_high) m, in one band."""
    def place(name_, a0, a1, z0, z1):
        if a1 <= a0 or z1 <= z0:
            return
        low = (a0, across[0], z0) if axis == "x" else (across[0], a0, z0)
        high = (a1, across[1], z1) if axis == "x" else (across[1], a1, z1)
        scenes.box(scene, name_, low, high, material)

    low_z = min(o[2] for o in openings)
    high_z = max(o[3] for o in openings)
    place(f"{name} below", along[0], along[1], z[0], low_z)
    place(f"{name} above", along[0], along[1], high_z, z[1])
    edges = [along[0]] + [edge for o in sorted(openings) for edge in o[:2]] + [along[1]]
    for index in range(0, len(edges), 2):
        place(f"{name} pier {index // 2}", edges[index], edges[index + 1], low_z, high_z)


def _column(scene, name, x, y, radius_m, z0, z1, material, sides=8):
    """An upright prism of `sides` faces round (x, y), from z0 to z1 m."""
    ring = [(x + radius_m * math.cos(2 * math.pi * (i + 0.5) / sides),
             y + radius_m * math.sin(2 * math.pi * (i + 0.5) / sides)) for i in range(sides)]
    verts = [(px, py, z0) for px, py in ring] + [(px, py, z1) for px, py in ring]
    faces = [tuple(reversed(range(sides))), tuple(range(sides, 2 * sides))]
    faces += [(i, (i + 1) % sides, sides + (i + 1) % sides, sides + i) for i in range(sides)]
    return scenes.mesh_object(scene, name, verts, faces, material)


def _gable_roof(scene, name, x0, x1, y0, y1, z_eaves, z_ridge, thickness_m, material):
    """A pitched roof along x: two sloping slabs from the eaves at y0 and y1 to the ridge at
    the middle, each a closed prism `thickness_m` deep."""
    mid = (y0 + y1) / 2.0
    for side, (ya, yb) in (("south", (y0, mid)), ("north", (y1, mid))):
        verts = [(x0, ya, z_eaves), (x1, ya, z_eaves), (x1, yb, z_ridge), (x0, yb, z_ridge)]
        verts += [(vx, vy, vz + thickness_m) for vx, vy, vz in verts]
        faces = [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3),
                 (3, 7, 4, 0)]
        if side == "south":  # the faces above wind inwards there: turn them round
            faces = [tuple(reversed(face)) for face in faces]
        scenes.mesh_object(scene, f"{name} {side}", verts, faces, material)


def _rose_facade(scene, x0, x1, y0, y1, z0, z1, centre_z, radius_m, material):
    """The west facade, x0..x1 thick: a wall with a square opening round a rose window of
    `radius_m`, its corners filled, cut by eight radial bars and a hub."""
    half = radius_m
    _pierced_wall(scene, "Facade", "y", (x0, x1), (y0, y1), (z0, z1),
                  [(-half, half, centre_z - half, centre_z + half)], material)
    steps = 6  # the square's corners outside the circle, filled row by row
    for row in range(steps):
        zl = centre_z - half + 2 * half * row / steps
        zh = zl + 2 * half / steps
        dz = max(abs(zl - centre_z), abs(zh - centre_z))
        inside = math.sqrt(max(half * half - dz * dz, 0.0))
        for side, (a, b) in (("south", (-half, -inside)), ("north", (inside, half))):
            if b - a > 1e-3:
                scenes.box(scene, f"Rose corner {row} {side}", (x0, a, zl), (x1, b, zh),
                           material)
    bar = 0.12
    for index in range(8):
        angle = math.pi * index / 8
        dy, dz = math.cos(angle) * radius_m, math.sin(angle) * radius_m
        verts, faces = _bar(x0 + 0.3, x1 - 0.3, (-dy, centre_z - dz), (dy, centre_z + dz), bar)
        scenes.mesh_object(scene, f"Rose bar {index}", verts, faces, material)
    scenes.box(scene, "Rose hub", (x0 + 0.3, -0.4, centre_z - 0.4), (x1 - 0.3, 0.4,
                                                                    centre_z + 0.4), material)


def _bar(x0, x1, start, end, width_m):
    """A bar's vertices and faces: a box from x0 to x1 along a line (y, z) start..end."""
    (ya, za), (yb, zb) = start, end
    length = math.hypot(yb - ya, zb - za)
    ny, nz = -(zb - za) / length * width_m / 2, (yb - ya) / length * width_m / 2
    quad = [(ya - ny, za - nz), (yb - ny, zb - nz), (yb + ny, zb + nz), (ya + ny, za + nz)]
    verts = [(x0, y, z) for y, z in quad] + [(x1, y, z) for y, z in quad]
    faces = [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3),
             (3, 7, 4, 0)]
    return verts, [tuple(reversed(face)) for face in faces]


def build_basilica() -> bpy.types.Scene:
    scene = scenes.reset((4, 3))
    m = _materials()
    x, nave, aisle, t = 20.0, 6.0, 5.0, 1.2  # half length, half nave, aisle width, walls
    outer = nave + aisle  # the aisles' outer walls' inner faces
    h_arcade, h_aisle, h_nave = 6.0, 8.0, 16.0
    scenes.box(scene, "Ground", (-40, -40, -0.4), (40, 40, 0.0), m["ground"])
    scenes.box(scene, "Floor", (-x, -outer, 0.0), (x, outer, 0.05), m["floor"])
    bays = [-18.0 + 4.0 * i for i in range(10)]  # window centres along x
    aisle_windows = [(c - 0.5, c + 0.5, 3.0, 5.0) for c in bays]
    for side, sign in (("south", -1), ("north", 1)):
        across = sorted((sign * outer, sign * (outer + t)))
        _pierced_wall(scene, f"Aisle wall {side}", "x", across, (-x - t, x + t), (0.0, h_aisle),
                      aisle_windows, m["ochre"])
        # The arcade: columns, the beam they carry, the clerestory wall above it.
        for index, cx in enumerate(range(-16, 17, 4)):
            _column(scene, f"Column {side} {index}", cx, sign * nave, 0.45, 0.0, h_arcade,
                    m["stone"])
        beam = sorted((sign * (nave - 0.5), sign * (nave + 0.5)))
        scenes.box(scene, f"Arcade beam {side}", (-x, beam[0], h_arcade), (x, beam[1],
                                                                          h_arcade + 0.8),
                   m["stone"])
        clerestory = [(c - 0.5, c + 0.5, 11.0, 13.0) for c in bays]
        _pierced_wall(scene, f"Clerestory {side}", "x", beam, (-x, x),
                      (h_arcade + 0.8, h_nave), clerestory, m["plaster"])
        roof = sorted((sign * (nave + 0.5), sign * (outer + t + 0.4)))
        scenes.box(scene, f"Aisle roof {side}", (-x - t, roof[0], h_aisle), (x + t, roof[1],
                                                                             h_aisle + 0.5),
                   m["tile"])
    scenes.box(scene, "Apse wall", (x, -outer, 0.0), (x + t, outer, h_aisle), m["blue"])
    scenes.box(scene, "Apse upper wall", (x, -nave - 0.5, h_aisle), (x + t, nave + 0.5, h_nave),
               m["blue"])
    _rose_facade(scene, -x - t, -x, -nave - 0.5, nave + 0.5, 0.0, h_nave, 11.5, 2.2,
                 m["stone"])
    for side, sign in (("south", -1), ("north", 1)):  # the facade beside the rose, aisles
        across = sorted((sign * (nave + 0.5), sign * outer))
        scenes.box(scene, f"Facade aisle {side}", (-x - t, across[0], 0.0), (-x, across[1],
                                                                            h_aisle), m["stone"])
    scenes.box(scene, "Ceiling", (-x, -nave - 0.5, h_nave), (x + t, nave + 0.5, h_nave + 0.4),
               m["plaster"])
    _gable_roof(scene, "Nave roof", -x - t - 0.3, x + t + 0.3, -nave - 1.0, nave + 1.0,
                h_nave + 0.4, h_nave + 5.0, 0.3, m["tile"])
    scenes.sun(scene, (0.45, 0.55, -0.7), 5.0)
    scenes.camera(scene, (18.0, 0.0, 1.7), (-12.0, -3.0, 6.0), 75.0)
    return scene


def build_castle() -> bpy.types.Scene:
    scene = scenes.reset((4, 3))
    m = _materials()
    x, y, t, h = 15.0, 6.0, 2.0, 9.0  # half length, half width, walls, wall height
    scenes.box(scene, "Ground", (-35, -35, -0.4), (35, 35, 0.0), m["ground"])
    scenes.box(scene, "Floor", (-x, -y, 0.0), (x, y, 0.05), m["floor"])
    bays = [(c - 0.6, c + 0.6, 2.2, 4.6) for c in (-12.0, -6.0, 0.0, 6.0, 12.0)]
    _pierced_wall(scene, "Wall south", "x", (-y - t, -y), (-x - t, x + t), (0.0, h), bays,
                  m["stone"])
    scenes.box(scene, "Wall north", (-x - t, y, 0.0), (x + t, y + t, h), m["stone"])
    scenes.box(scene, "Wall west", (-x - t, -y, 0.0), (-x, y, h), m["blue"])
    gable = [(c - 0.6, c + 0.6, 3.0, 5.4) for c in (-3.0, 3.0)]
    _pierced_wall(scene, "Wall east", "y", (x, x + t), (-y, y), (0.0, h), gable, m["ochre"])
    for index, (c0, c1, z0, _) in enumerate(bays):  # window seats inside the deep bays
        scenes.box(scene, f"Seat {index}", (c0 - 0.4, -y - 0.9, 0.0), (c1 + 0.4, -y, z0 - 1.7),
                   m["timber"])
    for index, px in enumerate((-9.0, -3.0, 3.0, 9.0)):
        scenes.box(scene, f"Pillar {index}", (px - 0.5, -0.5, 0.0), (px + 0.5, 0.5, h),
                   m["plaster"])
    scenes.box(scene, "Ridge beam", (-x, -0.2, h - 0.5), (x, 0.2, h), m["timber"])
    for index, bx in enumerate(range(-14, 15, 3)[:10]):
        bx = float(bx) + 0.5
        scenes.box(scene, f"Tie beam {index}", (bx - 0.2, -y, h - 0.6), (bx + 0.2, y, h - 0.2),
                   m["timber"])
        for side, sign in (("south", -1), ("north", 1)):
            verts, faces = _bar(-0.15, 0.15, (sign * y, h - 0.2), (0.0, h + 4.0), 0.3)
            verts = [(bx + vx, vy, vz) for vx, vy, vz in verts]
            scenes.mesh_object(scene, f"Rafter {index} {side}", verts, faces, m["timber"])
    _gable_roof(scene, "Roof", -x - t, x + t, -y - t, y + t, h, h + 4.3, 0.3, m["tile"])
    for side, gx in (("west", -x - t), ("east", x)):  # the gables' triangles above the walls
        verts = [(gx, -y - t, h), (gx, y + t, h), (gx, 0.0, h + 4.3)]
        verts += [(vx + t, vy, vz) for vx, vy, vz in verts]
        faces = [(0, 2, 1), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)]
        scenes.mesh_object(scene, f"Gable {side}", verts, faces, m["stone"])
    scenes.sun(scene, (-0.3, 0.75, -0.55), 5.0)
    scenes.camera(scene, (-13.5, 3.5, 1.7), (8.0, -3.0, 3.0), 75.0)
    return scene


BUILDERS = {"basilica": build_basilica, "castle": build_castle}


def build(name: str) -> bpy.types.Scene:
    return BUILDERS[name]()
