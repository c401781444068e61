"""Data the add-on stores in .blend files: the scene's bake settings and the tag on each
generated light."""

from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, PointerProperty)

from ..bake.matching import MatchLimits
from ..bake.pipeline import BakeReport, BakeSettings

_DEFAULT_LIMITS = MatchLimits()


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
        description="Texels farther apart than this never share a light (metres). The bake "
                    "keeps it between 8 texels and half the level's size, scaling Plane Depth "
                    "with it, so millimetre and kilometre levels stay sensible")
    direction: FloatProperty(
        name="Direction", default=_DEFAULT_LIMITS.direction, min=1e-6, max=2.0,
        description="Largest 1 - cos(angle) between normals that share a light")
    color: FloatProperty(
        name="Colour", default=_DEFAULT_LIMITS.color, min=1e-6, max=2.0,
        description="Largest distance between normalised RGB colours that share a light")
    depth_m: FloatProperty(
        name="Plane Depth", default=_DEFAULT_LIMITS.depth_m, min=1e-6, unit="LENGTH",
        description="Largest offset along the normal between texels that share a light "
                    "(metres); keeps surfaces in front of each other apart. Scaled with "
                    "Distance when the bake clamps that")
    collection: PointerProperty(
        name="Collection", type=bpy.types.Collection,
        description="Collection that holds the generated lights")
    last_lights: IntProperty(name="Lights", default=0)
    last_texels: IntProperty(name="Texels", default=0)
    last_seconds: FloatProperty(name="Seconds", default=0.0, unit="TIME_ABSOLUTE")
    last_distance_m: FloatProperty(
        name="Distance Used", default=0.0, unit="LENGTH",
        description="The distance limit the last bake used (after clamping to the level)")
    last_depth_m: FloatProperty(
        name="Plane Depth Used", default=0.0, unit="LENGTH",
        description="The plane-depth limit the last bake used (after clamping to the level)")
    last_flux_error: FloatProperty(
        name="Flux Error", default=0.0,
        description="Largest relative difference between the lights' and the texels' flux")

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
        used = [sun["limits"] for sun in report.suns if "limits" in sun]
        if used:  # the largest over the suns: each sun's view has its own texel size
            self.last_distance_m = max(limits["distance_m"] for limits in used)
            self.last_depth_m = max(limits["depth_m"] for limits in used)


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
