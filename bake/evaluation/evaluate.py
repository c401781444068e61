"""How close the baked lights come to real bounce light, and what they cost (bpy).

Ground truth: Cycles path traces the sun's first diffuse bounce (max_bounces 1, no glossy,
the DiffInd pass; EvaluateSettings.bounces asks for more, against a bake of as many) from the
scene camera, twice with different seeds: their difference is the
truth's own noise. The bake: the generated lights alone (suns and other lamps hidden,
max_bounces 0, the DiffDir pass), rendered with Cycles and with EEVEE. Both passes hold
irradiance / pi without the seen surface's albedo (Cycles and EEVEE alike; measured), so they
compare directly. The maths is in metrics.py.

Everything happens in a temporary copy of the scene that links the same objects without the
user's generated lights: the bakes, their lights and the renders never touch the user's
scene, its settings or its lights. The only objects changed, for the length of one render and
restored straight after, are lamps whose hide_render is switched so that only the light being
measured renders.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable

import bpy
import numpy as np

from ..blender import capture, edits, emit, exr, render_scene
from . import metrics, png
from ..core import clustering, light_models, setting_table
from ..core.errors import BakeError, BakeInputError
from ..core.settings import BakeReport, BakeSettings
from ..core.steps import staged
from ..blender.pipeline import bake_steps
from ..blender.versions import eevee_engine_id

EEVEE_MAX_LIGHTS = 4096  # EEVEE's own limit of lights in a scene
"""EEVEE shows at most this many lights at once (Blender 4.2 release notes)."""

EvaluateProgress = Callable[[str], None]
"""Called with a short description of the step that starts."""


@dataclass(frozen=True)
class EvaluateSettings:
    """What an evaluation renders.

    image_px : camera image size along its longer side, pixels.
    truth_samples, light_samples : Cycles samples per pixel of the ground truth and of the
        lights-only renders (fixed: no adaptive sampling, no denoising).
    eevee_samples : EEVEE render samples of the lights-only render.
    eevee_max_lights : skip the EEVEE render of bakes with more lights (EEVEE on software GL
        slows down steeply with the number of shadowed lights).
    texel_resolution : RSM resolution of the one-light-per-texel reference bake; None uses
        the bake's own resolution, 0 skips the reference.
    light_noise : render the Cycles lights twice (two seeds) to report their noise as well.
    bounces : diffuse bounces of the ground truth (1: the sun's first bounce only).
    """

    bake: BakeSettings = field(default_factory=BakeSettings)
    image_px: int = setting_table.default("image_px")
    truth_samples: int = setting_table.default("samples")
    light_samples: int = setting_table.default("samples")
    eevee: bool = True
    eevee_samples: int = setting_table.default("eevee_samples")
    eevee_max_lights: int = setting_table.default("eevee_max_lights")
    texel_resolution: int | None = setting_table.default("texel_resolution")
    light_noise: bool = True
    bounces: int = setting_table.default("bounces")

    def validated(self) -> "EvaluateSettings":
        """These settings, or a BakeInputError naming the first out of its range
        (setting_table.EVALUATE; both render sample counts are the table's samples)."""
        self.bake.validated()
        values = asdict(self)
        for samples in ("truth_samples", "light_samples"):
            values["samples"] = values.pop(samples)
            problem = next(setting_table.problems(values, setting_table.EVALUATE), None)
            if problem is not None:
                raise BakeInputError(problem)
        return self

    @property
    def reference_resolution(self) -> int:
        return self.bake.resolution if self.texel_resolution is None else self.texel_resolution

    def as_dict(self) -> dict:
        return asdict(self) | {"bake": self.bake.as_dict()}


@dataclass
class Truth:
    """The ground truth: two Cycles renders (h, w, 3) float32 of the DiffInd pass, the
    surface mask (h, w) and their noise (the second render compared with the first)."""

    image: np.ndarray
    second: np.ndarray
    mask: np.ndarray
    noise: metrics.Comparison
    seconds: list[float]
    suns: list[str]


@dataclass
class LightsRender:
    """One render of the generated lights alone; `image` (h, w, 3) float32 DiffDir pass.
    noise: this render against a second one of another seed (Cycles, if asked for).
    energy_vs_cycles: EEVEE's light over Cycles' light of the same lights, away from the
    image's edge (metrics.inner_energy_ratio); None for Cycles."""

    engine: str
    image: np.ndarray | None
    seconds: float
    error: metrics.Comparison | None = None
    noise: metrics.Comparison | None = None
    skipped: str = ""
    energy_vs_cycles: float | None = None

    def as_dict(self, truth: Truth) -> dict:
        if self.skipped:
            return {"engine": self.engine, "skipped": self.skipped}
        return {"engine": self.engine, "seconds": self.seconds, "error": self.error.as_dict(),
                "within_truth_noise": self.error.within(truth.noise),
                "render_noise": self.noise.as_dict() if self.noise else None,
                "energy_vs_cycles": self.energy_vs_cycles}


@dataclass
class BakeEvaluation:
    """One bake and the renders of its lights."""

    report: BakeReport
    cycles: LightsRender
    eevee: LightsRender | None

    def as_dict(self, truth: Truth) -> dict:
        return {"mode": self.report.settings["mode"], "resolution": self.report.settings["resolution"],
                "lights": self.report.lights, "texels": self.report.texels,
                "bake_seconds": self.report.seconds, "settings": self.report.settings,
                "decisions": self.report.decisions,
                "cycles": self.cycles.as_dict(truth),
                "eevee": self.eevee.as_dict(truth) if self.eevee else None}


# --- the temporary scene ------------------------------------------------------------------------


@contextlib.contextmanager
def evaluation_scene(scene: bpy.types.Scene):
    """A temporary copy of `scene` without the user's generated lights, with a black world.

    Bakes into it put their lights into a collection of its own; all of it (lights, light
    data, collection, world, the scene) is removed on leaving, however that happens.
    """
    temp = scene.copy()
    try:
        temp.name = "IndirectSpotlights evaluate"
        for child in list(temp.collection.children):
            if any(edits.is_generated(ob) for ob in child.all_objects):
                temp.collection.children.unlink(child)
        for ob in list(temp.collection.objects):
            if edits.is_generated(ob):
                temp.collection.objects.unlink(ob)
        if emit.generated_lights(temp):
            raise BakeInputError("some generated lights sit inside your own collections: move "
                                 f"them back to '{emit.COLLECTION_NAME}' or clear them, then "
                                 "evaluate")
        temp.indirect_spotlights.collection = None
        # The copy starts with no bake of its own: the user's records of kept and deleted
        # lights would otherwise keep their surfaces out of the evaluated bake.
        temp.indirect_spotlights.sources.clear()
        with render_scene.black_world(temp, "evaluate"):
            yield temp
    finally:
        remove_baked(temp)
        bpy.data.scenes.remove(temp)


def remove_baked(temp: bpy.types.Scene) -> None:
    """Delete the lights baked into the temporary scene, and their collection."""
    collection = temp.indirect_spotlights.collection
    emit.remove_generated(temp)
    if collection is not None:
        temp.indirect_spotlights.collection = None
        bpy.data.collections.remove(collection)


@contextlib.contextmanager
def only_these_lights_render(scene: bpy.types.Scene, keep: set[str]):
    """Hide every lamp of the scene except those named in `keep` for one render; restores
    every hide_render as it was."""
    lamps = [ob for ob in scene.objects if ob.type == "LIGHT"]
    lamps += [ob for ob in render_scene.instanced_lamps(scene.objects) if ob not in lamps]
    saved = [(ob, ob.hide_render) for ob in lamps]
    try:
        for ob in lamps:
            wanted_hidden = ob.name not in keep
            if ob.hide_render != wanted_hidden:
                ob.hide_render = wanted_hidden
        yield
    finally:
        for ob, hidden in saved:
            if ob.hide_render != hidden:
                ob.hide_render = hidden


# --- rendering ----------------------------------------------------------------------------------


def image_size(render: bpy.types.RenderSettings, image_px: int) -> tuple[int, int]:
    """(width, height) pixels: the scene's output aspect with `image_px` on the longer side."""
    width = render.resolution_x * render.pixel_aspect_x
    height = render.resolution_y * render.pixel_aspect_y
    longer = max(width, height)
    return (max(1, round(image_px * width / longer)), max(1, round(image_px * height / longer)))


def configure(scene: bpy.types.Scene, layer_name: str, size: tuple[int, int], path: str) -> None:
    """Set the scene to render `size` pixels into a plain EXR with the passes compared here."""
    render = scene.render
    capture.plain_exr_output(render, size, path)
    render.use_simplify = False
    render.image_settings.exr_codec = "ZIP"
    layer = scene.view_layers[layer_name]
    layer.samples = 0  # no per-layer sample override
    layer.use_pass_z = True
    layer.use_pass_diffuse_direct = True
    layer.use_pass_diffuse_indirect = True


def configure_cycles(scene: bpy.types.Scene, samples: int, bounces: int, seed: int) -> None:
    """Set Cycles to an unbiased, repeatable render: fixed seed, no denoise, clamp or cut."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.seed = seed
    cycles.use_animated_seed = False
    cycles.sample_offset = 0
    cycles.use_sample_subset = False
    cycles.max_bounces = bounces
    cycles.diffuse_bounces = bounces
    cycles.glossy_bounces = 0
    cycles.transmission_bounces = 0
    cycles.volume_bounces = 0
    cycles.min_light_bounces = 0
    cycles.ao_bounces_render = 0
    cycles.caustics_reflective = cycles.caustics_refractive = False
    # Cycles's defaults would bias the measurement: weak lights' samples are dropped, and
    # clamping or an exposure would change what is measured.
    cycles.light_sampling_threshold = 0.0
    cycles.sample_clamp_direct = cycles.sample_clamp_indirect = 0.0
    cycles.film_exposure = 1.0
    if hasattr(cycles, "use_guiding"):
        cycles.use_guiding = False


def _configure_eevee(scene: bpy.types.Scene, samples: int) -> None:
    scene.render.engine = eevee_engine_id(bpy.app.version)
    eevee = scene.eevee
    eevee.taa_render_samples = samples
    eevee.use_raytracing = False  # direct light only, as the artist's lights give it
    eevee.use_shadows = True


def render(scene: bpy.types.Scene, layer_name: str, directory: str, name: str,
           passes: tuple[str, ...]) -> tuple[dict[str, np.ndarray], float]:
    """Render the scene's camera view; returns the passes (h, w, 3|1) and the seconds taken."""
    path = os.path.join(directory, f"{name}.exr")
    scene.render.filepath = path
    started = time.perf_counter()
    with render_scene.render_log_silenced():
        result = bpy.ops.render.render(write_still=True, scene=scene.name, layer=layer_name)
    seconds = time.perf_counter() - started
    if "FINISHED" not in result or not os.path.exists(path):
        raise BakeError(f"the evaluation render '{name}' did not finish")
    try:
        channels = exr.read_channels(path)
        found = {key: exr.read_pass(channels, layer_name, key, 1 if key == "depth" else 3)
                 for key in passes}
    except exr.ExrError as error:
        raise BakeError(str(error)) from error
    finally:
        os.remove(path)
    return found, seconds


def render_truth(temp: bpy.types.Scene, layer_name: str, suns: list[str],
                 settings: EvaluateSettings, directory: str) -> Truth:
    """The ground truth of the named suns (settings.bounces diffuse bounces), twice (seeds 1
    and 2)."""
    return clustering.drain(_truth_steps(temp, layer_name, suns, settings, directory), None)


def _truth_steps(temp: bpy.types.Scene, layer_name: str, suns: list[str],
                 settings: EvaluateSettings, directory: str):
    """Generator of render_truth: yields the fraction done after the first render."""
    size = image_size(temp.render, settings.image_px)
    images, seconds, mask = [], [], None
    for seed in (1, 2):
        if seed > 1:
            yield 0.5
        # Per render, so that between the two every lamp is as the user left it.
        with only_these_lights_render(temp, set(suns)):
            configure(temp, layer_name, size, "")
            configure_cycles(temp, settings.truth_samples, bounces=settings.bounces, seed=seed)
            passes, took = render(temp, layer_name, directory, f"truth_{seed}",
                                  ("diffuse_indirect", "depth"))
        images.append(passes["diffuse_indirect"])
        seconds.append(took)
        if mask is None:
            mask = metrics.surface_mask(passes["depth"])
    if not mask.any():
        raise BakeInputError("the camera sees no surface")
    try:
        noise = metrics.compare(images[1], images[0], mask)
    except ValueError as error:
        raise BakeInputError("the sun's bounce light does not reach what the camera "
                             "sees") from error
    return Truth(image=images[0], second=images[1], mask=mask, noise=noise, seconds=seconds,
                 suns=suns)


def render_lights(temp: bpy.types.Scene, layer_name: str, engine: str, truth: Truth,
                  settings: EvaluateSettings, directory: str) -> LightsRender:
    """The temporary scene's generated lights alone, with Cycles or EEVEE. EEVEE is skipped
    (and says so) above settings.eevee_max_lights lights or EEVEE's own limit."""
    generated = {ob.name for ob in emit.generated_lights(temp)}
    limit = min(settings.eevee_max_lights, EEVEE_MAX_LIGHTS)
    if engine == "EEVEE" and len(generated) > limit:
        why = (f"EEVEE shows at most {EEVEE_MAX_LIGHTS}" if limit == EEVEE_MAX_LIGHTS
               else f"more than the {limit} asked for")
        return LightsRender(engine, None, 0.0, skipped=f"{len(generated)} lights: {why}")
    size = image_size(temp.render, settings.image_px)
    seeds = (1, 2) if engine == "CYCLES" and settings.light_noise else (1,)
    images, took = [], 0.0
    with only_these_lights_render(temp, generated):
        for seed in seeds:
            configure(temp, layer_name, size, "")
            if engine == "CYCLES":
                configure_cycles(temp, settings.light_samples, bounces=0, seed=seed)
            else:
                _configure_eevee(temp, settings.eevee_samples)
            passes, seconds = render(temp, layer_name, directory, f"lights_{engine}_{seed}",
                                     ("diffuse_direct",))
            images.append(passes["diffuse_direct"])
            took = took or seconds  # the time of one render
    if images[0].shape != truth.image.shape:
        raise BakeError("the lights render and the ground truth differ in size")
    noise = metrics.compare(images[1], images[0], truth.mask) if len(images) > 1 else None
    return LightsRender(engine, images[0], took, error=metrics.compare(images[0], truth.image,
                                                                      truth.mask), noise=noise)


def bake_and_render(temp: bpy.types.Scene, layer_name: str, bake_settings: BakeSettings,
                    truth: Truth, settings: EvaluateSettings, directory: str,
                    eevee: bool) -> BakeEvaluation:
    """Bake into the temporary scene, render the lights, then delete them again."""
    return clustering.drain(_bake_and_render_steps(temp, layer_name, bake_settings, truth,
                                                   settings, directory, eevee), None)


def _bake_and_render_steps(temp: bpy.types.Scene, layer_name: str,
                           bake_settings: BakeSettings, truth: Truth,
                           settings: EvaluateSettings, directory: str, eevee: bool):
    """Generator of bake_and_render: yields the fraction done between the bake's steps (the
    bake takes the first half) and between the renders."""
    layer = temp.view_layers[layer_name]
    steps = bake_steps(bpy.context, bake_settings)
    try:
        while True:
            # The bake reads the context's scene and view layer: the temporary ones, at each
            # of its steps, and nothing of the caller's context between them.
            with bpy.context.temp_override(scene=temp, view_layer=layer):
                try:
                    _, fraction = next(steps)
                except StopIteration as finished:
                    report = finished.value
                    break
            yield 0.5 * fraction
        yield 0.5
        cycles = render_lights(temp, layer_name, "CYCLES", truth, settings, directory)
        if eevee:
            yield 0.85
        eevee_render = (render_lights(temp, layer_name, "EEVEE", truth, settings, directory)
                        if eevee else None)
        if eevee_render is not None and eevee_render.image is not None:
            eevee_render.energy_vs_cycles = metrics.inner_energy_ratio(
                eevee_render.image, cycles.image, truth.mask)
    finally:
        steps.close()
        remove_baked(temp)
    return BakeEvaluation(report=report, cycles=cycles, eevee=eevee_render)


# --- the whole evaluation -----------------------------------------------------------------------


@dataclass
class Evaluation:
    """Everything one evaluation measured. seconds: wall time of each step."""

    settings: EvaluateSettings
    camera: str
    image_size: tuple[int, int]
    truth: Truth
    baked: BakeEvaluation
    per_texel: BakeEvaluation | None
    seconds: dict[str, float]
    images: dict[str, str]
    warnings: list[str]

    @property
    def error(self) -> float:
        """Headline error: block relative L1 of the baked lights (Cycles) against the truth."""
        return self.baked.cycles.error.block_relative_l1

    def as_dict(self) -> dict:
        truth = self.truth
        return {
            "settings": self.settings.as_dict(),
            "camera": self.camera,
            "image_size_px": list(self.image_size),
            "surface_pixels": int(truth.mask.sum()),
            "suns": truth.suns,
            "truth": {"seconds": truth.seconds, "noise": truth.noise.as_dict(),
                      "mean_diffuse_indirect": float(truth.image[truth.mask].mean())},
            "baked": self.baked.as_dict(truth),
            "per_texel": self.per_texel.as_dict(truth) if self.per_texel else None,
            "seconds": self.seconds,
            "images": self.images,
            "warnings": self.warnings,
            "blender_version": bpy.app.version_string,
        }


def _emissive_materials(view_layer: bpy.types.ViewLayer) -> list[str]:
    """Materials of rendering objects with a non-black emission: their light is not the sun's
    and would count in the renders."""
    found = set()
    for ob in render_scene.renderable_objects(view_layer):
        for slot in getattr(ob, "material_slots", ()):
            material = slot.material
            if material is None or not material.node_tree:
                continue
            for node in material.node_tree.nodes:
                strength = node.inputs.get("Emission Strength") or node.inputs.get("Strength")
                color = node.inputs.get("Emission Color") or node.inputs.get("Color")
                if node.type not in {"BSDF_PRINCIPLED", "EMISSION"} or strength is None:
                    continue
                if (not strength.is_linked and strength.default_value > 0.0 and color is not None
                        and (color.is_linked or max(color.default_value[:3]) > 0.0)):
                    found.add(material.name)
    return sorted(found)


def evaluate(context: bpy.types.Context, settings: EvaluateSettings,
             images_dir: str | None = None,
             progress: EvaluateProgress | None = None) -> Evaluation:
    """Ground truth, the chosen bake and the one-light-per-texel reference, compared from the
    scene camera. Writes the pictures into images_dir if given. Raises BakeError."""
    steps = evaluate_steps(context, settings, images_dir)
    announced = None
    try:
        while True:
            try:
                text, _ = next(steps)
            except StopIteration as finished:
                return finished.value
            if progress is not None and text != announced:
                progress(text)
            announced = text
    finally:
        steps.close()


def evaluate_steps(context: bpy.types.Context, settings: EvaluateSettings,
                   images_dir: str | None = None):
    """Generator of evaluate: yields (the step under way, the fraction of the whole done)
    between renders and bake steps, and returns the Evaluation. Closing it early cancels:
    the temporary scene, its lights and its files go as they do at the end, and nothing was
    stored. Raises BakeError."""
    started = time.perf_counter()
    settings = settings.validated()
    scene, view_layer = context.scene, context.view_layer
    if scene.camera is None:
        raise BakeInputError("the scene has no camera: evaluate renders from the scene camera")
    if images_dir is not None and not os.path.isdir(images_dir):
        raise BakeInputError(f"no such folder for the pictures: {images_dir}")
    suns = [sun.name for sun in capture.find_suns(view_layer, context.evaluated_depsgraph_get(),
                                                  settings.bake.sun_name)]
    warnings = [f"material '{name}' emits light: its light counts in the renders"
                for name in _emissive_materials(view_layer)]
    reference = settings.reference_resolution
    # The reference is always one plain spot per texel.
    baked_is_reference = (settings.bake.mode == "texel"
                          and reference == settings.bake.resolution
                          and settings.bake.light_model == light_models.SPOT)
    # Shares of the progress bar: the truth's two renders, the bake and its renders, and
    # the reference's (a guess; the time each takes depends on the level).
    ends = (0.3, 0.65) if reference > 0 and not baked_is_reference else (0.3, 1.0)

    seconds: dict[str, float] = {}
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_evaluate_")
    try:
        with evaluation_scene(scene) as temp:
            tick = time.perf_counter()
            truth = yield from staged(
                "ground truth (Cycles, 2 seeds)",
                _truth_steps(temp, view_layer.name, suns, settings, directory), 0.0, ends[0],
                announce=True)
            seconds["truth"] = time.perf_counter() - tick
            tick = time.perf_counter()
            baked = yield from staged(
                f"bake ({settings.bake.mode}, {settings.bake.resolution}) and render",
                _bake_and_render_steps(temp, view_layer.name, settings.bake, truth, settings,
                                       directory, eevee=settings.eevee),
                ends[0], ends[1] - ends[0], announce=True)
            seconds["baked"] = time.perf_counter() - tick
            per_texel = None
            if baked_is_reference:
                per_texel = baked
            elif reference > 0:
                tick = time.perf_counter()
                per_texel = yield from staged(
                    f"bake (one light per texel, {reference}) and render",
                    _bake_and_render_steps(
                        temp, view_layer.name, replace(settings.bake, mode="texel",
                                                       resolution=reference,
                                                       light_model=light_models.SPOT,
                                                       light_budget=0),
                        truth, settings, directory, eevee=False),
                    ends[1], 1.0 - ends[1], announce=True)
                seconds["per_texel"] = time.perf_counter() - tick
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    images = write_pictures(images_dir, truth, baked, per_texel) if images_dir else {}
    seconds["total"] = time.perf_counter() - started
    return Evaluation(settings=settings, camera=scene.camera.name,
                      image_size=truth.image.shape[1::-1], truth=truth, baked=baked,
                      per_texel=per_texel, seconds=seconds, images=images, warnings=warnings)


def write_pictures(directory: str, truth: Truth, baked: BakeEvaluation,
                   per_texel: BakeEvaluation | None) -> dict[str, str]:
    """PNG pictures of an evaluation; returns their paths by name.

    side_by_side: ground truth | one light per texel | baked (Cycles). eevee: ground truth |
    baked (Cycles) | baked (EEVEE). difference_*: |a - b| with 0-0.5 of the display scale
    remapped to black-white. All share one exposure (metrics.display_scale of the truth).
    """
    scale = metrics.display_scale(truth.image, truth.mask)
    shown = lambda image: metrics.to_display(image * truth.mask[:, :, None], scale)  # noqa: E731
    black = np.zeros(truth.image.shape, dtype=np.uint8)
    texel_image = per_texel.cycles.image if per_texel else None
    pictures = {
        "side_by_side": metrics.side_by_side([
            shown(truth.image), shown(texel_image) if texel_image is not None else black,
            shown(baked.cycles.image)]),
        "difference_baked": metrics.difference_image(baked.cycles.image, truth.image, scale),
        "difference_truth_noise": metrics.difference_image(truth.second, truth.image, scale),
    }
    if texel_image is not None:
        pictures["difference_per_texel"] = metrics.difference_image(texel_image, truth.image,
                                                                    scale)
        pictures["difference_baked_vs_per_texel"] = metrics.difference_image(
            baked.cycles.image, texel_image, scale)
    if baked.eevee is not None and baked.eevee.image is not None:
        pictures["eevee"] = metrics.side_by_side([shown(truth.image), shown(baked.cycles.image),
                                                  shown(baked.eevee.image)])
        pictures["difference_eevee"] = metrics.difference_image(baked.eevee.image, truth.image,
                                                                scale)
    paths = {}
    for name, pixels in pictures.items():
        path = os.path.join(directory, f"{name}.png")
        try:
            png.write_png(path, pixels)
        except OSError as error:
            raise BakeError(f"cannot write {path}: {error.strerror}") from error
        paths[name] = path
    return paths
