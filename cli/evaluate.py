"""The `evaluate` command: measure the bake against the ground truth; saves no .blend."""

from __future__ import annotations

import dataclasses
import json
import os
import sys

from . import bake_settings, chosen_scene
from .errors import EXIT_BAKE_FAILED, EXIT_OK, EXIT_USAGE, CommandError, exit_code
from .files import not_the_input, open_blend, temporary_beside, writable_file


def _writable_folder(path: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
        raise CommandError(f"cannot write to {folder}", EXIT_USAGE)


def _settings(args, scene):
    """What to evaluate: the bake of the scene's settings changed by the options given (as
    `bake` makes it), its max bounces those of the ground truth (--bounces)."""
    from ..bake.core.errors import BakeError
    from ..bake.evaluation.evaluate import EvaluateSettings

    bake = dataclasses.replace(bake_settings(args, scene), max_bounces=args.bounces)
    try:
        return EvaluateSettings(
            bake=bake.validated(), bounces=args.bounces,
            image_px=args.image_px, truth_samples=args.samples, light_samples=args.samples,
            eevee=not args.no_eevee, eevee_samples=args.eevee_samples,
            eevee_max_lights=args.eevee_max_lights,
            texel_resolution=args.texel_resolution,
            light_noise=not args.no_light_noise).validated()
    except (ValueError, BakeError) as error:
        raise CommandError(str(error), EXIT_USAGE) from error


def _summary(evaluation) -> str:
    baked, truth = evaluation.baked, evaluation.truth
    error = baked.cycles.error
    text = (f"Evaluated {baked.report.lights} lights: error {error.block_relative_l1:.1%} "
            f"(4x4 blocks; ground-truth noise {truth.noise.block_relative_l1:.1%}), "
            f"energy ratio {error.energy_ratio:.3f}, hot spots {error.hot_blocks:.1%} and dark "
            f"patches {error.dark_blocks:.1%} of the lit blocks")
    if evaluation.per_texel is not None:
        text += (f"; one light per texel: error "
                 f"{evaluation.per_texel.cycles.error.block_relative_l1:.1%}")
    if baked.eevee is not None and baked.eevee.error is not None:
        text += (f"; EEVEE error {baked.eevee.error.block_relative_l1:.1%}, "
                 f"{baked.eevee.energy_vs_cycles:.3f} of Cycles' light")
    return text


def _write_figures(path: str, figures: dict) -> None:
    """The figures as JSON: to a temporary file beside path, renamed over it when whole."""
    temporary = temporary_beside(path)
    try:
        with open(temporary, "w", encoding="utf-8") as stream:
            json.dump(figures, stream, indent=2)
        os.replace(temporary, path)
    except OSError as error:
        raise CommandError(f"cannot write {path}: {error.strerror or error}",
                            EXIT_BAKE_FAILED) from error
    finally:
        if os.path.lexists(temporary):
            os.remove(temporary)


def evaluate_command(args, open_file: bool) -> int:
    import bpy

    from ..bake.core.errors import BakeError
    from ..bake.evaluation.evaluate import evaluate

    if args.input:
        open_blend(args.input)
    elif open_file:
        raise CommandError("give the .blend file to evaluate", EXIT_USAGE)
    if not args.json and not args.images:
        raise CommandError("give --json FILE and/or --images DIR", EXIT_USAGE)
    if args.json:
        not_the_input(args.json, bpy.data.filepath, "--json", "name another file for the "
                       "figures")
        writable_file(args.json, "--json")
    scene = chosen_scene(args)
    settings = _settings(args, scene)
    images = os.path.abspath(args.images) if args.images else None
    if images:
        if os.path.exists(images) and not os.path.isdir(images):
            raise CommandError(f"--images {images} is a file, not a folder", EXIT_USAGE)
        _writable_folder(images)
        os.makedirs(images, exist_ok=True)

    view_layer = bpy.context.view_layer if scene == bpy.context.scene else scene.view_layers[0]
    try:
        with bpy.context.temp_override(scene=scene, view_layer=view_layer):
            evaluation = evaluate(bpy.context, settings, images,
                                  lambda text: print(f"indirect_spotlights: {text}",
                                                     file=sys.stderr))
    except BakeError as error:
        raise CommandError(str(error), exit_code(error)) from error
    for warning in evaluation.warnings:
        print(f"indirect_spotlights: warning: {warning}", file=sys.stderr)
    if args.json:
        _write_figures(args.json, evaluation.as_dict())
    for line in evaluation.baked.report.decision_lines():
        print(f"indirect_spotlights: decided {line}", file=sys.stderr)
    print(_summary(evaluation), file=sys.stderr)
    return EXIT_OK
