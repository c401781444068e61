"""Data the add-on stores in .blend files: the scene's bake settings and the tag on each
generated light."""

from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty)

from ..bake.matching import MatchLimits
from ..bake.pipeline import BakeReport, BakeSettings

_DEFAULT_LIMITS = MatchLimits()
_MODE_ITEMS = [("thesis", "Clustered", "Cluster texels into few lights (Orsvärn 2014)"),
               ("texel", "Per Texel", "One light per lit texel: the reference, many lights")]


def _is_sun(_self, ob: bpy.types.Object) -> bool:
    return ob.type == "LIGHT" and ob.data.type == "SUN"


class IndirectSpotlightsSettings(bpy.types.PropertyGroup):
    """Bake settings of a scene, and the last bake's figures."""

    sun: PointerProperty(
        name="Sun", type=bpy.types.Object, poll=_is_sun,
        description="Sun lamp to bake; empty bakes every sun that renders")
    engine: EnumProperty(
        name="Capture Engine",
        items=[("CYCLES", "Cycles", "Exact positions; fast on CPU"),
               ("EEVEE", "EEVEE", "The engine artists preview in; positions from depth")],
        default="CYCLES")
    resolution: IntProperty(
        name="Resolution", default=256, min=8, max=8192, soft_max=2048,
        description="Texels along the longer side of the sun's reflective shadow map")
    mode: EnumProperty(
        name="Mode",
        items=[("thesis", "Clustered", "Cluster texels into few lights (Orsvärn 2014)"),
               ("texel", "Per Texel", "One light per lit texel: the reference, many lights")],
        default="thesis")
    distance_m: FloatProperty(
        name="Distance", default=_DEFAULT_LIMITS.distance_m, min=1e-6, unit="LENGTH",
        description="Texels farther apart than this never share a light (metres)")
    direction: FloatProperty(
        name="Direction", default=_DEFAULT_LIMITS.direction, min=1e-6, max=2.0,
        description="Largest 1 - cos(angle) between normals that share a light")
    color: FloatProperty(
        name="Colour", default=_DEFAULT_LIMITS.color, min=1e-6, max=2.0,
        description="Largest distance between normalised RGB colours that share a light")
    depth_m: FloatProperty(
        name="Plane Depth", default=_DEFAULT_LIMITS.depth_m, min=1e-6, unit="LENGTH",
        description="Largest offset along the normal between texels that share a light "
                    "(metres); keeps surfaces in front of each other apart")
    collection: PointerProperty(
        name="Collection", type=bpy.types.Collection,
        description="Collection that holds the generated lights")
    last_lights: IntProperty(name="Lights", default=0)
    last_texels: IntProperty(name="Texels", default=0)
    last_seconds: FloatProperty(name="Seconds", default=0.0, unit="TIME_ABSOLUTE")
    last_flux_error: FloatProperty(
        name="Flux Error", default=0.0,
        description="Largest relative difference between the lights' and the texels' flux")
    # The last bake's stages and settings, for the next-step cost estimate.
    last_capture_s: FloatProperty(name="Capture Seconds", default=0.0, unit="TIME_ABSOLUTE")
    last_cluster_s: FloatProperty(name="Cluster Seconds", default=0.0, unit="TIME_ABSOLUTE")
    last_emit_s: FloatProperty(name="Emit Seconds", default=0.0, unit="TIME_ABSOLUTE")
    last_resolution: IntProperty(name="Baked Resolution", default=0)
    last_mode: EnumProperty(name="Baked Mode", items=_MODE_ITEMS, default="thesis")
    # The last evaluation (bake/evaluate.py); relative figures, see bake/metrics.py.
    eval_done: BoolProperty(name="Evaluated", default=False)
    eval_error: FloatProperty(
        name="Error", default=0.0,
        description="Relative L1 error (4x4-pixel blocks) of the baked lights rendered with "
                    "Cycles against Cycles' one-bounce ground truth")
    eval_noise: FloatProperty(
        name="Ground-Truth Noise", default=0.0,
        description="The same figure between two ground-truth renders of different seeds")
    eval_energy_ratio: FloatProperty(
        name="Energy Ratio", default=0.0,
        description="Light the camera sees from the baked lights over the ground truth's")
    eval_eevee_error: FloatProperty(
        name="EEVEE Error", default=-1.0,
        description="The error of the lights rendered with EEVEE; negative: not rendered")
    eval_lights: IntProperty(name="Evaluated Lights", default=0)
    eval_resolution: IntProperty(name="Evaluated Resolution", default=0)
    eval_mode: EnumProperty(name="Evaluated Mode", items=_MODE_ITEMS, default="thesis")
    eval_seconds: FloatProperty(name="Evaluation Seconds", default=0.0, unit="TIME_ABSOLUTE")

    def to_bake_settings(self) -> BakeSettings:
        return BakeSettings(
            sun_name=self.sun.name if self.sun else "", engine=self.engine,
            resolution=self.resolution, mode=self.mode,
            limits=MatchLimits(distance_m=self.distance_m, direction=self.direction,
                               color=self.color, depth_m=self.depth_m))

    def store_report(self, report: BakeReport) -> None:
        self.last_lights = report.lights
        self.last_texels = report.texels
        self.last_seconds = report.seconds["total"]
        self.last_flux_error = report.flux_relative_error
        self.last_capture_s = report.seconds["capture"]
        self.last_cluster_s = report.seconds["cluster"]
        self.last_emit_s = report.seconds["emit"]
        self.last_resolution = report.settings["resolution"]
        self.last_mode = report.settings["mode"]

    def store_evaluation(self, evaluation) -> None:
        """Keep an evaluation's headline figures (bake.evaluate.Evaluation) for the panel."""
        baked = evaluation.baked
        self.eval_done = True
        self.eval_error = baked.cycles.error.block_relative_l1
        self.eval_noise = evaluation.truth.noise.block_relative_l1
        self.eval_energy_ratio = baked.cycles.error.energy_ratio
        eevee = baked.eevee.error if baked.eevee is not None else None
        self.eval_eevee_error = eevee.block_relative_l1 if eevee is not None else -1.0
        self.eval_lights = baked.report.lights
        self.eval_resolution = baked.report.settings["resolution"]
        self.eval_mode = baked.report.settings["mode"]
        self.eval_seconds = evaluation.seconds["total"]


class IndirectSpotlightTag(bpy.types.PropertyGroup):
    """Marks a light as generated and keeps the data it was baked from."""

    generated: BoolProperty(name="Generated", default=False)
    sun: PointerProperty(name="Sun", type=bpy.types.Object,
                         description="The sun whose bounce this light carries")
    flux_w: FloatVectorProperty(name="Flux", size=3, subtype="COLOR", soft_max=1.0,
                                description="Baked flux, W per RGB channel")
    texel_count: IntProperty(name="Texels", default=0)
    area_m2: FloatProperty(name="Area", default=0.0, unit="AREA",
                           description="Surface area the light's texels cover, m²")


classes = (IndirectSpotlightsSettings, IndirectSpotlightTag)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.indirect_spotlights = PointerProperty(type=IndirectSpotlightsSettings)
    bpy.types.Object.indirect_spotlight = PointerProperty(type=IndirectSpotlightTag)


def unregister() -> None:
    del bpy.types.Object.indirect_spotlight
    del bpy.types.Scene.indirect_spotlights
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
