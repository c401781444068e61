"""How well a re-bake finds the kept lights' texels again (bake/ownership.claimed_texels).

Per suite scene and bake kind: bake at RSM 128, tick Keep on every tenth light (a return
light's partner comes along), re-bake the unchanged level and compare the texels the re-bake
left to the kept lights with the kept clusters' own texels of the first bake, by flux:
"found" is the share of the kept clusters' flux left to them, "extra" the flux of other
clusters' texels left to them besides, as a share of the kept clusters' flux. The level is
unchanged, so a perfect claim reads 1.000 / 0.000. The first bake's labels and the re-bake's
claim are observed by wrapping three of the pipeline's functions (nothing else changes).

Then the same kept lights re-baked at a finer RSM (a preview at 128 kept in part, the final
bake at 192 and 256): the flux the re-bake left to the kept lights over their own flux
("claimed / kept"; the same surfaces sampled anew, so near 1 rather than 1), and the kept and
new lights' flux against a fresh bake at that resolution ("total", 1 for no doubling).

Run: .venv/bin/python benchmarks/rebake_claims.py [cornell interior outdoor samurai]
(the .blend files from benchmarks/suite_blends.py, in out/suite/).
"""

from __future__ import annotations

import argparse
import os
import sys

import bpy
import numpy as np

import indirect_spotlights
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.bake.core import ownership, scene_decisions
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KINDS = (("adaptive", "AREA"), ("adaptive", "SPOT"), ("thesis", "SPOT"))


def _observe(seen: dict) -> None:
    """Wrap the functions whose arguments and results the comparison needs."""
    rows, claimed, cull = emit._rows, ownership.claimed_texels, scene_decisions.cull_texels

    def rows_seen(batches):
        seen.setdefault("lights", batches[0].lights)
        return rows(batches)

    def claimed_seen(positions_m, *rest):
        mask = claimed(positions_m, *rest)
        seen["claim"] = (positions_m.copy(), mask)
        return mask

    def cull_seen(*args, **kwargs):
        result = cull(*args, **kwargs)
        seen.setdefault("texels", result[0])
        return result

    emit._rows, ownership.claimed_texels = rows_seen, claimed_seen
    scene_decisions.cull_texels = cull_seen


def measure(path: str, mode: str, model: str, seen: dict) -> tuple[int, int, float, float]:
    """(lights, kept lights, found, extra) for one scene and bake kind."""
    seen.clear()
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    settings = BakeSettings(resolution=128, mode=mode, light_model=model)
    bake(bpy.context, settings)
    lights, texels = seen["lights"], seen["texels"]
    for index, ob in enumerate(sorted(emit.generated_lights(scene), key=lambda ob: ob.name)):
        if index % 10 == 3 and not ob.indirect_spotlight.returns:
            ob.indirect_spotlight.keep = True
    kept = edits.protected_lights(scene)
    records = {record.bake_id: np.array(record.position_m)
               for record in scene.indirect_spotlights.sources}
    kept_rows = {int(np.argmin(np.linalg.norm(lights.positions_m
                                              - records[ob.indirect_spotlight.bake_id], axis=1)))
                 for ob in kept}
    bake(bpy.context, settings)
    positions_m, claim = seen["claim"]
    own = {p.tobytes() for p in texels.positions_m[np.isin(lights.labels, sorted(kept_rows))]}
    clustered = {p.tobytes() for p in texels.positions_m}
    keys = [p.tobytes() for p in positions_m]
    truth = np.array([key in own for key in keys])
    counted = np.array([key in clustered for key in keys])
    flux_w = np.zeros(len(keys))
    order = {p.tobytes(): i for i, p in enumerate(texels.positions_m)}
    for i, key in enumerate(keys):
        if key in order:
            flux_w[i] = texels.flux_w[order[key]].sum()
    found_w, extra_w = flux_w[claim & truth].sum(), flux_w[claim & ~truth & counted].sum()
    return lights.count, len(kept), found_w / flux_w[truth].sum(), extra_w / flux_w[truth].sum()


def finer(path: str, mode: str, model: str, resolution: int) -> tuple[float, float]:
    """(claimed / kept, total) of a re-bake at `resolution` after keeping every tenth light
    of an RSM 128 bake."""
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    bake(bpy.context, BakeSettings(resolution=128, mode=mode, light_model=model))
    for index, ob in enumerate(sorted(emit.generated_lights(scene), key=lambda ob: ob.name)):
        if index % 10 == 3 and not ob.indirect_spotlight.returns:
            ob.indirect_spotlight.keep = True
    kept_w = sum(float(np.sum(ob.indirect_spotlight.flux_w))
                 for ob in edits.protected_lights(scene))
    settings = BakeSettings(resolution=resolution, mode=mode, light_model=model)
    new_w = float(np.sum(bake(bpy.context, settings).flux_texels_w))
    bpy.ops.wm.open_mainfile(filepath=path)
    fresh_w = float(np.sum(bake(bpy.context, settings).flux_texels_w))
    return (fresh_w - new_w) / kept_w, (new_w + kept_w) / fresh_w


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenes", nargs="*", metavar="SCENE",
                        help="suite scenes in out/suite/ (default: the four)")
    scenes = parser.parse_args(argv).scenes or ["cornell", "interior", "outdoor", "samurai"]
    # Parsed before registering, so that --help costs no Blender work.
    indirect_spotlights.register()
    seen: dict = {}
    _observe(seen)
    print("scene      bake            lights  kept  found  extra")
    for name in scenes:
        path = os.path.join(ROOT, "out", "suite", f"{name}.blend")
        for mode, model in KINDS:
            count, kept, found, extra = measure(path, mode, model, seen)
            print(f"{name:10s} {mode:8s} {model:5s}  {count:6d} {kept:5d}  {found:.3f}  {extra:.3f}",
                  flush=True)
    print("\nkept at RSM 128, re-baked finer: claimed / kept, total")
    for name in scenes:
        path = os.path.join(ROOT, "out", "suite", f"{name}.blend")
        for mode, model in (("adaptive", "AREA"), ("thesis", "SPOT")):
            cells = [finer(path, mode, model, resolution) for resolution in (192, 256)]
            print(f"{name:10s} {mode:8s} {model:5s}  " + "  ".join(
                f"RSM {resolution}: {ratio:.3f}, {total:.4f}"
                for resolution, (ratio, total) in zip((192, 256), cells)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
