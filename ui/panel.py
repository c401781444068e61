"""Sidebar panel (tab "Indirect") with its sub-panels, and the source data on a generated
light's own panel.

The top holds what a bake needs (what the lights are for, the sun, the bake volume, a quality
preset, the button) and one line on its result; the rest sits in sub-panels, closed until
opened. Drawing reads only
what the scene's settings store: the last bake's figures (store_report) and the light counts
that properties/ keeps up to date when lights change, never the scene's objects, so the panel
draws as fast with 10,000 generated lights as with none (benchmarks/panel_draw.py,
docs/performance.md). Every line fits a sidebar (LABEL_CHARS); a longer text goes into the
line's tooltip (INDIRECT_SPOTLIGHTS_OT_explain), which a click also puts into the Info log.
"""

from __future__ import annotations

import functools
import json
import re

import bpy
from bpy.props import StringProperty

from ..bake.blender.edits import is_edited, kept_by_partner
from ..bake.core.estimate import range_text
from ..bake.core.cost import next_resolution_step
from ..properties import generated_light_of

EEVEE_VISIBLE_LIGHTS = 4096  # EEVEE Next shows at most this many lights at once (4.2 notes)
LABEL_CHARS = 60  # the longest line the panel draws: about what a sidebar shows

# The bake's decisions are written in the method's terms (docs/decisions.md); the panel says
# them in the words of its labels. Longer phrases first: they are replaced in this order.
_PLAIN_WORDS = (
    ("thesis's fixed limit", "fixed limit"), ("the thesis's limits", "the standard limits"),
    ("one Lambertian light per texel", "one light per texel"),
    ("Lambertian", "diffuse"), ("reflective shadow map", "sun's view"), ("RSM", "sun's view"),
    ("return light", "light facing its surface"), ("plane depth", "depth"),
    ("colour", "color"), ("Colour", "Color"), ("neighbour", "neighbor"),
    ("normalised", "normalized"), ("metres", "meters"),
)

CAMERA_TEXT = (
    "The bake lights the view with its lights as they render, shadows included, and "
    "compares that with the sun's bounce gathered there by rays. On 29 of 30 bakes of ten "
    "levels measured, the error rendered against Cycles lay in the range shown. Evaluate "
    "renders it. Shown for Clustered and Adaptive bakes of one bounce")
ESTIMATE_TEXT = (
    "The estimate is how far the lights' light on the level is from one light per texel of "
    "the sun's view, worked out without rendering or shadows; the range shown is where the "
    "error rendered against Cycles lay for that estimate on the levels measured (a lone "
    "figure was off by up to 3.7 times). It is for the level's bounce light as a whole: a "
    "part that gets a small share of it can be much worse (a hall lit through high windows, "
    "seen from inside: 1-11% shown, 36% rendered). Evaluate measures the camera's view. It is "
    "shown for Clustered and Adaptive bakes of one bounce: a Per Texel bake is what it "
    "compares with, and further bounces are not in it")


_DESIGNER_WORDS = (
    # What each decision is about, named for the designer (the heads start with the effect).
    (r"^texels: dropped ([\d,]+) negligible", r"dim texels: \1 left out, their light kept"),
    (r"^negligible lights: merged ([\d,]+) of ([\d,]+)",
     r"weak lights: \1 of \2 merged into a neighbor"),
    (r"^reach: median ([\d.]+) m \(level diagonal ([\d.]+) m\)",
     r"light reach: about \1 m (the level is \2 m across)"),
    (r"^blind lights: ", "lights behind walls: "),
    (r"^clustering: the adaptive lights", "lights: Adaptive"),
    (r"^clustering: the thesis clustering", "lights: Clustered"),
    (r"^light facing its surface: ", "lights facing back: "),
    # The method's terms in the reasons.
    (r" \(NumPy, no shadows\)", " (estimated without shadows)"),
    (r" \(ray casts\)", ""),
    (r"estimated error against one light per texel", "estimated error"),
    (r"the thesis clustering's", "Clustered mode's"),
    (r"\bthe flux of\b", "the light of"), (r"\bflux kept\b", "its light kept"),
    (r"\bof the flux\b", "of their light"), (r"\bthe flux\b", "the light"),
    (r"\bflux\b", "light"),
)
"""Patterns the panel rewrites a decision's line and reason with, after _PLAIN_WORDS: the
CLI and the report keep the method's own words (docs/decisions.md)."""


_DESIGNER_PATTERNS = tuple((re.compile(pattern), word) for pattern, word in _DESIGNER_WORDS)


@functools.lru_cache(maxsize=512)
def plain(text: str) -> str:
    """A bake's text (a decision, a reason) in the panel's words; remembered, since every
    redraw asks for the same few lines again."""
    for method_word, word in _PLAIN_WORDS:
        text = text.replace(method_word, word)
    for pattern, word in _DESIGNER_PATTERNS:
        text = pattern.sub(word, text)
    return text


def fit(text: str, chars: int = LABEL_CHARS) -> str:
    """The text cut to one sidebar line (LABEL_CHARS, or chars), with an ellipsis if it was
    longer."""
    return text if len(text) <= chars else text[:chars - 1].rstrip() + "…"


def estimate_is_shown(settings) -> bool:
    """Whether the panel shows the last bake's estimated error: for a Clustered or Adaptive
    bake of the first bounce only. A Per Texel bake (one light per texel) is what the
    estimate compares with, so it says nothing of it; further bounces' light is not in it."""
    return (settings.last_mode != "texel" and settings.last_max_bounces == 1
            and settings.last_texels > 0)


def camera_text(error: float, shown) -> str:
    """'about 12% error from the camera', or 'under 9% error from the camera' where the
    figure is mostly the truth's noise (shown[0] == 0: seen_error.shown_range)."""
    if shown[0] <= 0.0:
        return f"under {100.0 * shown[1]:.0f}% error from the camera"
    return f"about {100.0 * error:.0f}% error from the camera"


def error_text(settings) -> str:
    """The last bake's error as the panel says it: from the camera's view where the bake
    had one, else the estimate over the level's bounce light."""
    if settings.last_camera_error >= 0.0:
        return camera_text(settings.last_camera_error, settings.last_camera_range)
    return f"est. error {range_text(*settings.last_estimated_range)}"


def result_line(settings) -> str:
    """The top's line on the last bake: lights, time and, where it means something, the
    error; empty before a bake and after Clear."""
    if not settings.last_resolution:
        return ""
    line = f"{settings.light_count:,} lights in {settings.last_seconds:.1f} s"
    if estimate_is_shown(settings):
        line += f", {error_text(settings)}"
    return fit(line)


def warnings(settings) -> list[str]:
    """Problems with the scene's lights or the chosen sun, from the stored counts only."""
    found = []
    if settings.light_count > EEVEE_VISIBLE_LIGHTS:
        found.append(f"{settings.light_count:,} lights: EEVEE shows at most "
                     f"{EEVEE_VISIBLE_LIGHTS:,}")
    sun = settings.sun
    if sun is not None and sun.matrix_world.col[2][2] < 0.0:  # local +Z down: light goes up
        found.append(fit(f"Sun '{sun.name}' is below the horizon"))
    if settings.uncut_count and settings.id_data.eevee.light_threshold > 0.0:
        found.append(fit(f"{settings.uncut_count:,} lights lost their custom distance: "
                         f"EEVEE may cut them"))
    return found


def sun_lines(settings) -> list[str]:
    """One line per sun of the last bake: its lights and, where shown, its estimate."""
    return [line for _, line in sun_rows(settings)]


SUN_BUTTON_CHARS = 12
"""What a sun's row gives its four buttons (select, show, hide, solo) of the line's width."""


def sun_rows(settings) -> list[tuple[str, str]]:
    """(sun name, line) per sun of the last bake: its lights and, where shown, its estimate;
    the name '' where the sun made no lights (its row has no buttons)."""
    rows = []
    for sun in json.loads(settings.last_suns) if settings.last_suns else ():
        if sun["skipped"]:
            rows.append(("", fit(f"{sun['sun']}: {sun['skipped']}, no lights")))
            continue
        text = f"{sun['lights']:,} lights"
        if estimate_is_shown(settings) and sun.get("camera_range") is not None:
            text += f", {_camera_short(sun['camera_range'])}"
        elif estimate_is_shown(settings) and sun.get("estimated_range") is not None:
            text += f", est. error {range_text(*sun['estimated_range'])}"
        room = LABEL_CHARS - SUN_BUTTON_CHARS
        name = fit(sun["sun"])[:max(8, room - len(text) - 2)]
        rows.append((sun["sun"], fit(f"{name}: {text}", room)))
    return rows


def _camera_short(shown) -> str:
    """A sun's error from the camera in its row: '9–16% from the camera', 'under 9% ...'."""
    if shown[0] <= 0.0:
        return f"under {100.0 * shown[1]:.0f}% from the camera"
    return f"{range_text(*shown)} from the camera"


def _sun_row(layout, name: str, line: str) -> None:
    """A sun's line, with select, show, hide and solo for its lights."""
    row = layout.row(align=True)
    row.label(text=line, icon="LIGHT_SUN")
    if not name:
        return
    row.operator("indirect_spotlights.select", text="", icon="RESTRICT_SELECT_OFF").sun = name
    for show, icon in ((True, "HIDE_OFF"), (False, "HIDE_ON")):
        button = row.operator("indirect_spotlights.show", text="", icon=icon)
        button.show, button.sun = show, name
    solo = row.operator("indirect_spotlights.show", text="", icon="SOLO_ON")
    solo.solo, solo.sun = True, name


def decision_lines(settings) -> list[tuple[str, str]]:
    """(short line, full text) per decision of the last bake."""
    heads = settings.last_decision_heads.splitlines()
    full = settings.last_decisions.splitlines()
    return [(fit(_capitalized(plain(head))), plain(text)) for head, text in zip(heads, full)]


def _capitalized(text: str) -> str:
    return text[:1].upper() + text[1:]


def explanation(settings, topic: str) -> str:
    """The long text behind a line of the panel (its tooltip)."""
    kind, _, index = topic.partition(":")
    if kind == "result":
        seconds = (f"Baked in {settings.last_seconds:.2f} s at resolution "
                   f"{settings.last_resolution}; {settings.light_count:,} bounce lights in "
                   f"the scene, {settings.kept_count:,} of them kept or edited")
        if estimate_is_shown(settings) and settings.last_camera_error >= 0.0:
            return f"{seconds}. {_camera_explained(settings)}"
        if estimate_is_shown(settings):
            return (f"{seconds}; estimated error "
                    f"{range_text(*settings.last_estimated_range)} (against one light per "
                    f"texel {settings.last_estimated_error:.1%}). {ESTIMATE_TEXT}")
        return (f"{seconds}. No estimated error: it is worked out for Clustered and "
                f"Adaptive bakes of one bounce only")
    if kind == "decision":
        lines = decision_lines(settings)
        position = int(index) if index.isdigit() else -1
        return _capitalized(lines[position][1]) if 0 <= position < len(lines) else ""
    return ""


def _camera_explained(settings) -> str:
    """The tooltip of the error from the camera: its range and what it is."""
    low, high = settings.last_camera_range
    said = (f"The error is under {high:.0%}: most of what was measured is the check's own "
            f"noise" if low <= 0.0 else f"The error is {range_text(low, high)}")
    return (f"{said}, judged where camera '{settings.last_camera}' looks. {CAMERA_TEXT}")


class INDIRECT_SPOTLIGHTS_OT_explain(bpy.types.Operator):
    bl_idname = "indirect_spotlights.explain"
    bl_label = "Explain"
    bl_description = "The full text of this line; click to put it into the Info log"
    bl_options = {"INTERNAL"}

    topic: StringProperty(name="Topic", options={"HIDDEN", "SKIP_SAVE"},
                          description="Which line of the panel to explain")

    @classmethod
    def description(cls, context, properties):
        text = explanation(context.scene.indirect_spotlights, properties.topic)
        return text or cls.bl_description

    def execute(self, context):
        text = explanation(context.scene.indirect_spotlights, self.topic)
        if text:
            self.report({"INFO"}, text)
        return {"FINISHED"}


def _explained(layout, text: str, topic: str, icon: str = "NONE") -> None:
    """A line of text with a tooltip (a flat button: a label has no tooltip)."""
    layout.operator(INDIRECT_SPOTLIGHTS_OT_explain.bl_idname, text=fit(text), icon=icon,
                    emboss=False).topic = topic


class _Sidebar:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Indirect"


class VIEW3D_PT_indirect_spotlights(_Sidebar, bpy.types.Panel):
    bl_label = "Indirect Spotlights"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.indirect_spotlights
        column = layout.column()
        column.prop(settings, "light_model")
        column.prop(settings, "sun")
        column.prop(settings, "volume")
        column.prop(settings, "preset")
        column.prop(settings, "bounce_intensity")
        row = layout.row(align=True)
        row.operator("indirect_spotlights.bake", icon="LIGHT_SPOT")
        row.operator("indirect_spotlights.live", text="Live", depress=settings.live,
                     icon="PAUSE" if settings.live else "PLAY")
        if settings.live_error:
            layout.label(text=fit(settings.live_error), icon="ERROR")
        line = result_line(settings)
        if line:
            _explained(layout, line, "result", icon="INFO")
        for warning in warnings(settings):
            layout.label(text=warning, icon="ERROR")
        layout.prop(settings, "preview_bounce")


class _SubPanel(_Sidebar):
    bl_parent_id = "VIEW3D_PT_indirect_spotlights"
    bl_options = {"DEFAULT_CLOSED"}


def _split(layout):
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout


class VIEW3D_PT_indirect_spotlights_matching(_SubPanel, bpy.types.Panel):
    bl_label = "Matching"

    def draw(self, context):
        layout, settings = _split(self.layout), context.scene.indirect_spotlights
        column = layout.column()
        column.prop(settings, "resolution")
        column.prop(settings, "engine")
        limits = layout.column(align=True)
        limits.active = settings.mode == "thesis"  # Adaptive splits by error, not limits
        limits.prop(settings, "distance_m")
        limits.prop(settings, "direction_deg")
        limits.prop(settings, "color")
        limits.prop(settings, "depth_m")
        if settings.last_resolution and settings.distance_m > 0.0 and abs(
                settings.last_distance_m - settings.distance_m) > 1e-9 * settings.distance_m:
            layout.label(text=fit(f"Limits scaled to the level: distance "
                                  f"{settings.last_distance_m:.3g} m, depth "
                                  f"{settings.last_depth_m:.3g} m"), icon="INFO")


class VIEW3D_PT_indirect_spotlights_bounces(_SubPanel, bpy.types.Panel):
    bl_label = "Bounces"

    def draw(self, context):
        layout, settings = _split(self.layout), context.scene.indirect_spotlights
        column = layout.column()
        column.prop(settings, "max_bounces")
        row = column.row()
        row.active = settings.max_bounces > 1
        row.prop(settings, "bounce_threshold")


class VIEW3D_PT_indirect_spotlights_lights(_SubPanel, bpy.types.Panel):
    bl_label = "Lights"

    def draw(self, context):
        layout, settings = _split(self.layout), context.scene.indirect_spotlights
        column = layout.column()
        column.prop(settings, "mode")
        if settings.mode == "adaptive":
            column.prop(settings, "error_target")
        column.prop(settings, "light_budget")
        column.prop(settings, "shadows")
        if hasattr(settings, "diffuse_only"):
            column.prop(settings, "diffuse_only")
        column.prop(settings, "drop_outside")


class VIEW3D_PT_indirect_spotlights_results(_SubPanel, bpy.types.Panel):
    bl_label = "Results"

    def draw(self, context):
        layout, settings = _split(self.layout), context.scene.indirect_spotlights
        layout.label(text=f"{settings.light_count:,} lights, {settings.kept_count:,} kept "
                          f"or edited")
        row = layout.row(align=True)
        row.operator("indirect_spotlights.select", text="Select", icon="RESTRICT_SELECT_OFF")
        row.operator("indirect_spotlights.show", text="Show", icon="HIDE_OFF").show = True
        row.operator("indirect_spotlights.show", text="Hide", icon="HIDE_ON").show = False
        row = layout.row(align=True)
        row.operator("indirect_spotlights.rebake_all", icon="FILE_REFRESH")
        row.operator("indirect_spotlights.clear", text="Clear", icon="TRASH")
        suns = sun_rows(settings)
        if suns:
            box = layout.box()
            for name, line in suns:
                _sun_row(box, name, line)
        decisions = decision_lines(settings)
        if decisions:
            box = layout.box()
            for index, (line, _) in enumerate(decisions):
                _explained(box, line, f"decision:{index}")


class VIEW3D_PT_indirect_spotlights_evaluate(_SubPanel, bpy.types.Panel):
    bl_label = "Evaluate"

    def draw(self, context):
        layout, settings = _split(self.layout), context.scene.indirect_spotlights
        layout.operator("indirect_spotlights.evaluate", icon="RENDER_RESULT")
        for line in evaluation_lines(settings):
            layout.label(text=line)


def evaluation_lines(settings) -> list[str]:
    """The panel's text on the last evaluation and on the next step's cost."""
    lines = []
    if settings.eval_done:
        mode = {"texel": "per texel", "adaptive": "adaptive"}.get(settings.eval_mode,
                                                                  "clustered")
        lines.append(f"Evaluated: {settings.eval_lights:,} lights, {mode}, res "
                     f"{settings.eval_resolution}")
        lines.append(f"Off from Cycles' own bounce by {settings.eval_error:.1%} (its noise "
                     f"{settings.eval_noise:.1%})")
        eevee = (f"; in EEVEE off by {settings.eval_eevee_error:.1%}"
                 if settings.eval_eevee_error >= 0.0 else "")
        lines.append(f"{settings.eval_energy_ratio:.0%} of Cycles' bounce light{eevee}")
        lines.append(f"Too bright {settings.eval_hot_blocks:.1%}, too dark "
                     f"{settings.eval_dark_blocks:.1%} of the lit picture")
    if settings.last_texels and settings.last_resolution:
        step = next_resolution_step(settings.last_resolution, settings.last_texels,
                                    settings.last_lights, settings.last_capture_s,
                                    settings.last_cluster_s, settings.last_emit_s,
                                    settings.last_mode)
        lines.append(f"Next step, res {step.resolution}: ~{step.seconds:.1f} s, "
                     f"~{step.lights:,} lights (estimate)")
    return [fit(line) for line in lines]


class _LightDataPanel:
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "data"


class DATA_PT_indirect_spotlight(_LightDataPanel, bpy.types.Panel):
    """On a generated light's Light properties: where it came from, and Keep."""

    bl_label = "Indirect Spotlight"

    @classmethod
    def poll(cls, context):
        ob = context.object
        return ob is not None and ob.type == "LIGHT" and ob.indirect_spotlight.generated

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        ob = context.object
        tag = ob.indirect_spotlight
        layout.prop(tag, "keep")
        if is_edited(ob):
            layout.label(text="Edited by hand: re-bakes keep it", icon="GREASEPENCIL")
        elif not tag.keep and kept_by_partner(
                ob, context.scene, lambda bake_id: generated_light_of(context.scene, bake_id)):
            layout.label(text="Its partner was kept, edited or deleted: re-bakes keep it",
                         icon="LINKED")
        column = layout.column()
        column.enabled = False
        column.prop(tag, "sun")
        column.prop(tag, "flux_w")
        column.prop(tag, "texel_count")
        column.prop(tag, "area_m2")
        column.prop(tag, "bounce")
        column.prop(tag, "returns")
        if tag.partner_id:
            column.prop(tag, "partner_id")


class DATA_PT_indirect_sun(_LightDataPanel, bpy.types.Panel):
    """On a sun's Light properties: its bounce intensity."""

    bl_label = "Indirect Spotlights"

    @classmethod
    def poll(cls, context):
        ob = context.object
        return ob is not None and ob.type == "LIGHT" and ob.data.type == "SUN"

    def draw(self, context):
        self.layout.use_property_split = True
        self.layout.prop(context.object.indirect_sun, "bounce_intensity")


SUB_PANELS = (VIEW3D_PT_indirect_spotlights_matching, VIEW3D_PT_indirect_spotlights_bounces,
              VIEW3D_PT_indirect_spotlights_lights, VIEW3D_PT_indirect_spotlights_results,
              VIEW3D_PT_indirect_spotlights_evaluate)
classes = (INDIRECT_SPOTLIGHTS_OT_explain, VIEW3D_PT_indirect_spotlights, *SUB_PANELS,
           DATA_PT_indirect_spotlight, DATA_PT_indirect_sun)
