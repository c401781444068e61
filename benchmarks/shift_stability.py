"""The same lights anywhere in the world: each method baked at the origin and 40 km away.

Every object of a suite level (and its camera) is moved by an offset that float32 holds
exactly, so the level far away is the level at the origin, shifted. This script bakes both
with each method and prints the light counts, the largest difference of positions (shifted
back), of power (relative) and of directions, matched light to light by position.

Run: .venv/bin/python benchmarks/shift_stability.py [--levels interior,outdoor]
     [--methods thesis,spots,area] [--resolution 256] [--shift 40000,-40000,0]
"""

from __future__ import annotations

import argparse
import os
import sys

import bpy
import numpy as np
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from level_suite import METHODS, build  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit  # noqa: E402
from indirect_spotlights.bake.blender.pipeline import bake  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402


_DOWN = Vector((0.0, 0.0, -1.0))


def baked(level: str, method: str, resolution: int, shift: np.ndarray):
    """(positions (k, 3) m shifted back, power (k,) W, directions (k, 3)) of the lights."""
    build(level)
    scene = bpy.context.scene
    for ob in scene.objects:
        if ob.parent is None:
            ob.location = (np.array(ob.location) + shift).tolist()
    bpy.context.view_layer.update()
    bake(bpy.context, BakeSettings(resolution=resolution, **METHODS[method]))
    lights = emit.generated_lights(scene)
    # float64 differences of float32 locations: exact for the shifts this script uses.
    position = np.array([tuple(ob.matrix_world.translation) for ob in lights]) - shift
    power = np.array([ob.data.energy for ob in lights])
    direction = np.array([tuple(ob.matrix_world.to_quaternion() @ _DOWN) for ob in lights])
    return position, power, direction


def matched(near: np.ndarray, far: np.ndarray) -> np.ndarray | None:
    """(k,) index of the far light nearest each near light (positions (k, 3) m), or None
    where two near lights take the same one."""
    nearest = np.empty(len(near), dtype=np.int64)
    for start in range(0, len(near), 512):
        offset = near[start:start + 512, None, :] - far[None, :, :]
        nearest[start:start + 512] = np.argmin(np.einsum("ijk,ijk->ij", offset, offset), axis=1)
    return nearest if len(np.unique(nearest)) == len(near) else None


def compare(level: str, method: str, resolution: int, shift: np.ndarray) -> str:
    near = baked(level, method, resolution, np.zeros(3))
    far = baked(level, method, resolution, shift)
    counts = f"{len(near[0])} lights at the origin, {len(far[0])} away"
    pick = matched(near[0], far[0]) if len(near[0]) == len(far[0]) else None
    if pick is None:
        return f"{level:9s} {method:7s} {counts}, not one to one"
    far = tuple(values[pick] for values in far)
    return (f"{level:9s} {method:7s} {counts}; largest differences: position "
            f"{np.abs(far[0] - near[0]).max() * 1e3:.3g} mm, power "
            f"{np.max(np.abs(far[1] - near[1]) / np.maximum(near[1], 1e-30)):.3g} (relative), "
            f"direction {np.abs(far[2] - near[2]).max():.3g}; total power "
            f"{far[1].sum() / near[1].sum() - 1.0:+.2e}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--levels", default="interior,outdoor")
    parser.add_argument("--methods", default="thesis,spots,area")
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--shift", default="40000,-40000,0", help="metres, x,y,z")
    args = parser.parse_args(argv)
    shift = np.array([float(value) for value in args.shift.split(",")])
    if not np.array_equal(shift.astype(np.float32).astype(np.float64), shift):
        raise SystemExit("the shift must be exact in float32")
    indirect_spotlights.register()
    print(f"Blender {bpy.app.version_string}; RSM {args.resolution}; shift {shift} m")
    for level in args.levels.split(","):
        for method in args.methods.split(","):
            print(compare(level, method, args.resolution, shift), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
