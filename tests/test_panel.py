"""The sidebar panel drawn through a recording layout: its structure, its words, its tooltips,
its polls, what Clear leaves of a bake, and the light counts it draws from.

RecordingLayout and draw_sidebar are also what benchmarks/panel_draw.py times.
"""

from __future__ import annotations

import json
import re
import types

import bpy
import pytest

import builders
from indirect_spotlights import operators, properties, ui
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.bake.core.decisions import Decision
from indirect_spotlights.bake.core.settings import BakeReport
from indirect_spotlights.ui import panel

SIDEBAR_CHARS = 60
METHOD_WORDS = ("sample", "reflective shadow map", "orsvärn", "thesis", "lambertian",
                "plane depth", "return light", "colour")
"""Words the panel does not use: the method's, and "sample", which a user reads as render
samples; the sun's view is made of texels, as a lightmap is (setting_table's words)."""


class RecordingLayout:
    """Stands in for a UI layout: records prop(), operator() and label() calls, in order,
    and returns itself for row(), column(), box(), split() and the like. With poll=True an
    operator() also runs the operator's poll, as Blender does to grey a button out."""

    def __init__(self, poll: bool = False):
        self.poll = poll
        self.calls: list[tuple] = []  # ("prop", name, text) / ("operator", idname, text,
        #                                properties, enabled) / ("label", text)

    def prop(self, data, name, text=None, **_):
        self.calls.append(("prop", name, text))

    def operator(self, idname, text=None, **_):
        enabled = True
        if self.poll:
            module, name = idname.split(".")
            enabled = getattr(getattr(bpy.ops, module), name).poll()
        properties = types.SimpleNamespace()
        self.calls.append(("operator", idname, text, properties, enabled))
        return properties

    def label(self, text="", **_):
        self.calls.append(("label", text))

    def separator(self, *_, **__):
        pass

    def _nested(self, *_, **__):
        return self

    row = column = box = split = grid_flow = column_flow = _nested

    # What the panel reads back of what it drew.
    def props(self) -> list[str]:
        return [call[1] for call in self.calls if call[0] == "prop"]

    def operators(self) -> list[str]:
        return [call[1] for call in self.calls if call[0] == "operator"]

    def texts(self) -> list[str]:
        """Every text the panel shows: labels, and operators' texts that it sets."""
        return [call[1] if call[0] == "label" else call[2] for call in self.calls
                if call[0] == "label" or (call[0] == "operator" and call[2])]

    def explained(self) -> list[tuple[str, str]]:
        """(text, topic) of the lines with a tooltip."""
        return [(call[2], call[3].topic) for call in self.calls
                if call[0] == "operator" and call[1] == panel.INDIRECT_SPOTLIGHTS_OT_explain.bl_idname]


def draw(panel_class, context=None, poll: bool = False) -> RecordingLayout:
    """The panel's draw() with a stand-in self whose layout records."""
    layout = RecordingLayout(poll)
    panel_class.draw(types.SimpleNamespace(layout=layout), context or bpy.context)
    return layout


def draw_sidebar(context=None, poll: bool = False) -> dict[str, RecordingLayout]:
    """The top panel and every sub-panel, as if all were open, by label."""
    drawn = {"top": draw(panel.VIEW3D_PT_indirect_spotlights, context, poll)}
    for sub in panel.SUB_PANELS:
        drawn[sub.bl_label] = draw(sub, context, poll)
    return drawn


def _all_texts(drawn) -> list[str]:
    return [text for layout in drawn.values() for text in layout.texts()]


def _baked_level(scene):
    builders.small_level(scene)
    builders.sun(scene, direction=(0.3, 0.2, -1.0))
    scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    return scene.indirect_spotlights


def _report(**changes):
    """A bake report as the pipeline writes it, with long decisions and a long sun name."""
    decided = "simulated where the estimated light exceeds the threshold " * 3
    why = ("estimated 14% of the first bounce from the texels' albedo and how enclosed the "
           "lit region is, against one Lambertian light per texel, so it was simulated")
    fields = dict(
        lights=12345, texels=67890, flux_texels_w=[1.0] * 3, flux_lights_w=[1.0] * 3,
        seconds={"total": 12.5, "capture": 5.0, "cluster": 6.0, "emit": 1.5},
        settings={"resolution": 512, "mode": "thesis", "max_bounces": 1},
        suns=[{"sun": "A sun lamp whose name is as long as Blender lets a name be, 63 c",
               "lights": 12345, "estimated_error": 0.273, "estimated_range": [0.068, 0.371]},
              {"sun": "Moon", "texels": 0, "lights": 0, "skipped": "dark"}],
        blender_version="x", estimated_error=0.273, estimated_range=[0.068, 0.371],
        decisions=[Decision("bounce 2", decided, why).as_dict(),
                   Decision("colour test", "thesis's fixed limit", "asked for").as_dict(),
                   Decision("return light", "none", why).as_dict()])
    fields.update(changes)
    return BakeReport(**fields)


def test_the_top_shows_what_the_lights_are_for_the_sun_a_preset_and_the_bake_button(
        empty_scene):
    top = draw(panel.VIEW3D_PT_indirect_spotlights)
    assert top.explained() == []  # nothing baked: no result line
    settings = _baked_level(empty_scene)
    top = draw(panel.VIEW3D_PT_indirect_spotlights)
    assert top.props() == ["light_model", "sun", "volume", "preset", "bounce_intensity",
                           "preview_bounce"]
    assert top.operators()[0] == "indirect_spotlights.bake"
    ((line, topic),) = top.explained()
    lights = len(emit.generated_lights(empty_scene))
    assert re.fullmatch(rf"{lights:,} lights in \d+\.\d s, est\. error \d+–\d+%", line)
    assert topic == "result"
    text = panel.explanation(settings, topic)
    assert "estimated error" in text and "without rendering" in text and "\n" not in text


def test_with_a_camera_the_line_says_the_error_from_its_view_and_the_tooltip_its_range(
        empty_scene):
    builders.camera(empty_scene, location=(0.0, -6.0, 4.0))
    empty_scene.camera.rotation_euler = (0.9, 0.0, 0.0)  # looking down at the level
    settings = _baked_level(empty_scene)
    ((line, topic),) = draw(panel.VIEW3D_PT_indirect_spotlights).explained()
    assert settings.last_camera_error >= 0.0 and settings.last_camera == empty_scene.camera.name
    assert re.fullmatch(r"[\d,]+ lights in \d+\.\d s, (about|under) \d+% error from the camera",
                        line)
    text = panel.explanation(settings, topic)
    assert f"camera '{empty_scene.camera.name}'" in text and "shadows included" in text
    assert re.search(r"The error is (\d+–\d+%|under \d+%)", text)
    suns = [text for text in draw(panel.VIEW3D_PT_indirect_spotlights_results).texts()
            if "from the camera" in text]
    assert len(suns) == len(json.loads(settings.last_suns))  # each sun's row says it too
    for said in (line, text, suns[0]):
        assert not any(word in said.lower() for word in METHOD_WORDS), said


@pytest.mark.parametrize("shown, expected", [([0.09, 0.18], "about 13% error from the camera"),
                                             ([0.0, 0.09], "under 9% error from the camera")])
def test_a_figure_that_is_mostly_noise_only_says_under(empty_scene, shown, expected):
    settings = empty_scene.indirect_spotlights
    settings.store_report(_report(camera_error=0.13, camera_range=shown, camera="Cam"))
    ((line, topic),) = draw(panel.VIEW3D_PT_indirect_spotlights).explained()
    assert line.endswith(expected)
    assert ("noise" in panel.explanation(settings, topic)) == (shown[0] == 0.0)


@pytest.mark.parametrize("changes", [{"mode": "texel"}, {"max_bounces": 2}])
def test_the_estimate_is_left_out_where_it_says_nothing(empty_scene, changes):
    settings = empty_scene.indirect_spotlights
    settings.store_report(_report(settings={"resolution": 64, "mode": "thesis",
                                            "max_bounces": 1} | changes))
    ((line, topic),) = draw(panel.VIEW3D_PT_indirect_spotlights).explained()
    assert re.fullmatch(r"0 lights in 12\.5 s", line)  # the scene holds none of them
    assert "No estimated error" in panel.explanation(settings, topic)
    results = draw(panel.VIEW3D_PT_indirect_spotlights_results)
    assert not any("est." in text for text in results.texts())


def test_every_sub_panel_is_closed_by_default_under_the_top():
    subs = [cls for cls in ui.classes if issubclass(cls, bpy.types.Panel)
            and getattr(cls, "bl_parent_id", "") == "VIEW3D_PT_indirect_spotlights"]
    assert [cls.bl_label for cls in subs] == ["Matching", "Bounces", "Lights", "Results",
                                              "Evaluate"]
    for cls in subs:
        assert cls.bl_options == {"DEFAULT_CLOSED"}
        assert cls.is_registered and cls.bl_category == "Indirect"
    assert panel.VIEW3D_PT_indirect_spotlights.is_registered


def test_the_sub_panels_hold_their_settings(empty_scene):
    drawn = draw_sidebar()
    assert drawn["Matching"].props() == ["resolution", "engine", "distance_m", "direction_deg",
                                         "color", "depth_m"]
    assert drawn["Bounces"].props() == ["max_bounces", "bounce_threshold"]
    lights = drawn["Lights"].props()
    assert {"mode", "light_budget", "shadows", "drop_outside"} <= set(lights)
    assert ("diffuse_only" in lights) == hasattr(empty_scene.indirect_spotlights,
                                                 "diffuse_only")
    assert "error_target" in lights  # adaptive, the default
    empty_scene.indirect_spotlights.mode = "thesis"
    assert "error_target" not in draw(panel.VIEW3D_PT_indirect_spotlights_lights).props()
    assert {"indirect_spotlights.rebake_all", "indirect_spotlights.clear",
            "indirect_spotlights.select"} <= set(drawn["Results"].operators())
    assert drawn["Evaluate"].operators() == ["indirect_spotlights.evaluate"]
    every = [name for layout in drawn.values() for name in layout.props()]
    assert "direction" not in every and len(every) == len(set(every))


def test_no_line_is_longer_than_a_sidebar_holds(empty_scene):
    settings = empty_scene.indirect_spotlights
    settings.store_report(_report())
    settings.last_distance_m, settings.last_depth_m = 123456.789, 12345.6789
    settings.eval_done, settings.eval_lights, settings.eval_resolution = True, 123456, 4096
    settings.eval_eevee_error = 0.5
    settings.light_count, settings.uncut_count = 123456, 123456  # as if counted
    sun = builders.sun(empty_scene, direction=(0.0, 0.0, 1.0), name="S" * 63)
    settings.sun = sun
    bpy.context.view_layer.update()
    drawn = draw_sidebar()
    texts = _all_texts(drawn)
    assert len(texts) > 12  # the figures, decisions, suns, warnings and evaluation
    too_long = [text for text in texts if len(text) > SIDEBAR_CHARS]
    assert too_long == []
    assert any(text.startswith("Sun 'SSS") for text in texts)  # below the horizon, cut


def test_decisions_show_a_short_line_with_the_full_text_as_tooltip(empty_scene):
    settings = empty_scene.indirect_spotlights
    report = _report()
    settings.store_report(report)
    lines = draw(panel.VIEW3D_PT_indirect_spotlights_results).explained()
    assert [topic for _, topic in lines] == ["decision:0", "decision:1", "decision:2"]
    assert lines[0][0].startswith("Bounce 2: simulated where") and lines[0][0].endswith("…")
    assert lines[1][0] == "Color test: fixed limit"
    full = panel.explanation(settings, "decision:0")
    assert full.startswith("Bounce 2: simulated where") and "one light per texel" in full
    properties_stand_in = types.SimpleNamespace(topic="decision:2")
    tooltip = panel.INDIRECT_SPOTLIGHTS_OT_explain.description(bpy.context, properties_stand_in)
    assert tooltip == panel.explanation(settings, "decision:2") and len(tooltip) > 100
    for text in [line for line, _ in lines] + [full, tooltip]:
        assert not any(word in text.lower() for word in METHOD_WORDS), text
    suns = [text for text in draw(panel.VIEW3D_PT_indirect_spotlights_results).texts()
            if "lights" in text and ":" in text]
    assert suns[0].endswith(": 12,345 lights, est. error 7–37%") and suns[1] == "Moon: dark, no lights"


JARGON = ("numpy", "flux", "negligible", "diagonal", "median", "ray casts", "clustering")
"""Words a real bake's decisions used in the panel before issue #37, which a level designer
does not: the panel says them in the designer's words (panel._DESIGNER_WORDS)."""


def test_a_real_bake_s_decisions_read_in_the_designer_s_words(empty_scene):
    settings = _baked_level(empty_scene)
    lines = draw(panel.VIEW3D_PT_indirect_spotlights_results).explained()
    decisions = [(line, topic) for line, topic in lines if topic.startswith("decision:")]
    assert len(decisions) >= 5
    for line, topic in decisions:
        tooltip = panel.explanation(settings, topic)
        assert line[0].isupper() and tooltip[0].isupper(), (line, tooltip)
        for text in (line, tooltip):
            assert not any(word in text.lower() for word in JARGON + METHOD_WORDS), text
    assert any(line.startswith("Light reach: about ") for line, _ in decisions)


def _addon_properties():
    for cls in properties.classes:
        for prop in cls.bl_rna.properties:
            if prop.identifier not in ("rna_type", "name"):  # Blender's own
                yield cls.__name__, prop


def test_every_property_has_a_one_line_tooltip_or_is_hidden():
    missing = [f"{owner}.{prop.identifier}" for owner, prop in _addon_properties()
               if not prop.is_hidden and (not prop.description or "\n" in prop.description)]
    assert missing == []
    items = [f"{owner}.{prop.identifier}.{item.identifier}"
             for owner, prop in _addon_properties() if prop.type == "ENUM" and not prop.is_hidden
             for item in prop.enum_items if not item.description or "\n" in item.description]
    assert items == []
    # The records of the bake are hidden, not described to a user.
    hidden = {prop.identifier for _, prop in _addon_properties() if prop.is_hidden}
    assert {"sources", "last_texels", "last_decisions", "eval_error", "light_count",
            "baked_energy", "bake_id"} <= hidden


def test_every_operator_has_a_one_line_tooltip():
    missing = []
    for cls in operators.classes + tuple(c for c in ui.classes
                                         if issubclass(c, bpy.types.Operator)):
        module, name = cls.bl_idname.split(".")
        description = getattr(getattr(bpy.ops, module), name).get_rna_type().description
        if not description or "\n" in description:
            missing.append(f"{cls.bl_idname}: {description!r}")
    assert missing == []


def test_labels_and_tooltips_use_words_a_level_designer_knows(empty_scene):
    shown = []
    for owner, prop in _addon_properties():
        if not prop.is_hidden:
            shown += [prop.name, prop.description]
            if prop.type == "ENUM":
                shown += [text for item in prop.enum_items
                          for text in (item.name, item.description)]
    settings = empty_scene.indirect_spotlights
    settings.store_report(_report())
    shown += _all_texts(draw_sidebar()) + [panel.explanation(settings, "result")]
    found = [text for text in shown if any(word in text.lower() for word in METHOD_WORDS)]
    assert found == []


def test_direction_is_shown_in_degrees_and_stored_as_the_bake_reads_it(empty_scene):
    settings = empty_scene.indirect_spotlights
    assert settings.direction == pytest.approx(0.1)
    assert settings.direction_deg == pytest.approx(25.842, abs=1e-3)  # acos(0.9)
    settings.direction_deg = 60.0
    assert settings.direction == pytest.approx(0.5, abs=1e-6)
    assert settings.to_bake_settings().limits.direction == pytest.approx(0.5, abs=1e-6)
    assert settings.preset == "CUSTOM"
    settings.direction_deg = 180.0
    assert settings.direction == pytest.approx(2.0)
    settings.preset = "HIGH"
    assert settings.direction == pytest.approx(0.05) and settings.preset == "HIGH"


def test_without_a_sun_bake_is_greyed_out_and_says_why(empty_scene):
    builders.plane(empty_scene)
    bake = bpy.ops.indirect_spotlights.bake
    assert not bake.poll() and not bpy.ops.indirect_spotlights.rebake_all.poll()
    with pytest.raises(RuntimeError, match="no sun lamp: add one"):
        bake()
    top = draw(panel.VIEW3D_PT_indirect_spotlights, poll=True)
    assert [call[4] for call in top.calls if call[0] == "operator"] == [False, False]
    sun = builders.sun(empty_scene)
    assert bake.poll()
    bpy.data.objects.remove(sun)
    bpy.context.view_layer.update()  # the change the panel hears of
    assert not bake.poll()


def test_without_a_camera_evaluate_says_it_needs_one(empty_scene):
    builders.small_level(empty_scene)
    builders.sun(empty_scene)
    assert not bpy.ops.indirect_spotlights.evaluate.poll()
    with pytest.raises(RuntimeError, match="Needs a scene camera"):
        bpy.ops.indirect_spotlights.evaluate()
    builders.camera(empty_scene)
    assert bpy.ops.indirect_spotlights.evaluate.poll()


def test_clear_report_leaves_nothing_of_the_bake_in_the_panel(empty_scene):
    settings = _baked_level(empty_scene)
    settings.eval_done = True
    before = _all_texts(draw_sidebar())
    assert any(" lights in " in text for text in before)
    assert any(text.startswith("Next step") for text in before)
    emit.remove_generated(empty_scene)  # what Clear does, then it calls clear_report
    settings.clear_report()
    drawn = draw_sidebar()
    assert drawn["top"].explained() == [] and drawn["Results"].explained() == []
    assert [text for text in _all_texts(drawn) if re.search(r"\d", text)] == [
        "0 lights, 0 kept or edited"]
    assert settings.last_texels == 0 and settings.last_decisions == "" and not settings.eval_done
    assert settings.light_count == 0 and settings.last_suns == ""


def _truth(scene):
    lights = emit.generated_lights(scene)
    return len(lights), sum(edits.is_protected(ob) for ob in lights)


def test_the_counts_follow_edits_keeps_and_deletions(empty_scene):
    settings = _baked_level(empty_scene)
    lights = sorted(emit.generated_lights(empty_scene), key=lambda ob: ob.name)
    assert len(lights) > 4 and (settings.light_count, settings.kept_count) == (len(lights), 0)
    lights[0].location.x += 0.5  # edited by hand
    bpy.context.view_layer.update()
    assert (settings.light_count, settings.kept_count) == _truth(empty_scene) == (len(lights), 1)
    lights[1].indirect_spotlight.keep = True
    assert settings.kept_count == 2
    lights[3].indirect_spotlight.keep = True
    lights[3].indirect_spotlight.keep = False
    lights[0].indirect_spotlight.keep = True
    lights[0].indirect_spotlight.keep = False  # still edited by hand
    assert settings.kept_count == 2
    lights[2].data.use_custom_distance = False  # an edit, and a warning
    bpy.context.view_layer.update()
    assert (settings.kept_count, settings.uncut_count) == (3, 1)
    bpy.data.objects.remove(lights[1])
    bpy.context.view_layer.update()
    assert (settings.light_count, settings.kept_count) == _truth(empty_scene) == (
        len(lights) - 1, 2)
    assert draw(panel.VIEW3D_PT_indirect_spotlights_results).texts()[0] == (
        f"{len(lights) - 1} lights, 2 kept or edited")


def test_the_sidebar_draws_without_reading_the_lights(empty_scene, monkeypatch):
    _baked_level(empty_scene)
    empty_scene.indirect_spotlights.eval_done = True

    def refuse(*_args, **_kwargs):
        raise AssertionError("the panel read the scene's lights while drawing")

    for name in ("generated_lights", "protected_lights", "is_edited", "is_protected",
                 "kept_by_partner", "edited_settings"):
        monkeypatch.setattr(edits, name, refuse)
        monkeypatch.setattr(emit, name, refuse, raising=False)
        monkeypatch.setattr(panel, name, refuse, raising=False)
    drawn = draw_sidebar(poll=True)
    assert len(_all_texts(drawn)) > 5
