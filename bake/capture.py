"""Capture a reflective shadow map from a sun lamp by rendering it with Blender (bpy).

The render runs in a temporary copy of the scene that links the same objects, so the user's
scene, its render settings, camera and view layers are never modified; the copy, the
temporary camera and the EXR file are removed whether the render succeeds or fails.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix

from . import exr
from .errors import BakeError
from .rsm import ReflectiveShadowMap, surface_area_from_footprint
from .sun_camera import SunCamera, fit_sun_camera
from .units import sun_texel_flux
from .versions import eevee_engine_id, use_multilayer_exr

ENGINES = ("CYCLES", "EEVEE")

# Object types whose evaluated geometry renders as surfaces.
_SURFACE_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD"}


@dataclass(frozen=True)
class Sun:
    """A sun lamp that renders. direction : (3,) unit, where its light travels."""

    name: str
    rotation: np.ndarray  # (3, 3) world rotation of the lamp
    strength_w_m2: float
    color: np.ndarray  # (3,) linear RGB
    bounce_intensity: float = 1.0  # the artist's per-sun multiplier of its bounce lights

    @property
    def direction(self) -> np.ndarray:
        return -self.rotation[:, 2]


def renderable_objects(view_layer: bpy.types.ViewLayer) -> list[bpy.types.Object]:
    """Objects that render in this view layer: not hidden for render, in a collection that is
    neither excluded nor hidden for render (objects reached by several paths come once)."""
    found: dict[str, bpy.types.Object] = {}

    def walk(layer_collection):
        if layer_collection.exclude or layer_collection.collection.hide_render:
            return
        for ob in layer_collection.collection.objects:
            if not ob.hide_render:
                found.setdefault(ob.name_full, ob)
        for child in layer_collection.children:
            walk(child)

    walk(view_layer.layer_collection)
    return list(found.values())


def _light_strength(light: bpy.types.Light) -> float:
    # Blender 4.5 added an exposure in stops; 4.2 has none.
    return float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))


def find_suns(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
              sun_name: str = "") -> list[Sun]:
    """The suns that render (all, or the one named), with their evaluated orientation
    (constraints, parents and drivers applied). Raises BakeError if there is none."""
    objects = renderable_objects(view_layer)
    suns = [ob for ob in objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    if sun_name:
        named = bpy.data.objects.get(sun_name)
        if named is None or named.type != "LIGHT" or named.data.type != "SUN":
            raise BakeError(f"'{sun_name}' is not a sun lamp")
        if named not in suns:
            raise BakeError(f"sun '{sun_name}' does not render in view layer '{view_layer.name}'")
        suns = [named]
    if not suns:
        raise BakeError("the scene has no sun lamp that renders")
    evaluated = [ob.evaluated_get(depsgraph) for ob in suns]
    return [Sun(name=ob.name, rotation=np.array(ob.matrix_world.to_3x3().normalized()),
                strength_w_m2=_light_strength(ob.data), color=np.array(ob.data.color),
                bounce_intensity=float(ob.original.indirect_sun.bounce_intensity))
            for ob in evaluated]


def lit_geometry_corners(view_layer: bpy.types.ViewLayer,
                         depsgraph: bpy.types.Depsgraph) -> np.ndarray:
    """World-space bounding-box corners (m, 3) of every surface that renders, as evaluated
    (modifiers, geometry nodes) and including instances."""
    renderable = {ob.name_full for ob in renderable_objects(view_layer)}
    corners = []
    for instance in depsgraph.object_instances:
        ob = instance.object
        source = instance.parent if instance.is_instance else ob
        if ob.type not in _SURFACE_TYPES or source is None:
            continue
        if source.original.name_full not in renderable:
            continue
        box = np.array([tuple(corner) for corner in ob.bound_box], dtype=np.float64)
        matrix = np.array(instance.matrix_world, dtype=np.float64)
        corners.append(box @ matrix[:3, :3].T + matrix[:3, 3])
    if not corners:
        return np.empty((0, 3))
    return np.concatenate(corners)


def _configure_render(scene: bpy.types.Scene, view_layer_name: str, camera: SunCamera,
                      engine: str, filepath: str) -> None:
    render = scene.render
    render.engine = "CYCLES" if engine == "CYCLES" else eevee_engine_id(bpy.app.version)
    render.resolution_x, render.resolution_y = camera.width, camera.height
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    render.use_border = False
    render.use_motion_blur = False
    render.use_multiview = False
    render.use_compositing = False
    render.use_sequencer = False
    render.film_transparent = True
    render.filter_size = 0.01  # one sample at each texel's centre
    render.filepath = filepath
    settings = render.image_settings
    use_multilayer_exr(settings)
    settings.color_depth = "32"
    settings.exr_codec = "ZIP"
    if engine == "CYCLES":
        cycles = scene.cycles
        cycles.samples = 1
        cycles.use_adaptive_sampling = False
        cycles.use_denoising = False
        cycles.max_bounces = 0
        cycles.filter_width = 0.01
        cycles.seed = 0
    else:
        scene.eevee.taa_render_samples = 1
    layer = scene.view_layers[view_layer_name]
    layer.use_pass_position = True
    layer.use_pass_normal = True
    layer.use_pass_diffuse_color = True
    layer.use_pass_z = True


@contextlib.contextmanager
def _render_log_silenced():
    """Headless, Blender prints a status line per render step on stdout; a batch bake's
    output should be its own. Redirects file descriptor 1 while the render runs."""
    if not bpy.app.background:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def render_sun_view(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, camera: SunCamera,
                    engine: str, directory: str) -> str:
    """Render the passes seen from `camera` into `directory`; returns the EXR's path.

    Works on a temporary scene copy; the user's scene is only read.
    """
    temp_scene = scene.copy()
    camera_data = bpy.data.cameras.new("IndirectSpotlights RSM camera")
    camera_object = bpy.data.objects.new("IndirectSpotlights RSM camera", camera_data)
    try:
        temp_scene.name = "IndirectSpotlights RSM"
        camera_data.type = "ORTHO"
        camera_data.ortho_scale = camera.ortho_scale_m
        camera_data.sensor_fit = "AUTO"
        camera_data.clip_start = min(1e-3, camera.clip_end_m * 1e-4)
        camera_data.clip_end = camera.clip_end_m
        matrix = np.eye(4)
        matrix[:3, :3] = camera.rotation
        matrix[:3, 3] = camera.location_m
        camera_object.matrix_world = Matrix(matrix.tolist())
        temp_scene.collection.objects.link(camera_object)
        temp_scene.camera = camera_object
        path = os.path.join(directory, "rsm.exr")
        _configure_render(temp_scene, view_layer.name, camera, engine, path)
        with _render_log_silenced():
            result = bpy.ops.render.render(write_still=True, scene=temp_scene.name,
                                           layer=view_layer.name)
        if "FINISHED" not in result or not os.path.exists(path):
            raise BakeError(f"the {engine.title()} render of the sun's view did not finish")
        return path
    finally:
        bpy.data.scenes.remove(temp_scene)
        bpy.data.objects.remove(camera_object)
        bpy.data.cameras.remove(camera_data)


def rsm_from_passes(channels: dict[str, np.ndarray], layer: str, camera: SunCamera, sun: Sun,
                    engine: str) -> ReflectiveShadowMap:
    """Lit texels from the rendered passes.

    Cycles' Position pass is full float and used as is; EEVEE's is half float, so there the
    positions are rebuilt from the full-float Depth pass and the texel centres.
    """
    depth_m = exr.read_pass(channels, layer, "depth", 1)[:, :, 0]
    normals = exr.read_pass(channels, layer, "normal", 3).astype(np.float64)
    albedo = exr.read_pass(channels, layer, "diffuse_color", 3).astype(np.float64)
    if engine == "CYCLES":
        positions = exr.read_pass(channels, layer, "position", 3).astype(np.float64)
    else:
        positions = camera.texel_centres_m(depth_m)
    # Background texels read 1e10 (Cycles) or the clip distance (EEVEE).
    hit = np.isfinite(depth_m) & (depth_m > 0.0) & (depth_m < camera.clip_end_m * (1.0 - 1e-4))
    positions, normals, albedo = positions[hit], normals[hit], albedo[hit]
    # A pass value that is not finite (a broken shader, say) cannot carry light: drop it.
    finite = (np.all(np.isfinite(positions), axis=1) & np.all(np.isfinite(normals), axis=1)
              & np.all(np.isfinite(albedo), axis=1))
    positions, normals, albedo = positions[finite], normals[finite], np.clip(albedo[finite], 0, None)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 1e-6, normals / np.where(length > 1e-6, length, 1.0),
                       -sun.direction)
    # Back faces seen by the sun (flipped normals, single-sided walls) face it after the flip.
    facing_away = normals @ sun.direction > 0.0
    normals[facing_away] *= -1.0
    flux = sun_texel_flux(albedo, sun.strength_w_m2, sun.color, camera.footprint_m2)
    lit = flux.max(axis=1) > 0.0  # black texels reflect nothing and emit no light
    return ReflectiveShadowMap(
        positions_m=positions[lit], normals=normals[lit], flux_w=flux[lit],
        surface_area_m2=surface_area_from_footprint(normals[lit], sun.direction,
                                                    camera.footprint_m2),
        texel_size_m=camera.texel_size_m, sun_direction=sun.direction,
        resolution=max(camera.width, camera.height), sun_name=sun.name)


def capture(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, corners: np.ndarray,
            sun: Sun, resolution: int, engine: str = "CYCLES") -> ReflectiveShadowMap:
    """Render and read the RSM of one sun. Raises BakeError with a user-facing message.

    corners : (m, 3) world points bounding the geometry that renders (lit_geometry_corners).
    """
    if engine not in ENGINES:
        raise BakeError(f"unknown capture engine {engine!r}; expected CYCLES or EEVEE")
    try:
        camera = fit_sun_camera(corners, sun.rotation, resolution)
    except ValueError as error:
        raise BakeError(str(error)) from error
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_")
    try:
        path = render_sun_view(scene, view_layer, camera, engine, directory)
        try:
            channels = exr.read_channels(path)
            return rsm_from_passes(channels, view_layer.name, camera, sun, engine)
        except exr.ExrError as error:
            raise BakeError(str(error)) from error
    finally:
        shutil.rmtree(directory, ignore_errors=True)
