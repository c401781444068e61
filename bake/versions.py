"""What differs between the Blender versions we support (4.2 LTS to 5.x), in one place."""

from __future__ import annotations

EEVEE_IDS = ("BLENDER_EEVEE_NEXT", "BLENDER_EEVEE")


def eevee_engine_id(version: tuple[int, int, int]) -> str:
    """EEVEE's render engine id: 'BLENDER_EEVEE_NEXT' in 4.2-4.5, 'BLENDER_EEVEE' from 5.0."""
    return "BLENDER_EEVEE" if version >= (5, 0, 0) else "BLENDER_EEVEE_NEXT"


# Render-pass names as they appear in multilayer EXR channel names. Blender 5.x headers spell
# some passes out ("Diffuse Color"); 4.x uses the short names.
PASS_NAMES = {
    "position": ("Position",),
    "normal": ("Normal",),
    "diffuse_color": ("DiffCol", "Diffuse Color"),
    "depth": ("Depth",),
    "diffuse_direct": ("DiffDir", "Diffuse Direct"),
    "diffuse_indirect": ("DiffInd", "Diffuse Indirect"),
    "combined": ("Combined",),
}
