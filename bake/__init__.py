"""The bake: capture (bpy), the NumPy core (rsm, matching, spatial, clustering, units) and emission (bpy)."""
