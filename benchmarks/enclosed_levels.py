"""Two closed buildings in open sunlit ground, the shape where adaptive clusters fail (issue
#18): the sunlit interior is a small share of the sun's view, next to a large sunlit roof and
ground outside that face the same way as the floors inside. For benchmarks.

nave: a 40 x 14 x 16 m nave on 60 x 60 m of ground, lit through sixteen 1.2 x 3 m
    clerestory windows in its south wall onto its floor and two rows of pillars; the
    camera stands inside. About 1.5% of the sun's view falls inside.
storeys: a three-storey 24 x 12 m building on 60 x 60 m of ground, each storey lit through
    a band of openings in its south wall (sill 1 m, lintel 2.6 m, piers every 3 m), with a
    row of columns inside; the camera stands on the middle storey. Its floors face up, as
    the ground and the roof do.

Diffuse coloured materials, a few hundred polygons each. Build one: `build("nave")` or
`build("storeys")`; each returns the scene, camera set.
"""

from __future__ import annotations

import bpy

from indirect_spotlights.demo import scenes


def _materials() -> dict:
    colours = {"stone": (0.7, 0.65, 0.55), "floor": (0.55, 0.45, 0.35),
               "ochre": (0.75, 0.5, 0.2), "blue": (0.2, 0.3, 0.6), "ground": (0.35, 0.4, 0.3),
               "white": (0.8, 0.8, 0.78)}
    return {name: scenes.diffuse_material(name, rgb) for name, rgb in colours.items()}


def _wall_with_openings(scene, name, y0, y1, x0, x1, z0, z1, openings, material):
    """A wall between y0 and y1 (m), x0..x1 wide and z0..z1 high, with rectangular openings
    (x_low, x_high, z_low, z_high) m in one band: below, above and between them."""
    low = min(o[2] for o in openings)
    high = max(o[3] for o in openings)
    scenes.box(scene, f"{name} below", (x0, y0, z0), (x1, y1, low), material)
    scenes.box(scene, f"{name} above", (x0, y0, high), (x1, y1, z1), material)
    edges = [x0] + [edge for o in sorted(openings) for edge in o[:2]] + [x1]
    for index in range(0, len(edges), 2):
        if edges[index + 1] > edges[index]:
            scenes.box(scene, f"{name} pier {index // 2}", (edges[index], y0, low),
                       (edges[index + 1], y1, high), material)


def build_nave() -> bpy.types.Scene:
    scene = scenes.reset((4, 3))
    m = _materials()
    x, y, h, t = 20.0, 7.0, 16.0, 0.6
    scenes.box(scene, "Ground", (-30, -30, -0.4), (30, 30, 0.0), m["ground"])
    scenes.box(scene, "Floor", (-x, -y, 0.0), (x, y, 0.05), m["floor"])
    scenes.box(scene, "Roof", (-x - t - 0.5, -y - t - 0.5, h), (x + t + 0.5, y + t + 0.5,
                                                                 h + t), m["stone"])
    scenes.box(scene, "Wall north", (-x - t, y, 0.0), (x + t, y + t, h), m["ochre"])
    scenes.box(scene, "Wall west", (-x - t, -y, 0.0), (-x, y, h), m["blue"])
    scenes.box(scene, "Wall east", (x, -y, 0.0), (x + t, y, h), m["ochre"])
    windows = [(c - 0.6, c + 0.6, 10.5, 13.5) for c in (-18.75 + 2.5 * i for i in range(16))]
    _wall_with_openings(scene, "Wall south", -y - t, -y, -x - t, x + t, 0.0, h, windows,
                        m["ochre"])
    for row in (-3.5, 3.5):
        for column in range(-16, 17, 4):
            scenes.box(scene, f"Pillar {column:+d} {row:+.1f}", (column - 0.4, row - 0.4, 0.0),
                       (column + 0.4, row + 0.4, h), m["stone"])
    scenes.sun(scene, (0.15, 0.7, -0.7), 5.0)
    scenes.camera(scene, (-18.5, 0.0, 1.7), (10.0, -1.0, 5.0), 75.0)
    return scene


def build_storeys() -> bpy.types.Scene:
    scene = scenes.reset((4, 3))
    m = _materials()
    x, y, storey, slab, t = 12.0, 6.0, 4.0, 0.4, 0.4
    scenes.box(scene, "Ground", (-30, -30, -0.4), (30, 30, 0.0), m["ground"])
    scenes.box(scene, "Floor 0", (-x, -y, 0.0), (x, y, 0.05), m["floor"])
    for level in (1, 2, 3):  # two floor slabs and the roof
        z = level * storey
        scenes.box(scene, "Roof" if level == 3 else f"Floor {level}", (-x - t, -y - t, z - slab),
                   (x + t, y + t, z), m["white" if level == 3 else "floor"])
    scenes.box(scene, "Wall north", (-x - t, y, 0.0), (x + t, y + t, 3 * storey - slab),
               m["ochre"])
    scenes.box(scene, "Wall west", (-x - t, -y, 0.0), (-x, y, 3 * storey - slab), m["blue"])
    scenes.box(scene, "Wall east", (x, -y, 0.0), (x + t, y, 3 * storey - slab), m["ochre"])
    for level in range(3):
        base = level * storey
        openings = [(c - 1.2, c + 1.2, base + 1.0, base + 2.6)
                    for c in (-10.5 + 3.0 * i for i in range(8))]
        _wall_with_openings(scene, f"Wall south {level}", -y - t, -y, -x - t, x + t, base,
                            base + storey - slab, openings, m["ochre"])
        for column in range(-9, 10, 6):
            scenes.box(scene, f"Column {level} {column:+d}", (column - 0.3, -0.3, base),
                       (column + 0.3, 0.3, base + storey - slab), m["stone"])
    scenes.sun(scene, (0.2, 0.8, -0.55), 5.0)
    scenes.camera(scene, (-11.0, 5.0, 5.6), (6.0, -3.0, 4.4), 75.0)
    return scene


BUILDERS = {"nave": build_nave, "storeys": build_storeys}


def build(name: str) -> bpy.types.Scene:
    return BUILDERS[name]()
