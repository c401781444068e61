"""What a sun's captured texels go through before they are clustered (NumPy, no bpy).

In order: texels outside what is framed (the bake volume, or strays left out of the frame)
go; a view that holds few lit texels for its resolution is warned of; the matching limits
are scaled to the level (matching.limits_for_level); texels whose surface a kept, edited or
deleted light owns are left to it (ownership.unclaimed); negligible texels, and with Drop
Outside those that light nothing inside, go (scene_decisions.cull_texels).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import framing, ownership, scene_decisions
from .matching import MatchLimits, limits_for_level
from .rsm import ReflectiveShadowMap
from .settings import BakeSettings


@dataclass
class Prepared:
    """rsm : the texels to cluster; limits : the matching limits for them; claimed : how many
    texels the previous bake's owned lights kept; decisions : what was decided (dicts)."""

    rsm: ReflectiveShadowMap
    limits: MatchLimits
    claimed: int
    decisions: list


def prepared(rsm: ReflectiveShadowMap, settings: BakeSettings, framed: framing.Framing,
             previous: ownership.Sources | None, corners_m, sun_name: str) -> Prepared:
    """The captured rsm made ready for the solve. previous : the sources of this sun's
    previous bake (edits.previous_sources), None for none; corners_m : (c, 3) m the level's
    bounding corners."""
    decisions = []
    if framed.volume is not None or framed.left_out:
        rsm = rsm.without(framed.outside(rsm.positions_m, rsm.texel_size_m))
    coarse = framing.few_texels_decision(rsm.texel_count, settings.resolution, sun_name,
                                         framed.farthest)
    decisions += [coarse.as_dict()] if coarse else []
    limits = limits_for_level(settings.limits, rsm.texel_size_m, rsm.level_size_m)
    rsm, claimed = ownership.unclaimed(rsm, previous, limits, rsm.texel_size_m)
    if not settings.is_fixed("texels") or settings.drop_outside:
        rsm, culled = scene_decisions.cull_texels(
            rsm, corners_m, limits, settings.drop_outside,
            negligible=not settings.is_fixed("texels"))
        decisions += [decision.as_dict() for decision in culled]
    return Prepared(rsm, limits, claimed, decisions)
