"""Which generated lights the artist edited, kept or deleted, and what a re-bake leaves
to them (bpy).

A light counts as edited once anything the bake set on it differs from what the bake
recorded (is_edited, edited_settings): its place, turn, colour, power, type, size, shadow,
reach, factors, scale, parent, name, constraints, visibility or collection. A protected light
(kept or edited) and its partner stay as they are, and previous_sources hands the next bake
their surfaces (ownership.py) so that it bakes only the rest. emit.py makes the lights.
"""

from __future__ import annotations

import operator
from collections.abc import Callable

import bpy
import numpy as np
from mathutils import Quaternion, Vector

from ..core import ownership

# How far a light may drift from its baked values before it counts as edited by hand.
_LOCATION_TOLERANCE_M = 1e-4
_ROTATION_TOLERANCE = 1e-4  # |1 - |q_baked . q||
_RELATIVE_TOLERANCE = 1e-4  # energy, colour and the other settings (BAKED)

BAKED = "baked_settings"
"""The ID property of a generated light's tag that holds what else the bake set, as read
back from Blender ({setting: value}, _settings; "collection": the name of the collection it
went into).
Lights baked before it was recorded have none: for them only location, rotation, colour and
power count as edits."""

# Light settings the bake sets or leaves at Blender's defaults: changing one is an edit.
# show_cone is not one: it only draws the cone in the viewport.
_OBJECT_SETTINGS = ("hide_render", "hide_viewport", "visible_camera", "visible_diffuse",
                    "visible_glossy", "visible_transmission", "visible_volume_scatter")
_LIGHT_SETTINGS = ("type", "use_shadow", "use_custom_distance", "cutoff_distance",
                   "specular_factor", "diffuse_factor", "transmission_factor", "volume_factor",
                   "exposure", "normalize", "use_temperature", "use_shadow_jitter",
                   "shadow_jitter_overblur", "shadow_filter_radius", "shadow_maximum_resolution",
                   "use_absolute_resolution")
_TYPE_SETTINGS = {"SPOT": ("spot_size", "spot_blend", "shadow_soft_size", "use_square",
                           "use_soft_falloff"),
                  "AREA": ("shape", "size", "size_y", "spread")}
MIS = "cycles_mis"  # data.cycles.use_multiple_importance_sampling (_set_cycles_mis)
_LINKS = ("light_receivers", "light_blockers")
"""The record's names of the light linking collections of 4.x (Object.light_linking: the
receiver and the blocker collection; '' for none). The bake leaves both empty: a bounce
light lights whatever its surface sees, as the sun's bounce does, and a link of the artist's
(to keep a bounce light off a character, say) is an edit that a re-bake keeps."""


def is_generated(ob: bpy.types.Object) -> bool:
    return ob.type == "LIGHT" and ob.indirect_spotlight.generated


def generated_lights(scene: bpy.types.Scene) -> list[bpy.types.Object]:
    """Every generated light object in the scene."""
    return [ob for ob in scene.objects if is_generated(ob)]


def is_edited(ob: bpy.types.Object, members: Members | None = None) -> bool:
    """Whether the artist changed what the bake set on a generated light: moved, rotated,
    re-coloured or re-powered it, or changed anything else the bake recorded (edited_settings).
    """
    tag = ob.indirect_spotlight
    # matrix_basis follows the transform properties at once (no depsgraph update needed)
    # and whatever rotation mode the artist switched to.
    basis = ob.matrix_basis
    if (basis.to_translation() - Vector(tag.baked_location)).length > _LOCATION_TOLERANCE_M:
        return True
    rotation = basis.to_quaternion()
    if abs(1.0 - abs(rotation.dot(Quaternion(tag.baked_rotation)))) > _ROTATION_TOLERANCE:
        return True
    energy, baked = ob.data.energy, tag.baked_energy
    if abs(energy - baked) > _RELATIVE_TOLERANCE * max(abs(baked), 1e-12):
        return True
    if any(abs(a - b) > _RELATIVE_TOLERANCE for a, b in zip(ob.data.color, tag.baked_color)):
        return True
    return bool(edited_settings(ob, members))


_READERS: dict[tuple, tuple[tuple[str, ...], Callable]] = {}


def _read(struct, names: tuple[str, ...]) -> dict:
    """Of `names`, the values of those this Blender's struct (an object, a light of one
    type) has. The names present and one attrgetter for them are found once per kind:
    re-bakes read them for thousands of lights."""
    kind = (struct.bl_rna.identifier, names)
    found = _READERS.get(kind)
    if found is None:
        present = tuple(name for name in names if name in struct.bl_rna.properties)
        found = _READERS[kind] = (present, operator.attrgetter(*present) if present
                                  else lambda _struct: ())
    present, getter = found
    values = getter(struct)
    return dict(zip(present, values if len(present) != 1 else (values,)))


def current_settings(ob: bpy.types.Object) -> dict:
    """A light's settings that count as edits besides location, rotation, colour and power
    (BAKED), as Blender holds them now (vectors as lists, as ID properties give them back);
    a setting this Blender lacks is left out."""
    data = ob.data
    values = _read(ob, _OBJECT_SETTINGS)
    values["scale"] = list(ob.scale)
    values["parent"] = ob.parent.name_full if ob.parent is not None else ""
    values["name"] = ob.name  # a light the artist named is theirs (issue #36)
    values["constraints"] = ",".join(constraint.type for constraint in ob.constraints)
    for name, value in _read(data, _LIGHT_SETTINGS + _TYPE_SETTINGS.get(data.type, ())).items():
        values[name] = value if isinstance(value, (bool, int, float, str)) else list(value)
    cycles = getattr(data, "cycles", None)
    if cycles is not None and hasattr(cycles, "use_multiple_importance_sampling"):
        values[MIS] = cycles.use_multiple_importance_sampling
    links = getattr(ob, "light_linking", None)
    if links is not None:
        for name, linked in zip(_LINKS, (links.receiver_collection, links.blocker_collection)):
            values[name] = linked.name_full if linked is not None else ""
    return values


def _differs(baked, value) -> bool:
    if value is None or isinstance(value, str):
        return value != baked
    if isinstance(value, bool):
        return bool(baked) != value
    if isinstance(value, list):
        return len(value) != len(baked) or any(map(_differs, baked, value))
    return abs(value - baked) > _RELATIVE_TOLERANCE * max(abs(baked), 1e-12)


class Members:
    """Whether objects are in collections, for a pass over many lights: each collection's
    members are read once. (`collection in ob.users_collection` walks every collection of
    the file, and a name lookup in collection.objects walks its objects: either took about a
    second for a few thousand lights.) Valid while no light changes collection."""

    def __init__(self):
        self._found: dict[int, set[int]] = {}

    def __call__(self, ob: bpy.types.Object, collection: bpy.types.Collection) -> bool:
        key = collection.as_pointer()
        if key not in self._found:
            self._found[key] = {member.as_pointer() for member in collection.objects}
        return ob.as_pointer() in self._found[key]


def edited_settings(ob: bpy.types.Object, members: Members | None = None) -> list[str]:
    """The settings of a generated light, other than location, rotation, colour and power,
    that differ from what the bake set (BAKED): its type, spot size and blend, radius, area
    shape and size, shadow, custom distance, light factors, scale, parent, name,
    constraints, visibility, or being moved out of the bake's collection. Only what the bake
    recorded is compared."""
    record = ob.indirect_spotlight.get(BAKED)
    if record is None:
        return []
    baked = record.to_dict()
    collection = baked.pop("collection", None)
    if isinstance(collection, str):  # a name: the record holds no pointer (record_settings)
        collection = bpy.data.collections.get(collection)
    current = current_settings(ob)
    changed = [] if baked.items() <= current.items() else [
        name for name, value in baked.items() if _differs(value, current.get(name))]
    if collection is not None and not (members(ob, collection) if members is not None
                                       else collection in ob.users_collection):
        # One light alone (a panel's draw): its own collections, not the bake collection's
        # thousands of members.
        changed.append("collection")
    return changed


def record_settings(ob: bpy.types.Object, collection: bpy.types.Collection) -> None:
    """Remember what the bake set beyond location, rotation, colour and power (BAKED). The
    collection goes in by name: a pointer from each light to the collection that holds it
    crashed Blender's depsgraph update at 53,389 lights (bpy 4.5, a Per Texel bake of the
    Cornell box at 256); a collection renamed since counts as no move."""
    ob.indirect_spotlight[BAKED] = {**current_settings(ob), "collection": collection.name}


def record_visibility(ob: bpy.types.Object) -> None:
    """Take a generated light's render and viewport visibility as the bake's own (the
    panel's Show and Hide switch them for all lights: that is no edit of one)."""
    record = ob.indirect_spotlight.get(BAKED)
    if record is not None:
        for name in ("hide_render", "hide_viewport"):
            if name in record:
                record[name] = getattr(ob, name)


def is_protected(ob: bpy.types.Object, members: Members | None = None) -> bool:
    """Kept by a re-bake: marked "keep" or edited by hand."""
    return ob.indirect_spotlight.keep or is_edited(ob, members)


def protected_of(lights: list[bpy.types.Object]) -> list[bpy.types.Object]:
    """Of the generated lights, the ones a re-bake keeps: protected ones (is_protected) and
    the partners of protected or deleted ones (_kept_by_partner)."""
    alive = {ob.indirect_spotlight.bake_id: ob for ob in lights}
    members = Members()
    return [ob for ob in lights
            if is_protected(ob, members) or _kept_by_partner(ob, alive, members)]


def _kept_by_partner(ob: bpy.types.Object, alive: dict,
                     members: Members | None = None) -> bool:
    """Whether ob's partner (bake IDs of the scene's generated lights in `alive`) was deleted
    or is protected. A light and its return light are one cluster's light and share its
    texels: unpaired, a re-bake after the return light was dimmed baked the cluster again
    beside it (the return share twice), and a deleted return light came back."""
    partner = ob.indirect_spotlight.partner_id
    if not partner:
        return False
    other = alive.get(partner)
    return other is None or is_protected(other, members)


def kept_by_partner(ob: bpy.types.Object, scene: bpy.types.Scene, find=None) -> bool:
    """Whether re-bakes keep this generated light for its partner's sake (_kept_by_partner).
    find(bake_id) -> the scene's generated light of that ID or None, where the caller has a
    quicker way than reading every light (the panel: properties.generated_light_of)."""
    partner = ob.indirect_spotlight.partner_id
    if not partner:
        return False
    if find is not None:
        other = find(partner)
        return other is None or is_protected(other)
    return _kept_by_partner(ob, {light.indirect_spotlight.bake_id: light
                                 for light in generated_lights(scene)})


def protected_lights(scene: bpy.types.Scene) -> list[bpy.types.Object]:
    return protected_of(generated_lights(scene))


def previous_sources(scene: bpy.types.Scene,
                     bounce: int = 1) -> dict[str, ownership.Sources]:
    """The previous bake's sources of one bounce per sun name. Owned: the light was kept,
    edited or deleted. A light and its return light share one record (one cluster's
    texels), listed once."""
    lights = generated_lights(scene)
    alive = {ob.indirect_spotlight.bake_id: ob for ob in lights}
    kept = set(protected_of(lights))
    rows: dict[str, dict] = {}
    for source in scene.indirect_spotlights.sources:
        if source.sun is None or source.bounce != bounce:
            continue
        ob = alive.get(source.bake_id)
        owned = ob is None or ob in kept
        place = (tuple(source.position_m), tuple(source.normal))
        found = rows.setdefault(source.sun.name, {})
        seeds_m = seeds_of(source)
        if place in found:
            owned = owned or found[place][-1]
            seeds_m = seeds_m if len(seeds_m) else found[place][6]
        found[place] = (*place, source.radius_m, source.area_m2, source.depth_m, source.turn,
                        seeds_m, owned)
    return {sun: ownership.Sources(*(np.array([row[i] for row in found.values()])
                                     for i in range(6)),
                                   seeds_m=[row[6] for row in found.values()],
                                   owned=np.array([row[7] for row in found.values()]))
            for sun, found in rows.items()}


SEEDS = "seeds_m"
"""The ID property of a source record that holds its texels' positions (m_i x 3 float32,
flattened), where it has more than one."""


def seeds_of(record) -> np.ndarray:
    """(m, 3) float32 m, the texel positions a source record holds (none: (0, 3))."""
    values = record.get(SEEDS)
    if values is None:
        return np.zeros((0, 3), dtype=np.float32)
    # A copy: a view would read freed memory once the records are cleared (emit).
    return np.array(values, dtype=np.float32).reshape(-1, 3)
