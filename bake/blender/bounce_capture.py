"""Further bounces, the Blender part: estimate, render the lights' view, cluster (bpy).

For bounce n (n >= 2): ray casts measure how much of each bounce n-1 light's flux lands on
geometry; the lights whose light lands are grouped by position and facing
(bounce.light_groups). For each group a temporary scene holds the level's geometry and only
that group's lights (the sun and every other lamp left out, render_scene.temporary_render_scene),
and a Cycles equirectangular camera at one of the group's lights renders Position, Normal,
DiffCol and DiffDir. Every surface pixel becomes a texel of bounce n
(bounce.reflected_texels). A group whose camera saw much less arrive than its lights land is
split and rendered again. The texels of all groups are clustered like an RSM into bounce n's
lights.

Before any render, the bounce's light on the receivers is estimated from the previous
bounce's albedo and from ray casts: rays distributed as the previous lights' light, and from
where they land, cosine-weighted rays of the reflected light; the fraction of those that hit
geometry again says how enclosed the lit region is. Below the threshold the bounce is skipped.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, field

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core import bounce, clustering, light_models, ownership
from ..core.clustering import AggregateLights
from ..core.errors import BakeError
from ..core.matching import MatchLimits
from ..core.rays import facing_rays
from ..core.shadows import shadow_flags
from ..core.units import spot_power_and_color
from . import capture, exr, render_scene
from .surfaces import RenderedSurfaces

GROUPS = 8
"""The previous bounce's lights are first split into at most this many groups by position
and facing, each seen by a panoramic camera of its own."""

MAX_VIEWS = 2 * GROUPS
"""Most panoramic renders per bounce: a group whose camera misses much of the light its
lights put on geometry (coverage below MIN_COVERAGE) is split in two and rendered again,
while renders are left."""

MIN_COVERAGE = 0.7
"""A group's camera should see at least this fraction of the flux its lights land."""

MAX_COMPENSATION = 4.0
"""What a view's camera still misses after the splits is made up by scaling the flux of the
surfaces it saw by expected / captured, at most by this factor (never down): the light's
energy is kept, though it lands on the surfaces the camera saw. Measured on the suite
(docs/bounces.md)."""

RAYS_PER_LIGHT = (8, 64)
"""Ray casts per light (fewest, most; about 4096 in all) that measure how much of each
light's flux lands on geometry: lights whose light all escapes are not rendered, and the
groups are weighted by the flux that lands."""

SAMPLES = 32
"""Cycles samples per pixel of a panoramic render (noise averages out over a cluster)."""

RAYS = 512
"""Rays of a decision's estimate: from the lights, then one from each point they hit."""

EPSILON_M = 1e-4


@dataclass
class BounceLights:
    """The lights of one further bounce (world space), the texels they came from and
    whether each light casts shadows (k,) bool."""

    bounce: int
    lights: AggregateLights
    texels: bounce.BounceTexels
    shadows: np.ndarray


@dataclass
class FurtherBounces:
    """What the further bounces of one sun produced: lights (world space), the decisions
    (Decision.as_dict()) and per-bounce figures."""

    bounces: list[BounceLights] = field(default_factory=list)
    decisions: list[dict] = field(default_factory=list)
    figures: list[dict] = field(default_factory=list)

    @property
    def texels(self) -> int:
        return sum(item.texels.count for item in self.bounces)

    @property
    def flux_texels_w(self) -> np.ndarray:
        return sum((item.texels.flux_w.sum(axis=0) for item in self.bounces), np.zeros(3))


def enclosure(surfaces: RenderedSurfaces, lights: AggregateLights, offset_m: float,
              distance_m: float, count: int = RAYS, seed: int = 0) -> tuple[float, float]:
    """(hit_fraction, receiver_enclosure) of the lights' light, by ray casts (world space).

    hit_fraction : the fraction of the lights' emitted flux that hits geometry within
        distance_m (rays from where the lights are emitted, distributed as their light).
    receiver_enclosure : the fraction of the light reflected where those rays land (cosine-
        weighted rays from the hit points, on the side the light came from) that hits
        geometry again: how enclosed the lit region is. The light that escapes to the sky
        (a roof's) lights no receiver in either bounce, so it does not count here.
    """
    positions = lights.positions_m + lights.directions * offset_m
    origins, directions = bounce.emitted_rays(positions, lights.directions, lights.flux_w,
                                              count, seed)
    if len(origins) == 0:
        return 0.0, 0.0
    hit, locations, normals = surfaces.cast(origins, directions, distance_m)
    if not hit.any():
        return 0.0, 0.0
    facing = facing_rays(normals[hit], directions[hit])
    second = bounce.reflected_rays(facing, seed + 1)
    landed_m = locations[hit]
    again, *_ = surfaces.cast(landed_m + facing * surfaces.offset_m(landed_m), second, distance_m)
    return float(hit.mean()), float(again.mean())


def landing_fractions(surfaces: RenderedSurfaces, lights: AggregateLights, offset_m: float,
                      distance_m: float, seed: int = 0) -> np.ndarray:
    """Per light (k,), the fraction of its emitted flux that hits geometry (ray casts)."""
    if lights.count == 0:
        return np.zeros(0)
    per_light = int(np.clip(4096 // lights.count, *RAYS_PER_LIGHT))
    origins, directions, owner = bounce.rays_per_light(
        lights.positions_m + lights.directions * offset_m, lights.directions, per_light, seed)
    hit, *_ = surfaces.cast(origins, directions, distance_m)
    return np.bincount(owner, weights=hit, minlength=lights.count) / per_light


def _camera_position(surfaces: RenderedSurfaces, lights: AggregateLights, offset_m: float,
                     weight: np.ndarray) -> np.ndarray:
    """Where a group's panoramic camera stands: at the emitting point of the group's light
    nearest to its centre weighted by `weight` (k,), the flux that lands (the centre itself can fall inside geometry, e.g.
    between the floor round a block and the block's top), moved along that light's direction
    by up to 4 offsets (half the way to geometry, if that is nearer)."""
    emitting = lights.positions_m + lights.directions * offset_m
    centre = emitting.T @ weight / weight.sum()
    nearest = int(np.argmin(np.sum((emitting - centre) ** 2, axis=1)))
    start, direction = emitting[nearest], lights.directions[nearest]
    step = 4.0 * offset_m
    hit, location, _ = surfaces.first_hit(start, direction, step)
    if hit:
        step = 0.5 * float((np.array(location) - start) @ direction)
    return start + direction * max(step, 0.0)


def _configure(temp: bpy.types.Scene, layer_name: str, size: tuple[int, int], path: str) -> None:
    render = temp.render
    render.engine = "CYCLES"
    capture.plain_exr_output(render, size, path)
    render.filter_size = 0.01
    render.image_settings.exr_codec = "ZIP"
    render.use_simplify = False
    cycles = temp.cycles
    cycles.device = "CPU"
    cycles.samples = SAMPLES
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.max_bounces = 0  # the lights' direct light only: DiffDir
    cycles.seed = 0
    cycles.light_sampling_threshold = 0.0  # weak lights must not be dropped
    cycles.sample_clamp_direct = 0.0
    cycles.film_exposure = 1.0
    cycles.caustics_reflective = cycles.caustics_refractive = False
    layer = temp.view_layers[layer_name]
    layer.samples = 0
    layer.use_pass_position = True
    layer.use_pass_normal = True
    layer.use_pass_diffuse_color = True
    layer.use_pass_diffuse_direct = True
    layer.use_pass_z = True


def render_group_view(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer,
                      lights: AggregateLights, offset_m: float, camera_m: np.ndarray,
                      size: tuple[int, int], origin_m: np.ndarray,
                      directory: str) -> bounce.BounceTexels:
    """The texels lit by `lights` (world space, emitted offset_m off their surfaces) that an
    equirectangular camera at camera_m (3,) m sees; positions in world space.

    size : (width, height) pixels, width = 2 height. origin_m : render origin (exact in
    float32). The user's scene is only read.
    """
    width, height = size
    power_w, color = spot_power_and_color(lights.flux_w)
    with render_scene.temporary_render_scene(scene, view_layer, origin_m, "bounce") as temp:
        camera_data = bpy.data.cameras.new("IndirectSpotlights bounce camera")
        camera = bpy.data.objects.new("IndirectSpotlights bounce camera", camera_data)
        temp.collection.objects.link(camera)
        camera_data.type = "PANO"
        camera_data.panorama_type = "EQUIRECTANGULAR"
        camera_data.latitude_min, camera_data.latitude_max = -np.pi / 2.0, np.pi / 2.0
        camera_data.longitude_min, camera_data.longitude_max = -np.pi, np.pi
        camera_data.clip_start = EPSILON_M
        camera_data.clip_end = 1e6
        # Local +Y (the image's up) along world +Z: the top rows look up.
        matrix = Matrix.Rotation(np.pi / 2.0, 4, "X")
        matrix.translation = Vector((np.asarray(camera_m) - origin_m).tolist())
        camera.matrix_world = matrix
        temp.camera = camera
        positions = lights.positions_m + lights.directions * offset_m - origin_m
        for row in np.flatnonzero(power_w > 0.0):
            data = bpy.data.lights.new("IndirectSpotlights bounce light", "SPOT")
            data.spot_size, data.spot_blend = np.pi, 1.0
            data.energy = float(power_w[row])
            data.color = color[row].tolist()
            data.shadow_soft_size = 0.0
            data.use_shadow = True
            ob = bpy.data.objects.new("IndirectSpotlights bounce light", data)
            ob.location = positions[row].tolist()
            ob.rotation_mode = "QUATERNION"
            ob.rotation_quaternion = Vector(lights.directions[row].tolist()).to_track_quat("-Z", "Y")
            temp.collection.objects.link(ob)
        path = os.path.join(directory, "bounce.exr")
        _configure(temp, view_layer.name, size, path)
        render_scene.render_still(temp, view_layer.name, path, "Cycles render of a bounce's view")
    try:
        channels = exr.read_channels(path)
        layer = view_layer.name
        depth = exr.read_pass(channels, layer, "depth", 1)[:, :, 0]
        hit = np.isfinite(depth) & (depth > 0.0) & (depth < 1e9)
        passes = {key: exr.read_pass(channels, layer, key, 3)[hit].astype(np.float64)
                  for key in ("position", "normal", "diffuse_color", "diffuse_direct")}
    except exr.ExrError as error:
        raise BakeError(str(error)) from error
    finally:
        os.remove(path)
    rows = np.nonzero(hit)[0]
    solid_angle = bounce.equirect_row_solid_angle_sr(height, width)[rows]
    texels = bounce.reflected_texels(passes["position"], passes["normal"],
                                     passes["diffuse_color"], passes["diffuse_direct"],
                                     np.asarray(camera_m) - origin_m, solid_angle,
                                     np.flatnonzero(hit))
    return bounce.BounceTexels(texels.positions_m + origin_m, *(
        getattr(texels, name) for name in ("normals", "flux_w", "received_w", "surface_area_m2",
                                           "albedo", "grazing", "pixel_index")))


@dataclass(frozen=True)
class BounceRequest:
    """What one sun's further bounces start from, and how the bake clusters them.

    first_lights : the sun's bounce-1 lights, world space, at flux as baked (intensity 1).
    first_albedo : flux-weighted albedo of the sun-lit texels (bounce.flux_weighted_albedo).
    offset_m : the RSM's texel size (m): how far the lights stand off their surfaces.
    resolution : the RSM's; each panoramic render is resolution x resolution / 2 pixels.
    mode, limits, shadows : the clustering mode (clustering.MODES: an adaptive bake's further
        bounces cluster as the thesis does), matching limits and shadow mode of the bake.
    threshold : the share of the first bounce's light below which a bounce is skipped.
    previous : {bounce: ownership sources} of this sun's lights of earlier bakes, whose kept
        or deleted lights own their texels.
    name_the_sun : say in each decision's reason which sun it is about (several suns bake).
    """

    sun_name: str
    first_lights: AggregateLights
    first_albedo: float
    offset_m: float
    limits: MatchLimits
    resolution: int
    mode: str
    max_bounces: int
    threshold: float
    shadows: str
    previous: dict = field(default_factory=dict)
    name_the_sun: bool = False


@dataclass
class _Chain:
    """Where the chain of bounces stands: the last bounce's lights and albedo, the share of
    the first bounce's light it estimates, its enclosure, and why the chain stopped."""

    lights: AggregateLights
    albedo: float
    fraction: float = 1.0
    enclosed: float = 0.0
    stopped: str = ""


def further_bounces(scene: bpy.types.Scene, view_layer: bpy.types.ViewLayer,
                    surfaces: RenderedSurfaces, corners: np.ndarray, request: BounceRequest):
    """Generator: yields the fraction of the further bounces done, returns FurtherBounces.
    surfaces : what the ray casts hit; corners : (c, 3) m, the level's bounding corners."""
    result = FurtherBounces()
    level_m = float(np.linalg.norm(np.ptp(corners, axis=0))) or 1.0
    chain = _Chain(request.first_lights, request.first_albedo)
    named = f"; sun '{request.sun_name}'" if request.name_the_sun else ""
    for number in range(2, request.max_bounces + 1):
        figures = {"sun": request.sun_name, "albedo": chain.albedo}
        if chain.stopped:  # later bounces carry less again: the same factors once more
            chain.fraction *= chain.albedo * chain.enclosed
            result.decisions.append(bounce.bounce_decision(
                number, chain.fraction, request.threshold, figures,
                chain.stopped + named).as_dict())
            continue
        decision = _bounce_decision(surfaces, request, chain, number, level_m, figures, named)
        if decision.decided != "simulated":
            result.decisions.append(decision.as_dict())
            chain.stopped = f"bounce {number} was skipped"
            continue
        views = yield from _rendered_views(scene, view_layer, surfaces, corners, request,
                                           chain.lights, number, level_m)
        texels, claimed = ownership.unclaimed(
            views.texels, request.previous.get(number), request.limits,
            float(np.sqrt(np.median(views.texels.surface_area_m2)))
            if views.texels.count else 0.0)
        figures |= _bounce_figures(views, chain.lights, texels, claimed)
        if texels.count == 0:
            result.decisions.append(decision.as_dict() | {"figures": decision.figures | figures})
            result.figures.append(figures)
            chain.stopped, chain.enclosed = f"bounce {number} found no lit surface", 0.0
            continue
        new = _clustered(texels, capture.render_origin(corners), request, number, surfaces,
                         level_m)
        figures |= {"lights": new.lights.count, "flux_lights_w": float(new.lights.flux_w.sum())}
        result.decisions.append(decision.as_dict() | {"figures": decision.figures | figures})
        result.figures.append(figures)
        result.bounces.append(new)
        chain.lights = new.lights
        chain.albedo = bounce.flux_weighted_albedo(texels.flux_w, texels.albedo)
    return result


def _bounce_decision(surfaces, request: BounceRequest, chain: _Chain, number: int,
                     level_m: float, figures: dict, named: str):
    """Whether bounce `number` is worth simulating: (albedo x enclosure) of the previous
    bounce's light lands on the receivers. Updates the chain's estimate and the figures."""
    hits, chain.enclosed = (enclosure(surfaces, chain.lights, request.offset_m, 2.0 * level_m)
                            if chain.lights.count else (0.0, 0.0))
    # The chain uses the estimates, not the captured flux: a camera's misses would otherwise
    # make the next bounce look smaller than it is.
    estimate = chain.fraction * chain.albedo * chain.enclosed
    figures |= {"hit_fraction": hits, "receiver_enclosure": chain.enclosed, "rays": RAYS}
    reason = f"albedo {chain.albedo:.2f} x enclosure {chain.enclosed:.2f}"
    if number > 2:
        reason = f"bounce {number - 1} at {chain.fraction:.1%} x " + reason
    chain.fraction = estimate
    return bounce.bounce_decision(number, estimate, request.threshold, figures,
                                  reason + named)


@dataclass
class _Views:
    """The panoramic renders of one bounce: their texels, their figures, how many pixels
    each had, and the flux the previous bounce's lights land on geometry (W)."""

    texels: bounce.BounceTexels
    figures: list[dict]
    pixels: int
    landed_w: float


def _rendered_views(scene, view_layer, surfaces, corners, request: BounceRequest,
                    lights: AggregateLights, number: int, level_m: float):
    """Generator: renders groups of the previous bounce's lights until each group's camera
    sees most of what its lights land (or the renders run out); yields the fraction of the
    bake's further bounces done, returns _Views."""
    width = max(8, int(request.resolution))
    size = (width, max(4, width // 2))
    origin = capture.render_origin(corners)
    parts, views = [], []
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_bounce_")
    try:
        landing = landing_fractions(surfaces, lights, request.offset_m, 2.0 * level_m,
                                    seed=number)
        landed_w = lights.flux_w.sum(axis=1) * landing
        queue = _light_groups(lights, landing, landed_w, level_m)
        while queue:
            member = queue.pop(0)
            subset = _subset(lights, member)
            camera_m = _camera_position(surfaces, subset, request.offset_m, landed_w[member])
            texels = render_group_view(scene, view_layer, subset, request.offset_m, camera_m,
                                       size, origin, directory)
            views.append(_view_figures(subset, camera_m, float(landed_w[member].sum()),
                                       float(texels.received_w.sum())))
            halves = _split_if_missed(views, queue, lights, landing, member, level_m)
            if halves:
                queue.extend(halves)
                continue
            parts.append(texels.scaled(views[-1]["compensation"]))
            done = len(views) / (len(views) + len(queue))
            yield (number - 2 + done) / (request.max_bounces - 1)
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return _Views(bounce.BounceTexels.concatenate(parts), views, size[0] * size[1],
                  float(landed_w.sum()))


def _light_groups(lights, landing, landed_w, level_m) -> list[np.ndarray]:
    """The lights whose light lands (the others light nothing), in groups of light indices
    by position and facing (bounce.light_groups)."""
    rendered = np.flatnonzero(landed_w > 0.0)
    groups = (bounce.light_groups(lights.positions_m[rendered], lights.directions[rendered],
                                  lights.flux_w[rendered] * landing[rendered, None],
                                  GROUPS, level_m)
              if len(rendered) else np.zeros(0, dtype=np.int64))
    return [rendered[groups == group] for group in range(int(groups.max(initial=-1)) + 1)]


def _view_figures(subset, camera_m, expected: float, captured: float) -> dict:
    return {"lights": subset.count, "camera_m": camera_m.tolist(),
            "emitted_w": float(subset.flux_w.sum()), "expected_received_w": expected,
            "captured_received_w": captured}


def _split_if_missed(views, queue, lights, landing, member, level_m) -> list[np.ndarray]:
    """What the camera misses: the flux its lights land on geometry (ray casts) against what
    it saw arrive. A group that misses much is split in two, to be rendered again from two
    places while renders are left ([] when not; the view then gets its compensation)."""
    view = views[-1]
    expected, captured = view["expected_received_w"], view["captured_received_w"]
    if (captured < MIN_COVERAGE * expected and len(member) > 1
            and len(views) + len(queue) + 2 <= MAX_VIEWS):
        halves = bounce.light_groups(lights.positions_m[member], lights.directions[member],
                                     lights.flux_w[member] * landing[member, None], 2, level_m)
        if halves.max() > 0:
            view["split"] = True
            return [member[halves == 0], member[halves == 1]]
    view["compensation"] = (min(expected / captured, MAX_COMPENSATION)
                            if 0.0 < captured < expected else 1.0)
    return []


def _bounce_figures(views: _Views, lights: AggregateLights, texels, claimed: int) -> dict:
    """The figures of one rendered bounce, for its decision and the report."""
    received = float(texels.received_w.sum())
    reflected = float(texels.flux_w.sum())
    expected = views.landed_w
    captured = sum(view["captured_received_w"] for view in views.figures
                   if "compensation" in view)
    return {
        "texels": texels.count, "views": len(views.figures),
        "pixels_per_view": views.pixels,
        "emitted_w": float(lights.flux_w.sum()), "landed_w": expected,
        "captured_received_w": captured, "received_w": received,
        "reflected_w": reflected,
        "received_albedo": reflected / received if received > 0 else 0.0,
        "camera_coverage": captured / expected if expected > 0 else 0.0,
        "grazing_flux_fraction": (float(texels.flux_w[texels.grazing].sum()) / reflected
                                  if reflected > 0 else 0.0),
        "texels_owned_by_kept_lights": claimed, "view_figures": views.figures}


def _clustered(texels, origin: np.ndarray, request: BounceRequest, number: int,
               surfaces: RenderedSurfaces, reach_m: float) -> BounceLights:
    """Bounce `number`'s lights (world space) from its texels, clustered like an RSM; they
    reach across the level (reach_m, its diagonal), as the pipeline emits them."""
    local = texels.positions_m - origin
    new = clustering.cluster(local, texels.normals, texels.flux_w, texels.surface_area_m2,
                             request.mode, request.limits)
    world = new.shifted(origin)
    emitted_m = light_models.emitted_m(light_models.SPOT, world.positions_m, world.directions,
                                       world.area_m2, request.offset_m)
    casts = shadow_flags(request.shadows, surfaces, emitted_m, world.directions, reach_m)
    return BounceLights(number, world, texels, casts)


def _subset(lights: AggregateLights, member: np.ndarray) -> AggregateLights:
    return AggregateLights(lights.positions_m[member], lights.directions[member],
                           lights.flux_w[member], lights.texel_count[member],
                           lights.area_m2[member], np.zeros(0, dtype=np.int64),
                           lights.radius_m[member])
