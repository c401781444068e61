"""The N-panel in the 3D viewport's sidebar, tab "Indirect"."""

from .panel import VIEW3D_PT_indirect_spotlights

classes = (VIEW3D_PT_indirect_spotlights,)
