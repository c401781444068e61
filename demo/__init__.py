"""Demo and test scenes built with bpy (not part of the installed extension)."""
