"""What the next step up in quality would cost: a quick estimate from the last bake. No bpy.

Doubling the RSM resolution quarters each texel's footprint, so a bake sees about four times
the texels. Capture (one render of res x res texels plus reading it back) and clustering
(every texel is tested against the samplers near it, and each sampler's neighbourhood holds
four times the texels) both grow about linearly with the texel count. Emission grows with
the light count: one light per texel in texel mode (x4); in thesis mode the clusters follow
the matching limits, which do not change with the resolution, so the count stays about the
same. docs/accuracy.md has how well this held over a sweep of resolutions.
"""

from __future__ import annotations

from dataclasses import dataclass

TEXEL_GROWTH_PER_DOUBLING = 4.0


@dataclass(frozen=True)
class NextStep:
    """An estimated bake: resolution (texels on the RSM's long side), texels, lights, and
    seconds (capture + cluster + emit)."""

    resolution: int
    texels: int
    lights: int
    seconds: float


def next_resolution_step(resolution: int, texels: int, lights: int, capture_s: float,
                         cluster_s: float, emit_s: float, mode: str) -> NextStep:
    """Estimate a bake at twice `resolution` from a finished bake's figures (seconds)."""
    if resolution < 1 or texels < 0 or lights < 0:
        raise ValueError("a finished bake has a positive resolution and non-negative counts")
    growth = TEXEL_GROWTH_PER_DOUBLING
    light_growth = growth if mode == "texel" else 1.0
    return NextStep(resolution=2 * resolution, texels=round(growth * texels),
                    lights=round(light_growth * lights),
                    seconds=growth * (capture_s + cluster_s) + light_growth * emit_s)
