"""Capture a reflective shadow map from a sun lamp by rendering it with Blender (bpy).

The render runs in a temporary copy of the scene, so the user's scene, its render settings,
camera and view layers are never modified. The copy renders the objects that render in the
user's view layer through one collection instance moved by an exact offset to near the world
origin: Blender and its renderers hold positions in float32 (2 mm steps at 20 km), so a level
far from the origin is rendered where float32 is fine and shifted back in float64. The copy,
its helpers and the EXR file are removed whether the render succeeds or fails.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, replace

import bpy
import numpy as np
from mathutils import Matrix

from ..core import framing
from ..core.errors import BakeError, BakeInputError
from ..core.rsm import ReflectiveShadowMap, surface_area_from_footprint
from ..core.settings import ENGINES
from ..core.sun_camera import SunCamera, fit_sun_camera, render_origin
from ..core.units import sun_texel_flux
from . import exr
from .render_scene import (MAX_INSTANCE_DEPTH, HeldRenderScene, renderable_objects,
                           render_still, temporary_render_scene)
from .versions import eevee_engine_id, use_multilayer_exr

# Object types whose evaluated geometry renders as surfaces.
SURFACE_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD"}


@dataclass(frozen=True)
class Sun:
    """A sun lamp that renders. direction : (3,) unit, where its light travels.

    key : (name, library path or None), the lamp's key in bpy.data.objects (a linked lamp can
    share its name with a local one). A sun that a collection instance brings in is the
    collection's member there, at the instance's transform; two instances of one collection
    are two suns with one key and one name (the generated lights and the records re-bakes
    read know only the lamp object, emit.py), told apart by their label.
    label : how messages name it (called), where not by name: "Sun (instance 'Kit')".
    """

    name: str
    rotation: np.ndarray  # (3, 3) proper rotation whose -Z is the light's direction
    strength_w_m2: float
    color: np.ndarray  # (3,) linear RGB
    bounce_intensity: float = 1.0  # the artist's per-sun multiplier of its bounce lights
    key: tuple = ("", None)
    label: str = ""

    @property
    def called(self) -> str:
        return self.label or self.name

    @property
    def direction(self) -> np.ndarray:
        return -self.rotation[:, 2]

    @property
    def is_dark(self) -> bool:
        """Whether the lamp emits nothing (zero strength or a black colour)."""
        return self.strength_w_m2 * float(np.max(self.color)) <= 0.0

    def check(self) -> None:
        """Raise BakeError for a sun the bake cannot use: light travelling upward (below the
        horizon) or negative strength."""
        strength = self.strength_w_m2
        if not np.isfinite(strength) or not np.all(np.isfinite(self.color)):
            raise BakeInputError(f"sun '{self.called}' has a strength or colour that is not "
                                 f"finite ({strength:g} W/m²): give it a finite strength")
        if strength < 0.0:
            raise BakeInputError(f"sun '{self.called}' has a negative strength "
                                 f"({strength:g} W/m²)")
        if self.direction[2] > 1e-6:
            elevation = np.degrees(np.arcsin(np.clip(-self.direction[2], -1.0, 1.0)))
            raise BakeInputError(f"sun '{self.called}' is below the horizon (elevation "
                            f"{elevation:.1f}°): its light travels upward; rotate it to point "
                            "down or hide it for render")


def _light_strength(light: bpy.types.Light) -> float:
    # Blender 4.5 added an exposure in stops; 4.2 has none.
    return float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))


def find_suns(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
              sun_name: str = "") -> list[Sun]:
    """The suns that render (all, or those named), as the render finds them: the view
    layer's own and those that collection instances bring in (the instance's transform),
    with their evaluated orientation (constraints, parents and drivers applied). A name picks
    a lamp object, every instance of it, or one instanced sun by its label. Raises BakeError
    if there is none."""
    lamps = [ob.evaluated_get(depsgraph) for ob in renderable_objects(view_layer)
             if _is_sun_lamp(ob)]
    found = [_sun(lamp, lamp.matrix_world) for lamp in lamps]
    found += _instanced_suns(view_layer, depsgraph)
    if sun_name:
        named = [sun for sun in found if sun_name in (sun.name, sun.label)]
        if not named:
            if not any(_is_sun_lamp(ob) for ob in bpy.data.objects if ob.name == sun_name):
                raise BakeInputError(f"'{sun_name}' is not a sun lamp")
            raise BakeInputError(f"sun '{sun_name}' does not render in view layer "
                                 f"'{view_layer.name}'")
        found = named
    if not found:
        raise BakeInputError("the scene has no sun lamp that renders")
    return found


def _is_sun_lamp(ob: bpy.types.Object) -> bool:
    return ob.type == "LIGHT" and ob.data.type == "SUN"


def _sun(evaluated: bpy.types.Object, matrix_world, instancer: str = "") -> Sun:
    """The Sun of an evaluated sun lamp at `matrix_world` (4, 4), instanced by `instancer`
    (the name of the object whose collection instance brings it in) or by nothing."""
    ob = evaluated.original
    return Sun(name=ob.name, rotation=_sun_rotation(ob.name, matrix_world),
               strength_w_m2=_light_strength(evaluated.data),
               color=np.array(evaluated.data.color, dtype=np.float64),
               key=(ob.name, ob.library.filepath if ob.library else None),
               bounce_intensity=float(ob.indirect_sun.bounce_intensity),
               label=f"{ob.name} (instance '{instancer}')" if instancer else "")


def _instanced_suns(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph
                    ) -> list[Sun]:
    """The suns that instances bring in (collection instances, nested too, and any other
    instancing the depsgraph evaluates) whose instancer renders in the view layer, each at
    its instance's transform. The depsgraph leaves out what the viewport hides, though it
    renders (rendered_instances): the collections such instancers instance are walked by
    hand (_hidden_instanced_suns)."""
    renderable = {ob.name_full: ob for ob in renderable_objects(view_layer)}
    found, seen = [], set()
    for instance in depsgraph.object_instances:
        if not instance.is_instance or instance.parent is None:
            seen.add(instance.object.original.name_full)
            continue
        instancer = instance.parent.original
        seen.add(instancer.name_full)
        ob = instance.object
        if (instancer.name_full in renderable and _is_sun_lamp(ob)
                and not ob.original.hide_render):
            found.append(_sun(ob, instance.matrix_world, instancer.name))
    for name, ob in renderable.items():
        if name not in seen and ob.instance_type == "COLLECTION":
            evaluated = ob.evaluated_get(depsgraph)
            found += _hidden_instanced_suns(evaluated, depsgraph,
                                            np.array(evaluated.matrix_world), ob.name)
    return found


def _hidden_instanced_suns(ob: bpy.types.Object, depsgraph: bpy.types.Depsgraph,
                           matrix: np.ndarray, instancer: str, depth: int = 0) -> list[Sun]:
    """The suns of the collection that `ob` (evaluated, at `matrix` (4, 4)) instances, and of
    the collections it holds instances of, as _hidden_instances walks them."""
    collection = ob.instance_collection if ob.instance_type == "COLLECTION" else None
    if collection is None or depth >= MAX_INSTANCE_DEPTH:
        return []
    offset = np.eye(4)
    offset[:3, 3] = -np.array(collection.instance_offset, dtype=np.float64)
    found = []
    for child in collection.all_objects:
        if child.hide_render:
            continue
        evaluated = child.evaluated_get(depsgraph)
        at = matrix @ offset @ np.array(evaluated.matrix_world, dtype=np.float64)
        if _is_sun_lamp(child):
            found.append(_sun(evaluated, at, instancer))
        else:
            found += _hidden_instanced_suns(evaluated, depsgraph, at, instancer, depth + 1)
    return found


def _sun_rotation(name: str, matrix_world) -> np.ndarray:
    """A proper rotation (3, 3) whose -Z is the direction Blender gives the sun's light (its
    normalised local -Z, scale and mirroring included) and whose X follows the lamp's.
    matrix_world : (4, 4), a Matrix or an array."""
    matrix = np.array(matrix_world, dtype=np.float64)[:3, :3]
    z_length = np.linalg.norm(matrix[:, 2])
    if not np.all(np.isfinite(matrix)) or z_length < 1e-9:
        raise BakeInputError(f"sun '{name}' has no direction: its object is scaled to zero")
    z = matrix[:, 2] / z_length
    x = matrix[:, 0] - (matrix[:, 0] @ z) * z
    if np.linalg.norm(x) < 1e-9:  # X collapsed by scaling: any axis across the light will do
        x = np.cross(matrix[:, 1], z)
        if np.linalg.norm(x) < 1e-9:
            x = np.cross([1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def rendered_instances(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph):
    """(object, matrix_world (4, 4), hidden) of every surface object and instance that renders
    in the view layer (an instance renders if what instances it does), as the depsgraph
    evaluates it; valid until the next step of the iteration.

    The depsgraph's instances leave out what the viewport hides (the eye or the monitor
    icon) though it renders: those come after, hidden True, as evaluated_get gives them (one
    hidden with the eye is evaluated; one disabled in viewports comes without its modifiers,
    which nothing evaluates), with the collections they instance (_hidden_instances). The
    depsgraph gives a curve, text, surface or metaball twice: as itself and as a mesh
    instance of it."""
    renderable = {ob.name_full: ob for ob in renderable_objects(view_layer)}
    seen = set()
    for instance in depsgraph.object_instances:
        ob = instance.object
        source = instance.parent if instance.is_instance else ob
        if source is None:
            continue
        seen.add(source.original.name_full)
        if ob.type not in SURFACE_TYPES or source.original.name_full not in renderable:
            continue
        yield ob, np.array(instance.matrix_world, dtype=np.float64), False
    for name, ob in renderable.items():
        if name not in seen:
            evaluated = ob.evaluated_get(depsgraph)
            yield from _hidden_instances(evaluated, depsgraph,
                                         np.array(evaluated.matrix_world, dtype=np.float64))


def _hidden_instances(ob: bpy.types.Object, depsgraph: bpy.types.Depsgraph,
                      matrix: np.ndarray, depth: int = 0):
    """rendered_instances' (object, matrix_world, True) of an object the viewport hides, at
    `matrix` (4, 4), and of what it instances as a collection (the instanced objects that do
    not render themselves are left out, as the renders leave them out), recursively."""
    if ob.type in SURFACE_TYPES:
        yield ob, matrix, True
    collection = ob.instance_collection if ob.instance_type == "COLLECTION" else None
    if collection is None or depth >= MAX_INSTANCE_DEPTH:
        return
    offset = np.eye(4)
    offset[:3, 3] = -np.array(collection.instance_offset, dtype=np.float64)
    for child in collection.all_objects:
        if child.hide_render:
            continue
        evaluated = child.evaluated_get(depsgraph)
        yield from _hidden_instances(
            evaluated, depsgraph,
            matrix @ offset @ np.array(evaluated.matrix_world, dtype=np.float64), depth + 1)


def rendered_bounds(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph
                    ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(corners (o, 8, 3) m world space, surface area (o,) m², names) of every surface
    object and instance that renders (rendered_instances), as evaluated. A mesh's area is
    its faces', scaled by its matrix; other types count their bounding box's surface."""
    corners, areas, names, mesh_area = [], [], [], {}
    for ob, matrix, _ in rendered_instances(view_layer, depsgraph):
        box = np.array([tuple(corner) for corner in ob.bound_box], dtype=np.float64)
        corners.append(box @ matrix[:3, :3].T + matrix[:3, 3])
        with np.errstate(invalid="ignore", over="ignore"):
            scale = abs(float(np.linalg.det(matrix[:3, :3]))) ** (2.0 / 3.0)
            if ob.type == "MESH":
                key = ob.data.as_pointer()
                if key not in mesh_area:
                    faces = np.empty(len(ob.data.polygons))
                    ob.data.polygons.foreach_get("area", faces)
                    mesh_area[key] = float(faces.sum())
                areas.append(mesh_area[key] * scale)
            else:
                extent = np.ptp(box, axis=0)
                areas.append(2.0 * float(extent[0] * extent[1] + extent[1] * extent[2]
                                         + extent[0] * extent[2]) * scale)
        names.append(ob.original.name if ob.original is not None else ob.name)
    if not corners:
        return np.empty((0, 8, 3)), np.empty(0), []
    return np.stack(corners), np.array(areas), names


def level_framing(view_layer: bpy.types.ViewLayer, depsgraph: bpy.types.Depsgraph,
                  volume_name: str = "") -> framing.Framing | None:
    """What the sun's view frames (framing.frame_level): the bake volume named, or the bulk
    of the level; None where nothing renders. A BakeInputError for a volume that is missing
    or has no size."""
    corners, areas, names = rendered_bounds(view_layer, depsgraph)
    if len(corners) == 0:
        return None
    volume = _volume(view_layer, depsgraph, volume_name) if volume_name else None
    try:
        return framing.frame_level(corners, areas, names, volume)
    except ValueError as error:
        raise BakeInputError(f"nothing for the sun to light: {error}") from error


def _volume(view_layer, depsgraph, name: str) -> framing.Volume:
    ob = bpy.data.objects.get(name)
    if ob is None:
        raise BakeInputError(f"no object named '{name}' for the bake volume")
    if ob.type not in {"EMPTY", "MESH"}:
        kind = {"LIGHT": "a lamp", "CAMERA": "a camera"}.get(ob.type, f"a {ob.type.lower()}")
        raise BakeInputError(f"the bake volume '{name}' is {kind}: name an empty or a box "
                             "mesh hidden for render")
    if ob in renderable_objects(view_layer) and ob.type != "EMPTY":
        raise BakeInputError(f"the bake volume '{name}' renders, so it would shadow the "
                             "level: hide it for render, or use an empty")
    evaluated = ob.evaluated_get(depsgraph)
    box = np.array([tuple(corner) for corner in evaluated.bound_box], dtype=np.float64)
    if ob.type == "EMPTY":  # an empty's bounds: its display size, a cube of +-size
        size = float(ob.empty_display_size)
        box = np.array([[-size] * 3, [size] * 3])
    volume = framing.Volume(name, np.array(evaluated.matrix_world, dtype=np.float64),
                            box.min(axis=0), box.max(axis=0))
    extent = np.ptp(volume.corners_m, axis=0)
    if not (np.all(np.isfinite(extent)) and np.all(extent > 0)):
        raise BakeInputError(f"the bake volume '{name}' has no size: scale it to the part "
                             "of the level to bake")
    return volume


def lit_geometry_corners(view_layer: bpy.types.ViewLayer,
                         depsgraph: bpy.types.Depsgraph) -> np.ndarray:
    """World-space bounding-box corners (m, 3) of every surface that renders, as evaluated
    (modifiers, geometry nodes), including instances and what the viewport hides
    (rendered_instances)."""
    corners = []
    for ob, matrix, _ in rendered_instances(view_layer, depsgraph):
        box = np.array([tuple(corner) for corner in ob.bound_box], dtype=np.float64)
        corners.append(box @ matrix[:3, :3].T + matrix[:3, 3])
    if not corners:
        return np.empty((0, 3))
    return np.concatenate(corners)


def _set(struct, **values) -> None:
    """Set the struct's properties to these values, each only where it differs (a float
    past Blender's single-precision rounding): a held render scene then keeps the settings
    it rendered with untouched, and Cycles' persistent data with them."""
    for name, value in values.items():
        now = getattr(struct, name)
        same = (abs(now - value) <= 1e-6 * max(1.0, abs(value)) if isinstance(value, float)
                else now == value)
        if not same:
            setattr(struct, name, value)


def plain_exr_output(render: bpy.types.RenderSettings, size: tuple[int, int],
                     filepath: str) -> None:
    """Render settings of a temporary scene for a raw 32-bit multilayer EXR of every pass at
    exactly `size` pixels: no border, motion blur, stereo, compositor or sequencer."""
    _set(render, resolution_x=size[0], resolution_y=size[1], resolution_percentage=100,
         pixel_aspect_x=1.0, pixel_aspect_y=1.0, use_border=False, use_motion_blur=False,
         use_multiview=False, use_compositing=False, use_sequencer=False,
         film_transparent=True, filepath=filepath)
    if render.image_settings.file_format != "OPEN_EXR_MULTILAYER":
        use_multilayer_exr(render.image_settings)
    _set(render.image_settings, color_depth="32")


def _configure_render(scene: bpy.types.Scene, view_layer_name: str, camera: SunCamera,
                      engine: str, filepath: str) -> None:
    render = scene.render
    _set(render, engine="CYCLES" if engine == "CYCLES" else eevee_engine_id(bpy.app.version))
    plain_exr_output(render, (camera.width, camera.height), filepath)
    # One sample at each texel's centre. The file lives for one read: writing it uncompressed
    # is quicker (the 12 m level's view at 64 texels: 14.6 ms a render and read against
    # 20.2 ms with ZIP), up to a size where the temporary file would grow large (1024²
    # texels: 59 MB).
    _set(render, filter_size=0.01)
    _set(render.image_settings,
         exr_codec="NONE" if camera.width * camera.height <= 1024 * 1024 else "ZIP")
    if engine == "CYCLES":
        _set(scene.cycles, samples=1, use_adaptive_sampling=False, use_denoising=False,
             max_bounces=0, filter_width=0.01, seed=0)
    else:
        _set(scene.eevee, taa_render_samples=1)
    _set(scene.view_layers[view_layer_name], use_pass_position=True, use_pass_normal=True,
         use_pass_diffuse_color=True, use_pass_z=True)


def render_sun_view(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, camera: SunCamera,
                    engine: str, directory: str, origin_m: np.ndarray | None = None,
                    held: HeldRenderScene | None = None) -> str:
    """Render the passes seen from `camera` into `directory`; returns the EXR's path.

    camera : in world space. origin_m : (3,) the world point rendered at Blender's origin; it
    must be exact in float32 (render_origin gives one). The passes then hold positions and
    depths relative to it. Works on a temporary scene copy, made for this render or, given
    `held`, the one it holds (render_scene.py); the user's scene is only read.
    """
    origin_m = np.zeros(3) if origin_m is None else np.asarray(origin_m, dtype=np.float64)
    opened = (temporary_render_scene(scene, view_layer, origin_m, "RSM") if held is None
              else held.scene_for(scene, view_layer, origin_m))
    with opened as temp_scene:
        camera_object = _camera_of(temp_scene)
        camera_data = camera_object.data
        camera_data.type = "ORTHO"
        camera_data.ortho_scale = camera.ortho_scale_m
        camera_data.sensor_fit = "AUTO"
        camera_data.clip_start = min(1e-3, camera.clip_end_m * 1e-4)
        camera_data.clip_end = camera.clip_end_m
        matrix = np.eye(4)
        matrix[:3, :3] = camera.rotation
        matrix[:3, 3] = camera.location_m - origin_m
        camera_object.matrix_world = Matrix(matrix.tolist())
        path = os.path.join(directory, "rsm.exr")
        _configure_render(temp_scene, view_layer.name, camera, engine, path)
        return render_still(temp_scene, view_layer.name, path,
                            f"{engine.title()} render of the sun's view")


def _camera_of(temp_scene: bpy.types.Scene) -> bpy.types.Object:
    """The sun view's camera in a temporary scene: the one an earlier render of a held
    scene made, else a new one, linked into its top collection (removed with it)."""
    for ob in temp_scene.collection.objects:
        if ob.type == "CAMERA":
            return ob
    camera_object = bpy.data.objects.new("IndirectSpotlights RSM camera",
                                         bpy.data.cameras.new("IndirectSpotlights RSM camera"))
    temp_scene.collection.objects.link(camera_object)
    temp_scene.camera = camera_object
    return camera_object


def rsm_from_passes(channels: dict[str, np.ndarray], layer: str, camera: SunCamera, sun: Sun,
                    engine: str, origin_m: np.ndarray | None = None) -> ReflectiveShadowMap:
    """Lit texels from the rendered passes.

    camera : as rendered, relative to origin_m (3,), the world point at the render's origin
    (zero by default). Cycles' Position pass is full float and used as is; EEVEE's is half
    float, so there the positions are rebuilt from the full-float Depth pass and the texel
    centres. Texels whose passes are not finite (NaN or Inf) are dropped.
    """
    origin_m = np.zeros(3) if origin_m is None else np.asarray(origin_m, dtype=np.float64)
    depth_m = exr.read_pass(channels, layer, "depth", 1)[:, :, 0]
    # Background texels read 1e10 (Cycles) or the clip distance (EEVEE). Only hit texels go
    # on to float64: a 2048² map holds 4M of them.
    hit = np.isfinite(depth_m) & (depth_m > 0.0) & (depth_m < camera.clip_end_m * (1.0 - 1e-4))
    pixel_index = np.flatnonzero(hit)
    normals = exr.read_pass(channels, layer, "normal", 3)[hit].astype(np.float64)
    albedo = exr.read_pass(channels, layer, "diffuse_color", 3)[hit].astype(np.float64)
    if engine == "CYCLES":
        positions = exr.read_pass(channels, layer, "position", 3)[hit].astype(np.float64)
    else:
        rows, cols = np.divmod(pixel_index, depth_m.shape[1])
        positions = camera.texel_centres_at_m(rows, cols, depth_m[hit], depth_m.shape)
    # A pass value that is not finite (a broken shader, say) cannot carry light: drop it.
    finite = (np.all(np.isfinite(positions), axis=1) & np.all(np.isfinite(normals), axis=1)
              & np.all(np.isfinite(albedo), axis=1))
    positions, normals, albedo = positions[finite], normals[finite], np.clip(albedo[finite], 0, None)
    pixel_index = pixel_index[finite]
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 1e-6, normals / np.where(length > 1e-6, length, 1.0),
                       -sun.direction)
    # Back faces seen by the sun (flipped normals, single-sided walls) face it after the flip.
    facing_away = normals @ sun.direction > 0.0
    normals[facing_away] *= -1.0
    flux = sun_texel_flux(albedo, sun.strength_w_m2, sun.color, camera.footprint_m2)
    # Black texels reflect nothing and emit no light; non-finite flux (an albedo past float
    # range) cannot be emitted.
    lit = (flux.max(axis=1) > 0.0) & np.all(np.isfinite(flux), axis=1)
    return ReflectiveShadowMap(
        positions_m=positions[lit] + origin_m, normals=normals[lit], flux_w=flux[lit],
        surface_area_m2=surface_area_from_footprint(normals[lit], sun.direction,
                                                    camera.footprint_m2),
        texel_size_m=camera.texel_size_m, sun_direction=sun.direction,
        resolution=max(camera.width, camera.height), sun_name=sun.name, origin_m=origin_m,
        pixel_index=pixel_index[lit], image_shape=depth_m.shape)


def capture(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer, corners: np.ndarray,
            sun: Sun, resolution: int, engine: str = "CYCLES",
            depth_corners: np.ndarray | None = None,
            held: HeldRenderScene | None = None) -> ReflectiveShadowMap:
    """Render and read the RSM of one sun. Raises BakeError with a user-facing message.

    corners : (m, 3) world points the sun's view frames (lit_geometry_corners, or a
        framing.Framing's corners). depth_corners : (d, 3) world points the view must start
        in front of, so that they shadow what is framed (None: the corners).
    held : the temporary scene a run of bakes renders in (render_scene.HeldRenderScene), or
        None for one made for this render.
    """
    if engine not in ENGINES:
        raise BakeInputError(f"unknown capture engine {engine!r}; expected CYCLES or EEVEE")
    if resolution < 4:  # Blender would render 4 pixels where the camera expects fewer
        raise BakeInputError(f"resolution {resolution} is below Blender's smallest render, 4")
    try:
        camera = fit_sun_camera(corners, sun.rotation, resolution, depth_corners)
    except ValueError as error:
        raise BakeError(str(error)) from error
    origin = render_origin(corners)
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_")
    try:
        path = render_sun_view(scene, view_layer, camera, engine, directory, origin,
                               held)
        try:
            channels = exr.read_channels(path)
            local_camera = replace(camera, location_m=camera.location_m - origin)
            return rsm_from_passes(channels, view_layer.name, local_camera, sun, engine, origin)
        except exr.ExrError as error:
            raise BakeError(str(error)) from error
    finally:
        shutil.rmtree(directory, ignore_errors=True)
