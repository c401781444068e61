"""Hard cases of the capture (real bpy, Cycles at small resolutions): broken passes, materials,
visibility settings, instances and modifiers, degenerate geometry, linked library data."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights.bake.blender import capture
from indirect_spotlights.bake.core.sun_camera import SunCamera

DOWN = np.array([0.0, 0.0, -1.0])


def _capture(scene, resolution=64, engine="CYCLES"):
    view_layer = bpy.context.view_layer
    depsgraph = bpy.context.evaluated_depsgraph_get()
    sun = capture.find_suns(view_layer, depsgraph)[0]
    corners = capture.lit_geometry_corners(view_layer, depsgraph)
    return capture.capture(scene, view_layer, corners, sun, resolution, engine)


def _assert_finite(rsm):
    for name in ("positions_m", "normals", "flux_w", "surface_area_m2"):
        assert np.all(np.isfinite(getattr(rsm, name))), name


# --- NaN and Inf in a pass (synthetic channels, no render) ----------------------------------------

def _synthetic_passes(h=4, w=5):
    """A flat floor seen straight down by a 1 m-texel camera 10 m above it: every texel hit."""
    camera = SunCamera(rotation=np.eye(3), location_m=np.array([0.0, 0.0, 10.0]), width=w,
                       height=h, texel_size_m=1.0, clip_end_m=20.0)
    rows, cols = np.divmod(np.arange(h * w), w)
    centres = camera.texel_centres_at_m(rows, cols, np.full(h * w, 10.0), (h, w)).reshape(h, w, 3)
    channels = {"ViewLayer.Depth.Z": np.full((h, w), 10.0, dtype=np.float32)}
    for axis, letter in enumerate("XYZ"):
        channels[f"ViewLayer.Position.{letter}"] = centres[:, :, axis].astype(np.float32)
        channels[f"ViewLayer.Normal.{letter}"] = np.full((h, w), float(axis == 2), np.float32)
    for letter in "RGB":
        channels[f"ViewLayer.DiffCol.{letter}"] = np.full((h, w), 0.5, np.float32)
    sun = capture.Sun(name="Sun", rotation=np.eye(3), strength_w_m2=2.0,
                      color=np.array([1.0, 1.0, 1.0]))
    return channels, camera, sun


BROKEN = {
    "depth NaN": ("ViewLayer.Depth.Z", np.nan),
    "depth +Inf": ("ViewLayer.Depth.Z", np.inf),
    "depth -Inf": ("ViewLayer.Depth.Z", -np.inf),
    "position NaN": ("ViewLayer.Position.Y", np.nan),
    "normal Inf": ("ViewLayer.Normal.X", np.inf),
    "albedo NaN": ("ViewLayer.DiffCol.G", np.nan),
    "albedo Inf": ("ViewLayer.DiffCol.R", np.inf),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_non_finite_pass_value_drops_only_its_texel(addon, case):
    channels, camera, sun = _synthetic_passes()
    name, value = BROKEN[case]
    channels[name][1, 2] = value
    rsm = capture.rsm_from_passes(channels, "ViewLayer", camera, sun, "CYCLES")
    _assert_finite(rsm)
    assert rsm.texel_count == 19
    np.testing.assert_allclose(rsm.flux_w, np.full((19, 3), 0.5 * 2.0 * 1.0), rtol=1e-6)
    assert 7 not in rsm.pixel_index  # row 1, column 2 of a 5-wide image


def test_eevee_passes_ignore_a_broken_position_and_keep_a_huge_albedo(addon):
    channels, camera, sun = _synthetic_passes()
    channels["ViewLayer.Position.X"][:] = np.nan  # EEVEE rebuilds positions from depth
    channels["ViewLayer.DiffCol.B"][0, 0] = 3e38  # finite in float32: stays finite in float64
    channels["ViewLayer.DiffCol.R"][0, 1] = -1.0  # negative albedo reflects nothing there
    channels["ViewLayer.Normal.Z"][0, 2] = 0.0  # zero-length normal: faces the sun
    rsm = capture.rsm_from_passes(channels, "ViewLayer", camera, sun, "EEVEE")
    _assert_finite(rsm)
    assert rsm.texel_count == 20
    np.testing.assert_allclose(rsm.positions_m[:, 2], 0.0, atol=1e-12)
    assert rsm.flux_w[0, 2] == pytest.approx(6e38, rel=1e-6)
    assert rsm.flux_w[1, 0] == 0.0
    np.testing.assert_allclose(rsm.normals[2], [0.0, 0.0, 1.0])


def test_every_texel_broken_gives_an_empty_map(addon):
    channels, camera, sun = _synthetic_passes()
    channels["ViewLayer.DiffCol.R"][:] = np.nan
    rsm = capture.rsm_from_passes(channels, "ViewLayer", camera, sun, "CYCLES")
    assert rsm.texel_count == 0 and rsm.total_flux_w.tolist() == [0.0, 0.0, 0.0]


# --- materials: what the Diffuse Color pass makes of them -----------------------------------------

def _material(kind):
    material = bpy.data.materials.new(kind)
    if bpy.app.version < (5, 0, 0):  # node trees are always on from 5.0
        material.use_nodes = True
    tree = material.node_tree
    tree.nodes.clear()
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    if kind == "emission":
        shader = tree.nodes.new("ShaderNodeEmission")
        shader.inputs["Strength"].default_value = 10.0
    elif kind in ("transparent", "glass"):
        shader = tree.nodes.new("ShaderNodeBsdfTransparent" if kind == "transparent"
                                else "ShaderNodeBsdfGlass")
    elif kind == "half transparent":
        diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
        diffuse.inputs["Color"].default_value = (0.5, 0.25, 0.1, 1.0)
        shader = tree.nodes.new("ShaderNodeMixShader")
        shader.inputs["Fac"].default_value = 0.5
        tree.links.new(diffuse.outputs[0], shader.inputs[1])
        tree.links.new(tree.nodes.new("ShaderNodeBsdfTransparent").outputs[0], shader.inputs[2])
    else:
        shader = tree.nodes.new("ShaderNodeBsdfPrincipled")
        shader.inputs["Base Color"].default_value = (0.5, 0.25, 0.1, 1.0)
        shader.inputs["Metallic"].default_value = {"metallic": 1.0, "half metallic": 0.5}.get(kind, 0.0)
        if kind == "principled emissive":
            shader.inputs["Emission Color"].default_value = (1.0, 1.0, 1.0, 1.0)
            shader.inputs["Emission Strength"].default_value = 10.0
        if kind == "principled glass":
            shader.inputs["Transmission Weight"].default_value = 1.0
    tree.links.new(shader.outputs[0], output.inputs["Surface"])
    return material


def _pane_over_floor(scene, pane_material=None):
    """A white 4 m floor and a 2 m pane 0.5 m above it, the sun straight down (strength 1)."""
    builders.plane(scene, "Floor", size=4.0, rgb=(0.8, 0.8, 0.8))
    pane = builders.plane(scene, "Pane", size=2.0, location=(0.0, 0.0, 0.5))
    if pane_material is not None:
        pane.data.materials[0] = pane_material
    builders.sun(scene, strength=1.0)
    return pane


def _pane_and_floor_below(rsm):
    """Albedo (flux / footprint) of the texels on the pane, and of the floor texels under it."""
    on_pane = np.abs(rsm.positions_m[:, 2] - 0.5) < 1e-4
    under = (np.abs(rsm.positions_m[:, 2]) < 1e-4) & (np.abs(rsm.positions_m[:, :2]).max(axis=1) < 0.9)
    albedo = rsm.flux_w / rsm.texel_size_m ** 2
    return albedo[on_pane], albedo[under]


PRINCIPLED_DIFFUSE = np.array([0.481, 0.241, 0.096])  # base (0.5, 0.25, 0.1) under its specular
MATERIALS = {
    # kind: (pane albedo or None when the pane reflects nothing, floor under the pane seen?)
    "emission": (None, False),  # no diffuse part: no bounce; it still shades the floor
    "principled emissive": (PRINCIPLED_DIFFUSE, False),  # emission is not reflected light
    "metallic": (None, False),  # metals have no diffuse albedo; glossy bounces are not baked
    "half metallic": (PRINCIPLED_DIFFUSE / 2, False),
    "glass": (None, False),  # glass shades the floor from direct sun in Cycles too
    "principled glass": (None, False),
    "transparent": (None, True),  # sunlight passes: the floor behind is what is lit
    "half transparent": (0.5 * np.array([0.5, 0.25, 0.1]) + 0.5 * 0.8, False),
}


@pytest.mark.parametrize("kind", sorted(MATERIALS))
def test_materials_as_the_diffuse_color_pass_reports_them(empty_scene, kind):
    _pane_over_floor(empty_scene, _material(kind))
    rsm = _capture(empty_scene)
    _assert_finite(rsm)
    pane, under = _pane_and_floor_below(rsm)
    expected_pane, floor_seen = MATERIALS[kind]
    if expected_pane is None:
        assert len(pane) == 0
    else:
        assert len(pane) > 500
        if kind == "half transparent":
            # The pass holds the pane's share and the floor's behind it, sampled once per
            # texel (so per texel it varies), placed on the pane: the first surface at least
            # half opaque. Right on average.
            np.testing.assert_allclose(pane.mean(axis=0), expected_pane, rtol=0.05)
        else:
            np.testing.assert_allclose(pane, np.tile(expected_pane, (len(pane), 1)), atol=2e-3)
    assert (len(under) > 500) == floor_seen
    if floor_seen:
        np.testing.assert_allclose(under, 0.8, rtol=1e-5)


# --- visibility: what renders, and what the sun lights -------------------------------------------

def _into_collection(scene, ob, name):
    collection = bpy.data.collections.new(name)
    scene.collection.children.link(collection)
    scene.collection.objects.unlink(ob)
    collection.objects.link(ob)
    return bpy.context.view_layer.layer_collection.children[name]


def _holdout_collection(scene, pane):
    _into_collection(scene, pane, "Holdout").holdout = True


def _indirect_only_collection(scene, pane):
    _into_collection(scene, pane, "Indirect").indirect_only = True


def _hidden_from_camera(scene, pane):
    pane.visible_camera = False


def _holdout_object(scene, pane):
    pane.is_holdout = True


def _casts_no_shadow(scene, pane):
    pane.visible_shadow = False


VISIBILITY = {
    # In the user's render these still block and reflect sunlight: the RSM sees them.
    "holdout collection": (_holdout_collection, True),
    "indirect-only collection": (_indirect_only_collection, True),
    "hidden from the camera": (_hidden_from_camera, True),
    "holdout object": (_holdout_object, True),
    # Sunlight passes an object that casts no shadow: the RSM sees the floor behind it.
    "casts no shadow": (_casts_no_shadow, False),
}


def _visibility_state(pane):
    layer = bpy.context.view_layer.layer_collection
    return ((pane.visible_camera, pane.visible_shadow, pane.is_holdout),
            sorted((child.name, child.holdout, child.indirect_only, child.exclude)
                   for child in layer.children))


@pytest.mark.parametrize("case", sorted(VISIBILITY))
def test_the_rsm_sees_what_the_sun_lights(empty_scene, case):
    pane = _pane_over_floor(empty_scene)
    setup, pane_seen = VISIBILITY[case]
    setup(empty_scene, pane)
    before = _visibility_state(pane)
    rsm = _capture(empty_scene)
    assert _visibility_state(pane) == before  # the user's settings are back as they were
    on_pane, under = _pane_and_floor_below(rsm)
    assert (len(on_pane) > 500) == pane_seen
    assert (len(under) > 500) == (not pane_seen)


# --- instances, modifiers, degenerate geometry ---------------------------------------------------

def test_instanced_collection_and_array_modifier_are_baked_as_evaluated(empty_scene):
    """An excluded collection instanced twice, and a plane arrayed three times: all of it
    renders, so all of it is captured (sun straight down, each piece 1 m², apart)."""
    props = bpy.data.collections.new("Props")
    empty_scene.collection.children.link(props)
    tile = builders.plane(empty_scene, "Tile", size=1.0, rgb=(0.1, 0.8, 0.1))
    empty_scene.collection.objects.unlink(tile)
    props.objects.link(tile)
    bpy.context.view_layer.layer_collection.children["Props"].exclude = True
    for x in (-3.0, 3.0):
        instancer = bpy.data.objects.new(f"Props at {x}", None)
        instancer.instance_type = "COLLECTION"
        instancer.instance_collection = props
        instancer.location = (x, 3.0, 0.0)
        empty_scene.collection.objects.link(instancer)
    strip = builders.plane(empty_scene, "Strip", size=1.0, location=(-2.0, -2.0, 0.0),
                           rgb=(0.8, 0.1, 0.1))
    array = strip.modifiers.new("Array", "ARRAY")
    array.count = 3
    array.relative_offset_displace = (2.0, 0.0, 0.0)
    builders.sun(empty_scene, strength=1.0)
    bpy.context.view_layer.update()
    rsm = _capture(empty_scene, resolution=128)
    _assert_finite(rsm)
    green = rsm.flux_w[:, 1] > rsm.flux_w[:, 0]
    area = rsm.texel_size_m ** 2
    assert np.sum(green) * area == pytest.approx(2.0, rel=0.05)
    assert np.sum(~green) * area == pytest.approx(3.0, rel=0.05)
    assert sorted(set(np.round(rsm.positions_m[green, 0]).astype(int))) == [-3, 3]
    assert sorted(set(np.round(rsm.positions_m[~green, 0]).astype(int))) == [-2, 0, 2]


def test_zero_area_faces_and_flipped_normals(empty_scene):
    """Degenerate faces render nothing; a face wound the wrong way is turned to the sun."""
    verts = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0),  # a 2 m quad, wound clockwise
             (0, 0, 0.5), (0, 0, 0.5), (0, 0, 0.5),  # three coincident vertices
             (-1, 0, 0.2), (0, 0, 0.2), (1, 0, 0.2)]  # three collinear vertices
    mesh = bpy.data.meshes.new("Degenerate")
    mesh.from_pydata(verts, [], [(0, 3, 2, 1), (4, 5, 6), (7, 8, 9)])
    mesh.materials.append(builders.diffuse_material("Grey", (0.5, 0.5, 0.5)))
    empty_scene.collection.objects.link(bpy.data.objects.new("Degenerate", mesh))
    builders.sun(empty_scene, direction=(0.2, 0.1, -1.0), strength=2.0)
    bpy.context.view_layer.update()
    rsm = _capture(empty_scene)
    _assert_finite(rsm)
    np.testing.assert_allclose(rsm.positions_m[:, 2], 0.0, atol=1e-5)
    np.testing.assert_allclose(rsm.normals, np.tile([0.0, 0.0, 1.0], (rsm.texel_count, 1)),
                               atol=1e-5)
    cos_theta = 1.0 / math.sqrt(1.05)
    np.testing.assert_allclose(rsm.total_flux_w, 0.5 * 2.0 * 4.0 * cos_theta, rtol=0.03)


# --- linked library data --------------------------------------------------------------------------

@pytest.fixture
def library_file(addon, tmp_path):
    """A library .blend with a collection 'Props': a lit plane, one hidden from the camera,
    and a sun named like the local one."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    props = bpy.data.collections.new("Props")
    scene.collection.children.link(props)
    plane = builders.plane(scene, "Linked Floor", size=4.0, rgb=(0.2, 0.4, 0.8))
    pane = builders.plane(scene, "Linked Pane", size=1.0, location=(0.0, 0.0, 0.5),
                          rgb=(0.8, 0.4, 0.2))
    pane.visible_camera = False
    sun = builders.sun(scene, direction=(0.3, 0.0, -1.0), strength=2.0)
    for ob in (plane, pane, sun):
        scene.collection.objects.unlink(ob)
        props.objects.link(ob)
    path = str(tmp_path / "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    return path


def test_linked_collection_bakes_with_its_own_sun(library_file):
    from indirect_spotlights.bake.blender import emit
    from indirect_spotlights.bake.core.settings import BakeSettings
    from indirect_spotlights.bake.blender.pipeline import bake

    scene = bpy.context.scene
    with bpy.data.libraries.load(library_file, link=True) as (source, target):
        target.collections = ["Props"]
    scene.collection.children.link(target.collections[0])
    local_sun = builders.sun(scene, direction=(-0.3, 0.0, -1.0), strength=1.0)  # also "Sun"
    bpy.context.view_layer.update()
    linked_sun = next(ob for ob in bpy.data.objects if ob.library and ob.type == "LIGHT")
    assert linked_sun.name == local_sun.name == "Sun"

    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    lights = emit.generated_lights(scene)
    assert report.lights == len(lights) > 2
    np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-6)
    by_sun = {}
    for ob in lights:
        by_sun.setdefault(ob.indirect_spotlight.sun, []).append(ob)
    assert set(by_sun) == {linked_sun, local_sun}  # each batch tagged with its own lamp
    for figures in report.suns:
        assert figures["texels"] > 1000
    # The linked pane is hidden from the camera but casts shadows: the RSM sees it (linked
    # data can be changed for the render; the change is undone).
    assert any(ob.location.z > 0.45 for ob in lights)
    assert not bpy.data.objects["Linked Pane", library_file].visible_camera
