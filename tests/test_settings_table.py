"""The panel's settings and the Evaluate dialog are the table's rows (bake/core/setting_table.py):
the same defaults, ranges, choices, labels and tooltips, and a new file's button bakes what
the core bakes by default."""

from __future__ import annotations

import dataclasses

import bpy
import pytest

from indirect_spotlights.bake.core import setting_table
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.properties import IndirectSpotlightsSettings

_POINTERS = {"sun_name": "sun", "volume_name": "volume"}


def _check(rna, entry, name: str) -> None:
    prop = rna.properties[name]
    assert (prop.name, prop.description) == (entry.label, entry.tooltip), name
    if entry.choices:
        assert [item.identifier for item in prop.enum_items] == list(entry.values)
        assert [item.name for item in prop.enum_items] == [c.label for c in entry.choices]
        assert [item.description for item in prop.enum_items] == [
            c.tooltip for c in entry.choices]
        assert prop.default == entry.default
        return
    if prop.type == "POINTER":
        return
    assert prop.default == pytest.approx(entry.default, rel=1e-6), name  # float32
    if entry.low is not None:
        assert prop.hard_min == pytest.approx(entry.low, rel=1e-6), name
    if entry.high is not None:
        assert prop.hard_max == pytest.approx(entry.high, rel=1e-6), name


@pytest.mark.parametrize("entry", setting_table.BAKE, ids=lambda e: e.name)
def test_each_scene_setting_is_its_row(addon, entry):
    _check(IndirectSpotlightsSettings.bl_rna, entry, _POINTERS.get(entry.name, entry.name))


@pytest.mark.parametrize("name", ["image_px", "samples"])
def test_the_evaluate_dialog_offers_the_rows_the_command_offers(addon, name):
    rna = bpy.ops.indirect_spotlights.evaluate.get_rna_type()
    _check(rna, setting_table.setting(name), name)


def test_a_new_file_s_button_bakes_the_core_s_default_settings(empty_scene):
    stored = empty_scene.indirect_spotlights.to_bake_settings()
    default = BakeSettings()
    for field in dataclasses.fields(BakeSettings):
        got, want = getattr(stored, field.name), getattr(default, field.name)
        if field.name == "limits":
            for limit in dataclasses.fields(want):
                assert getattr(got, limit.name) == pytest.approx(getattr(want, limit.name),
                                                                 rel=1e-6)
        elif isinstance(want, float):
            assert got == pytest.approx(want, rel=1e-6), field.name
        else:
            assert got == want, field.name


def test_the_panel_refuses_what_the_core_refuses(empty_scene):
    settings = empty_scene.indirect_spotlights
    settings.resolution = 2  # Blender clamps to the table's range
    settings.error_target = 5.0
    assert settings.resolution == setting_table.setting("resolution").low
    assert settings.error_target == pytest.approx(setting_table.setting("error_target").high)
    settings.to_bake_settings().validated()
    bpy.ops.wm.read_homefile(use_empty=True)
