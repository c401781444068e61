"""The N-panel in the 3D viewport's sidebar (tab "Indirect") and the light panels."""

from .panel import DATA_PT_indirect_spotlight, DATA_PT_indirect_sun, VIEW3D_PT_indirect_spotlights

classes = (VIEW3D_PT_indirect_spotlights, DATA_PT_indirect_spotlight, DATA_PT_indirect_sun)
