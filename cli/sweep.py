"""The bake command's --sun-sweep START END STEPS: one bake per step of the sun (bpy).

STEPS evenly spaced values from START to END, both included. Where the swept sun (or its
lamp data) is animated, the values are frames: each step sets the scene to that frame and
bakes every sun as the frame has them. Otherwise they are degrees: each step turns the sun
about the vertical (its heading, in its own parent's space) by that much from where the file
has it, and bakes. Each step is a re-bake of the step before (as pressing Bake after turning
the sun), and reports its lights' count, their flux and its time; the output file holds the
last step's bake, the sun as that step left it.
"""

from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix, Quaternion

MAX_STEPS = 10_000


def sweep_values(start: float, end: float, steps: float) -> list[float]:
    """The steps' values (angles in degrees or frames); ValueError for a bad sweep."""
    if not (math.isfinite(start) and math.isfinite(end)):
        raise ValueError(f"--sun-sweep START and END must be finite numbers, not {start:g} "
                         f"and {end:g}")
    if not math.isfinite(steps) or steps != int(steps) or not 1 <= steps <= MAX_STEPS:
        raise ValueError(f"--sun-sweep STEPS must be a whole number 1..{MAX_STEPS}, not "
                         f"{steps:g}")
    return np.linspace(start, end, int(steps)).tolist()


def swept_sun(scene: bpy.types.Scene, sun_name: str) -> bpy.types.Object:
    """The sun lamp of the scene that the sweep turns: the one named, or its only one;
    ValueError where there is none or several and none is named."""
    suns = [ob for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    if sun_name:
        suns = [ob for ob in suns if ob.name == sun_name]
    if len(suns) != 1:
        raise ValueError(f"--sun-sweep turns one sun: the scene has no sun lamp named "
                         f"'{sun_name}'" if sun_name else
                         "--sun-sweep turns one sun: the scene has none" if not suns else
                         f"--sun-sweep turns one sun: the scene has {len(suns)}; name one "
                         "with --sun")
    return suns[0]


def is_animated(sun: bpy.types.Object) -> bool:
    """Whether the sun's object or its lamp data has an action (the sweep's values are then
    frames)."""
    return any(block.animation_data is not None and block.animation_data.action is not None
               for block in (sun, sun.data))


def set_step(scene: bpy.types.Scene, sun: bpy.types.Object, base: Matrix, value: float,
             frames: bool) -> None:
    """Put the scene at one step: the frame `value`, or the sun turned by `value` degrees
    about the vertical from its matrix_basis `base`."""
    if frames:
        frame = math.floor(value)
        scene.frame_set(frame, subframe=value - frame)
    else:
        location, rotation, scale = base.decompose()
        turn = Quaternion((0.0, 0.0, 1.0), math.radians(value))
        sun.matrix_basis = Matrix.LocRotScale(location, turn @ rotation, scale)
    bpy.context.view_layer.update()


def step_row(index: int, value: float, frames: bool, report) -> dict:
    """One step's line of the sweep's report."""
    return {"step": index, "frame" if frames else "angle_deg": value, "lights": report.lights,
            "flux_lights_w": report.flux_lights_w, "seconds": report.seconds["total"],
            "estimated_error": report.estimated_error}


def step_text(row: dict, steps: int) -> str:
    """The line the command prints for a step."""
    where = (f"frame {row['frame']:g}" if "frame" in row else f"turned {row['angle_deg']:g}°")
    return (f"step {row['step']}/{steps} ({where}): {row['lights']} lights, flux "
            f"{sum(row['flux_lights_w']):.4g} W, {row['seconds']:.2f} s")


def sweep(scene: bpy.types.Scene, sun: bpy.types.Object, values: list[float], bake_once,
          printed) -> tuple[object, list[dict]]:
    """Bake once per value with the sun (swept_sun) set to it (bake_once() gives a step's
    report); (the last report, the steps' rows). printed(text) gets each step's line."""
    frames = is_animated(sun)
    base = sun.matrix_basis.copy()
    rows, report = [], None
    for index, value in enumerate(values, start=1):
        set_step(scene, sun, base, value, frames)
        report = bake_once()
        rows.append(step_row(index, value, frames, report))
        printed(step_text(rows[-1], len(values)))
    return report, rows
