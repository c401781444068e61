"""The per-scene decisions of one sun's bake: colour test, texels and reach.

Pure NumPy, no bpy. The solve step calls these around the clustering; each returns what to
simulate and a Decision for the bake report (decisions.py). The maths lives in
colour_need.py, texel_culling.py and reach.py; shadows are decided in shadows.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import colour_need, reach, texel_culling
from .clustering import AggregateLights
from .decisions import Decision
from .matching import MatchLimits
from .rsm import ReflectiveShadowMap

FIXED_EFFECTS = ("colour", "reach", "texels", "return", "cover", "choice", "blind")
"""Effects a bake can be told to do the thesis's fixed way instead of deciding them:
colour (the fixed colour limit: no grey skip, no texture smoothing), reach (every light
reaches the level's diagonal, none merged), texels (every lit texel is clustered), return
(no return lights, returning.py; only the adaptive mode makes them), cover (area lights keep
their whole rectangle where geometry covers part of it, covered.py), choice (an adaptive bake
ships its own lights without weighing the thesis clustering of the same capture, solve.py),
blind (an adaptive bake keeps clusters whose light cannot see most of their texels, unblind.py).
Not a user setting: a bake is given them in BakeSettings.fixed_effects (Live's drafts, and
the benchmarks and tests that measure what each decision is worth)."""
def colour_match_flux(rsm: ReflectiveShadowMap, sun_color, limits: MatchLimits,
                      color_range: float, smoothed) -> tuple[np.ndarray, Decision]:
    """The flux the colour test compares and the decision: grey albedo skips the test,
    a textured map gets the texture-smoothed flux that `smoothed()` returns, flat colours
    the texels' own flux. sun_color : (3,) the sun lamp's colour; color_range : the
    smoothing's colour range."""
    need = colour_need.colour_need(rsm.flux_w, np.asarray(sun_color, dtype=np.float64),
                                   limits.color)
    figures = {"greyness": round(need.greyness, 4), "grey_threshold": need.threshold,
               "color_limit": limits.color, "sun": rsm.sun_name}
    if not need.needed:
        return colour_need.grey_match_flux(rsm.flux_w), Decision(
            "colour test", "skipped",
            f"the lit albedo is grey: {colour_need.GREY_FLUX_SHARE:.0%} of the flux within "
            f"{need.greyness:.3f} of neutral, below {need.threshold:.3f} (half the colour "
            "limit), so no two texels can fail the test", figures)
    textured = (colour_need.texture_share(rsm.flux_w, rsm.normals, rsm.pixel_index,
                                          rsm.image_shape, limits.color, color_range)
                if rsm.pixel_index is not None else 0.0)
    figures |= {"texture_share": round(textured, 4),
                "textured_threshold": colour_need.TEXTURED_SHARE}
    if textured > colour_need.TEXTURED_SHARE:
        return smoothed(), Decision(
            "colour test", "texture-smoothed",
            f"{textured:.0%} of neighbouring texels vary in colour (a texture): each texel's "
            "colour is averaged with similar neighbours so the texture does not multiply "
            "the lights", figures)
    return rsm.flux_w, Decision(
        "colour test", "thesis's fixed limit",
        f"coloured ({need.greyness:.3f} from neutral) but flat: {textured:.1%} of "
        f"neighbouring texels vary in colour, under {colour_need.TEXTURED_SHARE:.0%}", figures)


def fixed_colour_decision(limits: MatchLimits, sun_name: str) -> Decision:
    return Decision("colour test", "thesis's fixed limit",
                    "asked for (fixed colour): every texel's own colour is compared",
                    {"color_limit": limits.color, "sun": sun_name})


def cull_texels(rsm: ReflectiveShadowMap, corners_m: np.ndarray, limits: MatchLimits,
                drop_outside: bool, negligible: bool = True
                ) -> tuple[ReflectiveShadowMap, list[Decision]]:
    """The map without negligible texels (with `negligible`; their flux moved to kept
    neighbours) and, with drop_outside, without texels that can light nothing inside the
    level.
    corners_m : (c, 3) world bounding-box corners of every rendering object."""
    decisions = []
    total = rsm.total_flux_w.sum()
    share = lambda flux: float(flux.sum() / total) if total > 0 else 0.0  # noqa: E731
    if drop_outside:
        outside = texel_culling.lights_nothing_in_level(
            rsm.positions_m - rsm.origin_m, rsm.normals, corners_m - rsm.origin_m,
            clearance_m=max(limits.depth_m, 2.0 * rsm.texel_size_m))
        if outside.all():
            outside[:] = False  # a level of one flat face: keep it rather than bake nothing
        decisions.append(Decision(
            "texels outside", f"dropped {int(outside.sum())} of {rsm.texel_count}",
            "asked for (drop outside): their light leaves the level, no bounding box lies in "
            "front of them", {"dropped_texels": int(outside.sum()),
                              "dropped_flux_share": round(share(rsm.flux_w[outside]), 5),
                              "sun": rsm.sun_name}))
        rsm = rsm.without(outside)
    if not negligible:
        return rsm, decisions
    negligible = texel_culling.negligible_texels(rsm.flux_w)
    moved = share(rsm.flux_w[negligible])
    if negligible.any() and not negligible.all():
        flux = texel_culling.compensated_flux(rsm.flux_w, rsm.positions_m - rsm.origin_m,
                                              negligible, rsm.pixel_index)
        rsm = dataclasses.replace(rsm, flux_w=flux).without(negligible)
    else:
        negligible[:] = False
    decisions.append(Decision(
        "texels", f"dropped {int(negligible.sum())} negligible",
        f"texels below {texel_culling.NEGLIGIBLE_TEXEL_SHARE:.0%} of the mean texel flux are "
        "not clustered; their flux goes to the nearest kept neighbour",
        {"dropped_texels": int(negligible.sum()), "moved_flux_share": round(moved, 6),
         "threshold_share_of_mean": texel_culling.NEGLIGIBLE_TEXEL_SHARE,
         "sun": rsm.sun_name}))
    return rsm, decisions


def decide_reach(lights: AggregateLights, local_m: np.ndarray, normals: np.ndarray,
                 flux_w: np.ndarray, area_m2: np.ndarray, corners_m: np.ndarray,
                 limits: MatchLimits, diagonal_m: float, sun_name: str
                 ) -> tuple[AggregateLights, np.ndarray, list[Decision]]:
    """Merge negligible lights, then give each light its reach. Lights, texel arrays and corners_m (8 b, 3), the
    rendering objects' bounding-box corners, in the map's local frame.
    Returns (lights, custom distance (k,) m, decisions)."""
    lights, merged = _merge_negligible(lights, local_m, normals, flux_w, area_m2, limits,
                                       sun_name)
    decisions = [merged]
    found = reach.light_reach(lights, local_m, normals, reach.box_receivers(corners_m),
                              limits.distance_m, diagonal_m)
    decisions.append(_distance_decision(found, diagonal_m, sun_name))
    return lights, found.distance_m, decisions


def _merge_negligible(lights: AggregateLights, local_m: np.ndarray, normals: np.ndarray,
                      flux_w: np.ndarray, area_m2: np.ndarray, limits: MatchLimits,
                      sun_name: str) -> tuple[AggregateLights, Decision]:
    negligible = reach.negligible_lights(lights, limits.distance_m, limits.direction)
    before = lights.count
    merged_share = (float(lights.flux_w[negligible].sum() / lights.flux_w.sum())
                    if lights.flux_w.sum() > 0 else 0.0)
    lights = reach.merge_lights(lights, negligible, limits.distance_m, limits.direction,
                                local_m, normals, flux_w, area_m2)
    merged = before - lights.count
    decision = Decision(
        "negligible lights", f"merged {merged} of {before}",
        f"a light with less than {reach.NEGLIGIBLE_SHARE:.0%} of the flux of its neighbours "
        f"(within {limits.distance_m:.2f} m, facing its way) joins the nearest, flux kept",
        {"merged_lights": merged, "merged_flux_share": round(merged_share, 5),
         "sun": sun_name})
    return lights, decision


def _distance_decision(found: reach.Reach, diagonal_m: float, sun_name: str) -> Decision:
    distance = found.distance_m
    if found.fraction > 0.0:
        why = (f"each light reaches {reach.FADE_MARGIN:g}x as far as the farthest surface "
               f"where it gives {found.fraction:.2%} of the bounce light there; estimated "
               f"loss {found.loss:.1%} of the light on the level's surfaces")
    else:
        why = (f"no fraction of the local level kept the estimated loss under "
               f"{reach.MAX_LOSS:.0%}: every light reaches {reach.FADE_MARGIN:g}x the level's "
               "diagonal")
    return Decision(
        "reach", f"median {np.median(distance):.3g} m (level diagonal {diagonal_m:.3g} m)"
        if len(distance) else "no lights", why,
        {"fraction_of_local_level": found.fraction, "estimated_loss": round(found.loss, 5),
         "receivers": found.receivers,
         "min_m": float(distance.min()) if len(distance) else 0.0,
         "median_m": float(np.median(distance)) if len(distance) else 0.0,
         "max_m": float(distance.max()) if len(distance) else 0.0,
         "diagonal_m": diagonal_m, "sun": sun_name})
