"""Two levels where bounce light passes things that should shadow it, for benchmarks.

cloister: a 14 m courtyard open to the sky, a 3 m walkway round it under a roof at 4 m,
    a colonnade of 0.5 m pillars every 2 m between them and walls outside. The sun lights
    the courtyard floor, the pillars' inner faces and the roof; the floor's bounce reaches
    the walkway between the pillars, which shadow its ceiling and back walls.
hall: a closed 24 x 10 x 8 m hall on open ground, lit through six high windows in its
    south wall onto its floor, with two rows of pillars inside. Most of the sun's view is
    the roof and the ground outside, which face the same way as the floor inside.

Neither is in the test suite; both are grey-free (coloured walls), diffuse only.
Build one: `build("cloister")` or `build("hall")`; each returns the scene, camera set.
"""

from __future__ import annotations

import bpy

from indirect_spotlights.demo import scenes


def _materials() -> dict:
    colours = {"stone": (0.7, 0.65, 0.55), "floor": (0.5, 0.45, 0.4),
               "ochre": (0.75, 0.5, 0.2), "blue": (0.2, 0.3, 0.6), "ground": (0.35, 0.4, 0.3)}
    return {name: scenes.diffuse_material(name, rgb) for name, rgb in colours.items()}


def build_cloister() -> bpy.types.Scene:
    scene = scenes.reset((4, 3))
    m = _materials()
    inner, outer, t = 7.0, 10.0, 0.3  # courtyard half-size, walkway's outer edge, thickness
    scenes.box(scene, "Floor", (-outer - t, -outer - t, -t), (outer + t, outer + t, 0.0),
               m["floor"])
    for name, low, high in (  # the walkway's roof: four slabs round the open courtyard
            ("Roof north", (-outer - t, inner, 4.0), (outer + t, outer + t, 4.0 + t)),
            ("Roof south", (-outer - t, -outer - t, 4.0), (outer + t, -inner, 4.0 + t)),
            ("Roof west", (-outer - t, -inner, 4.0), (-inner, inner, 4.0 + t)),
            ("Roof east", (inner, -inner, 4.0), (outer + t, inner, 4.0 + t))):
        scenes.box(scene, name, low, high, m["stone"])
    for name, low, high, material in (
            ("Wall north", (-outer - t, outer, 0.0), (outer + t, outer + t, 4.0), "ochre"),
            ("Wall south", (-outer - t, -outer - t, 0.0), (outer + t, -outer, 4.0), "ochre"),
            ("Wall west", (-outer - t, -outer, 0.0), (-outer, outer, 4.0), "blue"),
            ("Wall east", (outer, -outer, 0.0), (outer + t, outer, 4.0), "ochre")):
        scenes.box(scene, name, low, high, m[material])
    step = 2.0
    for index in range(8):
        along = -inner + index * step
        for x, y in ((along, -inner), (inner, along), (-along, inner), (-inner, -along)):
            scenes.box(scene, f"Pillar {x:+.0f} {y:+.0f}", (x - 0.25, y - 0.25, 0.0),
                       (x + 0.25, y + 0.25, 4.0), m["stone"])
    scenes.sun(scene, (0.3, 0.5, -0.8), 5.0)
    scenes.camera(scene, (-8.5, -8.5, 1.7), (-8.5, 6.0, 2.0), 70.0)
    return scene


def build_hall() -> bpy.types.Scene:
    scene = scenes.reset((4, 3))
    m = _materials()
    x, y, h, t = 12.0, 5.0, 8.0, 0.4
    scenes.box(scene, "Ground", (-40, -40, -t), (40, 40, 0.0), m["ground"])
    scenes.box(scene, "Floor", (-x, -y, 0.0), (x, y, 0.05), m["floor"])
    scenes.box(scene, "Roof", (-x - t, -y - t, h), (x + t, y + t, h + t), m["stone"])
    scenes.box(scene, "Wall north", (-x - t, y, 0.0), (x + t, y + t, h), m["ochre"])
    scenes.box(scene, "Wall west", (-x - t, -y, 0.0), (-x, y, h), m["blue"])
    scenes.box(scene, "Wall east", (x, -y, 0.0), (x + t, y, h), m["ochre"])
    # The south wall, with six windows 1.6 m wide from 5 m to 7 m high.
    scenes.box(scene, "Wall south low", (-x - t, -y - t, 0.0), (x + t, -y, 5.0), m["ochre"])
    scenes.box(scene, "Wall south top", (-x - t, -y - t, 7.0), (x + t, -y, h), m["ochre"])
    edges = [-x - t] + [c + s for c in (-10.0, -6.0, -2.0, 2.0, 6.0, 10.0)
                        for s in (-0.8, 0.8)] + [x + t]
    for index in range(0, len(edges), 2):
        scenes.box(scene, f"Pier {index // 2}", (edges[index], -y - t, 5.0),
                   (edges[index + 1], -y, 7.0), m["ochre"])
    for row in (-1.8, 1.8):
        for column in range(-9, 10, 3):
            scenes.box(scene, f"Pillar {column:+d} {row:+.1f}", (column - 0.3, row - 0.3, 0.0),
                       (column + 0.3, row + 0.3, h), m["stone"])
    scenes.sun(scene, (0.1, 0.75, -0.65), 5.0)
    scenes.camera(scene, (-11.0, 4.0, 1.7), (6.0, -2.0, 2.5), 75.0)
    return scene


BUILDERS = {"cloister": build_cloister, "hall": build_hall}


def build(name: str) -> bpy.types.Scene:
    return BUILDERS[name]()
