"""Sidebar panel: settings, the bake button and the last bake's figures."""

from __future__ import annotations

import bpy


class VIEW3D_PT_indirect_spotlights(bpy.types.Panel):
    bl_label = "Indirect Spotlights"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Indirect"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.indirect_spotlights

        column = layout.column()
        column.prop(settings, "sun")
        column.prop(settings, "engine")
        column.prop(settings, "resolution")
        column.prop(settings, "mode")

        limits = layout.column(heading="Matching", align=True)
        limits.active = settings.mode == "thesis"
        limits.prop(settings, "distance_m")
        limits.prop(settings, "direction")
        limits.prop(settings, "color")
        limits.prop(settings, "depth_m")

        layout.operator("indirect_spotlights.bake", icon="LIGHT_SPOT")
        row = layout.row()
        row.operator("indirect_spotlights.clear", icon="TRASH")

        box = layout.box()
        count = len(settings.collection.all_objects) if settings.collection else 0
        if settings.last_texels:
            box.label(text=f"Last bake: {settings.last_lights} lights from "
                           f"{settings.last_texels} texels")
            box.label(text=f"{settings.last_seconds:.2f} s, flux error "
                           f"{settings.last_flux_error:.1e}")
            if abs(settings.last_distance_m - settings.distance_m) > 1e-9 * settings.distance_m:
                box.label(text=f"Limits scaled to the level: distance "
                               f"{settings.last_distance_m:.3g} m, depth "
                               f"{settings.last_depth_m:.3g} m")
        box.label(text=f"{count} objects in the generated-light collection")
