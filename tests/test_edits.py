"""Edits a re-bake keeps: any change of what the bake set on a generated light, not only its
place, aim, colour and power (edits.is_edited)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.bake.core.settings import BakeSettings


def _settings(model="SPOT"):
    return BakeSettings(mode="thesis", resolution=32, light_model=model)


def _flux(scene):
    return np.sum([np.array(ob.indirect_spotlight.flux_w)
                   for ob in emit.generated_lights(scene)], axis=0)


def _parented(ob):
    holder = bpy.data.objects.new("Holder", None)
    bpy.context.scene.collection.objects.link(holder)
    holder.location = (0.5, 0.0, 0.0)
    ob.parent = holder


def _moved_to_own_collection(ob):
    mine = bpy.data.collections.new("Mine")
    bpy.context.scene.collection.children.link(mine)
    for collection in list(ob.users_collection):
        collection.objects.unlink(ob)
    mine.objects.link(ob)


def _set(target, name, value):
    def edit(ob):
        setattr(ob.data if target == "data" else ob, name, value)
    return edit


def _shadow_switched(ob):
    ob.data.use_shadow = not ob.data.use_shadow


def _constrained(ob):
    ob.constraints.new("LIMIT_ROTATION")


def _cycles_mis_off(ob):
    ob.data.cycles.use_multiple_importance_sampling = False


# (light model, edit, what to read back afterwards)
EDITS = {
    "spot size": ("SPOT", _set("data", "spot_size", 0.5), lambda ob: ob.data.spot_size),
    "spot blend": ("SPOT", _set("data", "spot_blend", 0.25), lambda ob: ob.data.spot_blend),
    "radius": ("SPOT", _set("data", "shadow_soft_size", 0.3),
               lambda ob: ob.data.shadow_soft_size),
    "spot to point": ("SPOT", _set("data", "type", "POINT"), lambda ob: ob.data.type),
    "area size": ("AREA", _set("data", "size", 0.7), lambda ob: ob.data.size),
    "area shape": ("AREA", _set("data", "shape", "DISK"), lambda ob: ob.data.shape),
    "shadow switched": ("SPOT", _shadow_switched, lambda ob: ob.data.use_shadow),
    "custom distance off": ("SPOT", _set("data", "use_custom_distance", False),
                            lambda ob: ob.data.use_custom_distance),
    "cut-off distance": ("SPOT", _set("data", "cutoff_distance", 0.75),
                         lambda ob: ob.data.cutoff_distance),
    "specular factor": ("SPOT", _set("data", "specular_factor", 0.5),
                        lambda ob: ob.data.specular_factor),
    "exposure": ("SPOT", _set("data", "exposure", 1.0), lambda ob: ob.data.exposure),
    "multiple importance": ("SPOT", _cycles_mis_off,
                            lambda ob: ob.data.cycles.use_multiple_importance_sampling),
    "scale": ("SPOT", _set("object", "scale", (2.0, 2.0, 2.0)), lambda ob: tuple(ob.scale)),
    "hidden for render": ("SPOT", _set("object", "hide_render", True),
                          lambda ob: ob.hide_render),
    "hidden in viewports": ("SPOT", _set("object", "hide_viewport", True),
                            lambda ob: ob.hide_viewport),
    "unseen by diffuse rays": ("SPOT", _set("object", "visible_diffuse", False),
                               lambda ob: ob.visible_diffuse),
    "moved to another collection": ("SPOT", _moved_to_own_collection,
                                    lambda ob: sorted(c.name for c in ob.users_collection)),
    "parented": ("SPOT", _parented, lambda ob: ob.parent.name),
    # Issue #36: a renamed light was deleted by one re-bake and reused for another patch by
    # the next; a constrained one was reused with the artist's constraint on it.
    "renamed": ("AREA", _set("object", "name", "Window Bounce"), lambda ob: ob.name),
    "constrained": ("SPOT", _constrained, lambda ob: [c.type for c in ob.constraints]),
}


# Light exposure came with Blender 4.4 (bpy 4.2 has none): an edit of a setting this Blender
# does not have cannot be made, so it is not a case here.
_VERSIONED = {"exposure": "exposure"}
_CASES = sorted(edit for edit in EDITS if edit not in _VERSIONED
                or _VERSIONED[edit] in bpy.types.SpotLight.bl_rna.properties)


@pytest.mark.parametrize("edit", _CASES)
def test_a_rebake_keeps_any_edit_of_what_the_bake_set(empty_scene, edit):
    # Before, only location, rotation, colour and power counted: a re-bake set a spot size
    # of 0.5 back to 180 degrees, a scale of 2 back to 1, and replaced a spot switched to a
    # point light by a new spot at its cluster.
    model, change, read = EDITS[edit]
    builders.small_level(empty_scene)
    bake(bpy.context, _settings(model))
    total_before = _flux(empty_scene)
    ob = max(emit.generated_lights(empty_scene), key=lambda light: light.data.energy)
    assert not edits.is_edited(ob)
    change(ob)
    assert edits.is_edited(ob)
    name, edited = ob.name, read(ob)
    placed = (tuple(ob.matrix_basis.to_translation()), tuple(ob.matrix_basis.to_quaternion()),
              ob.data.energy, tuple(ob.data.color))

    bake(bpy.context, _settings(model))
    ob = empty_scene.objects[name]
    assert ob.indirect_spotlight.generated
    assert read(ob) == edited
    assert (tuple(ob.matrix_basis.to_translation()), tuple(ob.matrix_basis.to_quaternion()),
            ob.data.energy, tuple(ob.data.color)) == placed
    # Its cluster was not baked a second time beside it.
    np.testing.assert_allclose(_flux(empty_scene), total_before, rtol=1e-6)


def test_show_and_hide_are_no_edit_but_hiding_one_light_is(empty_scene):
    builders.small_level(empty_scene)
    bake(bpy.context, _settings())
    lights = emit.generated_lights(empty_scene)
    assert bpy.ops.indirect_spotlights.show(show=False) == {"FINISHED"}
    assert not any(edits.is_edited(ob) for ob in lights)
    assert bpy.ops.indirect_spotlights.show(show=True) == {"FINISHED"}
    assert not any(edits.is_protected(ob) for ob in lights)
    lights[0].hide_render = True
    assert edits.edited_settings(lights[0]) == ["hide_render"]
    bake(bpy.context, _settings())
    assert [ob.name for ob in edits.protected_lights(empty_scene)] == [lights[0].name]


def test_lights_baked_before_the_record_count_only_what_they_recorded(empty_scene):
    # A file baked before the bake recorded these settings: its lights carry no record, so
    # only their location, rotation, colour and power are compared.
    builders.small_level(empty_scene)
    bake(bpy.context, _settings())
    old, new = emit.generated_lights(empty_scene)[:2]
    del old.indirect_spotlight[edits.BAKED]
    for ob in (old, new):
        ob.data.spot_size = 0.5
    assert not edits.is_edited(old) and edits.is_edited(new)
    old.data.energy *= 2.0
    assert edits.is_edited(old)


def test_a_reused_light_is_fresh_and_moves_to_the_scenes_collection(empty_scene):
    # A light the re-bake reuses gets every setting a new one has (an old light without a
    # record may have been changed where no edit was seen); where the scene's collection
    # setting changed, it moves into the new collection, and is no edit there.
    builders.small_level(empty_scene)
    bake(bpy.context, _settings())
    settings = empty_scene.indirect_spotlights
    first = settings.collection
    settings.collection = bpy.data.collections.new("Bounce lights")
    bake(bpy.context, _settings())
    lights = emit.generated_lights(empty_scene)
    assert all(ob.users_collection == (settings.collection,) for ob in lights)
    assert len(first.objects) == 0
    names = sorted(ob.name for ob in lights)
    for ob in lights:
        del ob.indirect_spotlight[edits.BAKED]
        ob.data.specular_factor = 0.5
    bake(bpy.context, _settings())
    lights = emit.generated_lights(empty_scene)
    assert sorted(ob.name for ob in lights) == names and not edits.protected_lights(empty_scene)
    assert {ob.data.specular_factor for ob in lights} == {0.0}  # fresh: Diffuse Only


def test_the_record_survives_a_save_and_reload(empty_scene, tmp_path):
    builders.small_level(empty_scene)
    bake(bpy.context, _settings())
    path = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    lights = emit.generated_lights(scene)
    assert not any(edits.is_edited(ob) for ob in lights)
    lights[0].data.spot_size = 0.5
    assert edits.edited_settings(lights[0]) == ["spot_size"]
    bake(bpy.context, _settings())
    assert scene.objects[lights[0].name].data.spot_size == pytest.approx(0.5)


def test_the_record_names_its_collection_and_a_rename_is_no_move(empty_scene):
    # A pointer from each light to the collection holding it crashed Blender's depsgraph
    # update after a Per Texel bake (53,389 lights, the Cornell box at 256, bpy 4.5): the
    # record holds the collection's name. Renaming the collection moves no light.
    builders.small_level(empty_scene)
    bake(bpy.context, _settings())
    lights = emit.generated_lights(empty_scene)
    assert {type(ob.indirect_spotlight[edits.BAKED]["collection"]) for ob in lights} == {str}
    empty_scene.indirect_spotlights.collection.name = "Bounce lights"
    assert not any(edits.is_edited(ob) for ob in lights)
    bake(bpy.context, _settings())
    assert not edits.protected_lights(empty_scene)
    assert {ob.indirect_spotlight[edits.BAKED]["collection"]
            for ob in emit.generated_lights(empty_scene)} == {"Bounce lights"}
