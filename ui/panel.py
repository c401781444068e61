"""Sidebar panel: settings, the bake button and the last bake's figures."""

from __future__ import annotations

import bpy

from ..bake.cost import next_resolution_step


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
        box.label(text=f"{count} objects in the generated-light collection")
        for line in evaluation_lines(settings):
            box.label(text=line)
        layout.operator("indirect_spotlights.evaluate", icon="RENDER_RESULT")


def evaluation_lines(settings) -> list[str]:
    """The panel's text on the last evaluation and on the next step's cost."""
    lines = []
    if settings.eval_done:
        mode = "per texel" if settings.eval_mode == "texel" else "clustered"
        lines.append(f"Evaluated ({settings.eval_lights} lights, {mode}, "
                     f"res {settings.eval_resolution}):")
        lines.append(f"error {settings.eval_error:.1%}, ground-truth noise "
                     f"{settings.eval_noise:.1%}")
        eevee = (f", EEVEE {settings.eval_eevee_error:.1%}"
                 if settings.eval_eevee_error >= 0.0 else "")
        lines.append(f"energy {settings.eval_energy_ratio:.2f}{eevee}")
    if settings.last_texels and settings.last_resolution:
        step = next_resolution_step(settings.last_resolution, settings.last_texels,
                                    settings.last_lights, settings.last_capture_s,
                                    settings.last_cluster_s, settings.last_emit_s,
                                    settings.last_mode)
        lines.append(f"Next step, res {step.resolution}: ~{step.texels} texels, "
                     f"~{step.seconds:.1f} s (estimate)")
    return lines
