"""The Blender lights one sun's batch becomes, as named records (NumPy, no bpy).

emit.py makes an object of each LightRecord and keeps each SourceRecord in the scene, where
the next bake finds which surface every light was baked from (ownership.py). A cluster with
a share of its light returning onto its own surface (returning.py) gives two records, its
light and the return light turned round, carrying the cluster's flux between them and
sharing one source (the return light's holds no texel positions: they are listed once).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import light_models, ownership


@dataclass(frozen=True)
class LightRecord:
    """One light, world space.

    position_m : (3,) m where it stands; direction : (3,) unit, where it shines; edge :
    (3,) unit, the way an area light's first side runs, or None for the default turn;
    power_w : Blender power; color : (3,) its colour; flux_w : (3,) W per channel it emits;
    texel_count, area_m2 : its cluster's; reach_m : EEVEE's cut-off distance; shadow : casts
    one; bounce : which bounce it carries (1: the sun's first); light_type : Blender's
    ('SPOT' of radius size_m, or 'AREA' a square of side size_m, or size_m x size_y_m);
    returns : a return light; diffuse_only : kept out of glossy reflections and volumes."""

    position_m: tuple
    direction: tuple
    edge: tuple | None
    power_w: float
    color: tuple
    flux_w: tuple
    texel_count: int
    area_m2: float
    reach_m: float
    shadow: bool
    bounce: int
    light_type: str
    size_m: float
    size_y_m: float | None
    returns: bool
    diffuse_only: bool


@dataclass(frozen=True)
class SourceRecord:
    """Where a light was baked from: position_m, normal (3,) its cluster's centre and mean
    normal; radius_m, depth_m, turn : its extent (ownership.ClusterSources); area_m2 : its
    texels' area; seeds_m : (m, 3) float32 m its texels' positions (m may be 0); bounce."""

    position_m: tuple
    normal: tuple
    radius_m: float
    depth_m: float
    turn: float
    area_m2: float
    seeds_m: np.ndarray
    bounce: int


def light_records(batch) -> list[tuple[LightRecord, SourceRecord]]:
    """(light, source) for every light of batch (an emit.LightBatch) with flux, in order,
    a cluster's return light right after its light. Raises ValueError on a value that is not
    finite: Blender would store it and render nothing, or everything white."""
    lights, model = batch.lights, batch.light_model
    flux_power_w, color = light_models.power_and_color(model, lights.flux_w)
    power_w = flux_power_w * batch.intensity
    _, sizes_m = light_models.geometry(model, lights.area_m2, batch.offset_m)
    positions = light_models.emitted_m(model, lights.positions_m, lights.directions,
                                       lights.area_m2, batch.offset_m, batch.clearance_m)
    values = (positions, lights.directions, power_w, color, lights.flux_w, lights.radius_m)
    if not all(np.all(np.isfinite(v)) for v in values):
        raise ValueError("refusing to emit lights with NaN or infinite values")
    shared = dict(
        shadows=batch.shadows if batch.shadows is not None else np.ones(lights.count, bool),
        reach_m=np.broadcast_to(np.asarray(batch.reach_m, dtype=np.float64), (lights.count,)),
        shares=(batch.returned_share if batch.returned_share is not None
                else np.zeros(lights.count)),
        sources=batch.sources if batch.sources is not None else ownership.ClusterSources(
            np.zeros(lights.count), np.zeros(lights.count),
            [np.zeros((0, 3), np.float32)] * lights.count),
        light_type=light_models.blender_type(model), positions=positions, power_w=power_w,
        color=color, sizes_m=sizes_m)
    records = []
    for row in np.flatnonzero(flux_power_w > 0.0):
        records += _cluster_records(batch, int(row), **shared)
    return records


def _cluster_records(batch, row: int, shadows, reach_m, shares, sources, light_type,
                     positions, power_w, color, sizes_m) -> list[tuple]:
    """The light of cluster `row`, and its return light where it has a share."""
    lights, sides = batch.lights, batch.area_sides_m
    size_m, size_y_m = ((float(sides[row, 0]), float(sides[row, 1])) if sides is not None
                        else (float(sizes_m[row]), None))
    edge = tuple(batch.edge_directions[row].tolist()) if batch.edge_directions is not None \
        else None
    seeds_m, share, records = sources.seeds_m[row], float(shares[row]), []
    for facing, part, returns in ((1.0, 1.0 - share, False), (-1.0, share, True)):
        if part <= 0.0:
            continue
        light = LightRecord(
            tuple(positions[row].tolist()), tuple((facing * lights.directions[row]).tolist()),
            edge, float(power_w[row]) * part, tuple(color[row].tolist()),
            tuple((lights.flux_w[row] * part).tolist()), int(lights.texel_count[row]),
            float(lights.area_m2[row]), float(reach_m[row]), bool(shadows[row]), batch.bounce,
            light_type, size_m, size_y_m, returns, batch.diffuse_only)
        source = SourceRecord(
            tuple(lights.positions_m[row].tolist()), tuple(lights.directions[row].tolist()),
            float(lights.radius_m[row]), float(sources.depth_m[row]), float(sources.turn[row]),
            float(lights.area_m2[row]), seeds_m, batch.bounce)
        records.append((light, source))
        seeds_m = seeds_m[:0]  # its texels once per pair (previous_sources reads either)
    return records
