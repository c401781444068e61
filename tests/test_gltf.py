"""Baked lights through Blender's own glTF exporter (io_scene_gltf2), as KHR_lights_punctual.

The exporter (io_scene_gltf2/blender/exp/lights.py and light_spots.py, the same in 4.2 to 5.x)
writes a spot light of Blender power P W as intensity P / (4 pi) x 683 cd in its default
lighting mode 'SPEC' (P / (4 pi) in 'COMPAT', P in 'RAW'), the colour as it is, the outer cone
as spot_size / 2 and the inner cone as outer x (1 - spot_blend). Our lights have power 4 x
max(flux) and colour flux / max(flux), so a light of flux F W per channel lands with
intensity x colour = 683 F / pi cd: the on-axis intensity of a Lambertian emitter of F W
(683 lm/W). The 180 deg cone becomes outer pi/2, the largest glTF allows, and inner 0.
"""

from __future__ import annotations

import json
import math

import bpy
import numpy as np
import pytest
from mathutils import Quaternion, Vector

import builders
from indirect_spotlights.bake.blender import emit

LUMENS_PER_WATT = 683.0


@pytest.fixture
def baked(empty_scene):
    builders.plane(empty_scene, name="Red", size=2.0, location=(-3.0, 0.0, 0.0),
                   rgb=(0.8, 0.1, 0.1))
    builders.plane(empty_scene, name="Green", size=2.0, location=(3.0, 0.0, 0.0),
                   rgb=(0.1, 0.6, 0.2))
    builders.sun(empty_scene, strength=3.0)
    empty_scene.indirect_spotlights.resolution = 32
    # The two planes light nothing but the sky, so the adaptive mode (the default, judged
    # where the bounce light lands) rightly spends one light on them; the thesis gives each
    # colour its own.
    empty_scene.indirect_spotlights.mode = "thesis"
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    return empty_scene


def _export(tmp_path, **options):
    import addon_utils  # importable once bpy is

    addon_utils.enable("io_scene_gltf2", default_set=True)
    path = tmp_path / "level.gltf"
    result = bpy.ops.export_scene.gltf(filepath=str(path), export_format="GLTF_SEPARATE",
                                       export_lights=True, **options)
    assert result == {"FINISHED"}
    with open(path, encoding="utf-8") as handle:
        return json.load(handle)


def _spots(document):
    """{light name: (light dict, node dict)} for every spot light in a glTF document."""
    lights = document["extensions"]["KHR_lights_punctual"]["lights"]
    found = {}
    for node in document["nodes"]:
        index = node.get("extensions", {}).get("KHR_lights_punctual", {}).get("light")
        if index is not None and lights[index]["type"] == "spot":
            found[lights[index]["name"]] = (lights[index], node)
    return found


def test_lights_export_as_spots_with_intensity_colour_and_cone(baked, tmp_path):
    generated = emit.generated_lights(baked)
    assert len(generated) >= 2
    spots = _spots(_export(tmp_path))
    assert len(spots) == len(generated)
    colours = set()
    for ob in generated:
        light, node = spots[ob.data.name]
        flux_w = np.array(ob.indirect_spotlight.flux_w)
        intensity_cd = light["intensity"] * np.array(light["color"])
        np.testing.assert_allclose(intensity_cd, LUMENS_PER_WATT * flux_w / math.pi, rtol=1e-5)
        assert max(light["color"]) == pytest.approx(1.0)
        assert light["spot"]["outerConeAngle"] == pytest.approx(math.pi / 2)
        assert light["spot"].get("innerConeAngle", 0.0) == pytest.approx(0.0, abs=1e-6)
        assert light["range"] == pytest.approx(ob.data.cutoff_distance, rel=1e-6)
        # glTF spots shine along the node's -Z in a Y-up frame: Blender's (x, y, z) is
        # glTF's (x, z, -y). Bounce lights face up here, Blender +Z, glTF +Y.
        x, y, z, w = node["rotation"]
        aim = Quaternion((w, x, y, z)) @ Vector((0.0, 0.0, -1.0))
        np.testing.assert_allclose(tuple(aim), (0.0, 1.0, 0.0), atol=1e-5)
        colours.add(tuple(np.round(light["color"], 3)))
    assert len(colours) == 2, "the red and the green floor's bounce keep their colours"


def test_lighting_modes_scale_intensity(baked, tmp_path):
    ob = emit.generated_lights(baked)[0]
    peak_flux_w = max(ob.indirect_spotlight.flux_w)
    compat = _spots(_export(tmp_path, export_import_convert_lighting_mode="COMPAT"))
    raw = _spots(_export(tmp_path, export_import_convert_lighting_mode="RAW"))
    assert compat[ob.data.name][0]["intensity"] == pytest.approx(peak_flux_w / math.pi, rel=1e-5)
    assert raw[ob.data.name][0]["intensity"] == pytest.approx(4.0 * peak_flux_w, rel=1e-5)
