"""The per-scene decisions' NumPy core: greyness, negligible texels and lights, reach."""

from __future__ import annotations

import numpy as np
import pytest

from indirect_spotlights.bake.core import clustering, colour_need, reach, texel_culling


def test_grey_albedo_under_a_coloured_sun_skips_the_colour_test():
    rng = np.random.default_rng(1)
    brightness = rng.uniform(0.2, 0.8, size=(500, 1))
    warm_sun = np.array([1.0, 0.8, 0.6])
    need = colour_need.colour_need(brightness * warm_sun, warm_sun, color_limit=0.1)
    assert need.greyness < 1e-9 and not need.needed and need.threshold == pytest.approx(0.05)


def test_coloured_albedo_needs_the_colour_test_and_one_percent_of_colour_does_not():
    grey = np.full((990, 3), 0.5)
    red = np.tile([0.8, 0.1, 0.1], (10, 1))
    # 1% of the flux red: below the flux share that decides, still grey.
    assert not colour_need.colour_need(np.vstack([grey, red * 0.5]), np.ones(3), 0.1).needed
    assert colour_need.colour_need(np.vstack([grey[:900], np.tile(red, (9, 1))]),
                                   np.ones(3), 0.1).needed


def test_grey_match_flux_makes_every_chromaticity_equal():
    flux = np.array([[0.2, 0.3, 0.4], [1.0, 0.0, 0.0]])
    grey = colour_need.grey_match_flux(flux)
    np.testing.assert_allclose(grey, [[0.3] * 3, [1 / 3] * 3])


def test_texture_share_tells_a_noise_texture_from_flat_colours():
    rng = np.random.default_rng(2)
    h = w = 32
    pixel = np.arange(h * w)
    up = np.tile([0.0, 0.0, 1.0], (h * w, 1))
    halves = np.where((pixel % w < w // 2)[:, None], [0.8, 0.1, 0.1], [0.6, 0.6, 0.6])
    noise = np.array([0.6, 0.5, 0.4]) * rng.uniform(0.5, 1.0, (h * w, 3))
    flat = colour_need.texture_share(halves, up, pixel, (h, w), 0.1, 0.5)
    textured = colour_need.texture_share(noise, up, pixel, (h, w), 0.1, 0.5)
    assert flat == 0.0 and textured > 0.5


def test_negligible_texels_give_their_flux_to_a_neighbour_and_the_total_is_kept():
    flux = np.array([[1.0] * 3, [0.001] * 3, [1.0] * 3, [0.002] * 3, [1.0] * 3])
    positions = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.5, 0, 0], [0.9, 0, 0], [1.0, 0, 0]])
    drop = texel_culling.negligible_texels(flux)
    assert drop.tolist() == [False, True, False, True, False]
    moved = texel_culling.compensated_flux(flux, positions, drop)
    np.testing.assert_allclose(moved.sum(axis=0), flux.sum(axis=0), rtol=1e-12)
    # Texel 1 goes to texel 0 (0.1 m away, not 0.4 m), texel 3 to texel 4.
    np.testing.assert_allclose(moved[:, 0], [1.001, 0.0, 1.0, 0.0, 1.002])


def test_a_roof_top_lights_nothing_in_the_level_and_a_floor_under_a_ceiling_does():
    corners = np.array([[x, y, z] for x in (0, 4) for y in (0, 4) for z in (0, 3)], float)
    points = np.array([[1.0, 1.0, 3.0], [1.0, 1.0, 0.0]])
    up = np.array([[0.0, 0.0, 1.0]] * 2)
    outside = texel_culling.lights_nothing_in_level(points, up, corners, clearance_m=0.1)
    assert outside.tolist() == [True, False]


def _lights(positions, flux, directions=None):
    positions = np.asarray(positions, float)
    k = len(positions)
    directions = np.tile([0.0, 0.0, 1.0], (k, 1)) if directions is None else directions
    return clustering.AggregateLights(positions, directions, np.asarray(flux, float),
                                      np.ones(k, np.int64), np.full(k, 0.01), np.arange(k),
                                      np.zeros(k))


def test_a_faint_light_among_bright_ones_is_merged_with_its_flux():
    positions = [[0.0, 0, 0], [0.3, 0, 0], [0.6, 0, 0], [5.0, 0, 0]]
    flux = [[1.0] * 3, [0.005] * 3, [1.0] * 3, [0.001] * 3]  # the last is alone: kept
    lights = _lights(positions, flux)
    negligible = reach.negligible_lights(lights, distance_limit_m=1.0, direction_limit=0.1)
    assert negligible.tolist() == [False, True, False, False]
    merged = reach.merge_lights(lights, negligible, 1.0, 0.1, lights.positions_m,
                                lights.directions, lights.flux_w, lights.area_m2)
    assert merged.count == 3
    # It joined its nearest neighbour (0.3 m away on either side; ties to the first).
    np.testing.assert_allclose(merged.flux_w[0], [1.005] * 3)
    np.testing.assert_allclose(merged.flux_w.sum(axis=0), lights.flux_w.sum(axis=0),
                               rtol=1e-12)


def test_a_faint_light_facing_another_way_is_not_merged():
    directions = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    lights = _lights([[0.0, 0, 0], [0.2, 0, 0]], [[1.0] * 3, [0.001] * 3], directions)
    assert not reach.negligible_lights(lights, 1.0, 0.1).any()


def test_a_chain_of_faint_lights_keeps_one_to_merge_into():
    # Each light is under 1% of the next; only those with a strong neighbour go.
    lights = _lights([[0.0, 0, 0], [0.5, 0, 0], [1.0, 0, 0]],
                     [[1e-6] * 3, [1e-3] * 3, [1.0] * 3])
    assert reach.negligible_lights(lights, 0.6, 0.1).tolist() == [False, True, False]


def test_lights_of_two_far_apart_courtyards_do_not_reach_each_other():
    # Two 10 m courtyards 100 m apart, each with 60 ground lights and a 2 m block.
    rng = np.random.default_rng(3)
    ground = np.vstack([np.column_stack([rng.uniform(0, 10, 60) + x, rng.uniform(0, 10, 60),
                                         np.zeros(60)]) for x in (0.0, 100.0)])
    lights = _lights(ground, np.outer(rng.uniform(0.5, 1.0, 120), np.ones(3)))
    blocks = np.array([[x + dx, 4 + dy, dz] for x in (4.0, 104.0) for dx in (0, 2)
                       for dy in (0, 2) for dz in (0, 2)], float)
    receivers = reach.box_receivers(blocks)
    found = reach.light_reach(lights, lights.positions_m, lights.directions, receivers,
                              distance_limit_m=1.0, diagonal_m=110.5)
    assert found.fraction in reach.REACH_FRACTIONS and found.loss <= reach.MAX_LOSS
    assert np.all(found.distance_m >= 1.0)
    assert np.all(found.distance_m <= reach.whole_level_m(110.5))
    assert np.all(found.distance_m < 80.0)  # none reaches the other courtyard
    cut = reach.spot_irradiance_w_m2(receivers, None, lights, found.distance_m)
    full = reach.spot_irradiance_w_m2(receivers, None, lights)
    assert cut.sum() >= 0.98 * full.sum()


def test_lights_in_a_closed_room_reach_its_far_wall():
    # A sunlit patch at one end of a 10 m x 4 m x 3 m room; the room is one box.
    rng = np.random.default_rng(4)
    patch = np.column_stack([rng.uniform(0, 2, 40), rng.uniform(0, 4, 40), np.zeros(40)])
    lights = _lights(patch, np.full((40, 3), 0.5))
    room = np.array([[x, y, z] for x in (0, 10) for y in (0, 4) for z in (0, 3)], float)
    found = reach.light_reach(lights, patch, lights.directions, reach.box_receivers(room),
                              distance_limit_m=1.0, diagonal_m=11.2)
    far_wall_m = 10.0 - patch[:, 0]
    assert np.all(found.distance_m >= far_wall_m)
    # EEVEE's fade keeps the light on the far wall: a reach capped at the diagonal faded it
    # to a third there, and took 10% of the light in the Cornell box's EEVEE render.
    receivers = reach.box_receivers(room)
    cut = reach.spot_irradiance_w_m2(receivers, None, lights, found.distance_m)
    full = reach.spot_irradiance_w_m2(receivers, None, lights)
    assert cut.sum() >= 0.97 * full.sum() and np.all(cut >= 0.9 * full)


def test_box_receivers_lie_on_their_box():
    box = np.array([[x, y, z] for x in (0, 2) for y in (0, 4) for z in (0, 6)], float)
    points = reach.box_receivers(box, inset=0.0)
    assert points.shape == (26, 3)
    assert {tuple(p) for p in points} >= {(0, 0, 0), (2, 4, 6), (1, 2, 0), (1, 2, 6)}


def test_cut_off_irradiance_matches_the_spot_profile_and_the_eevee_fade():
    lights = _lights([[0.0, 0.0, 0.0]], [[np.pi] * 3])  # Phi / pi = 1 W/sr on axis
    point = np.array([[0.0, 0.0, 2.0]])
    down = np.array([[0.0, 0.0, -1.0]])
    assert reach.spot_irradiance_w_m2(point, down, lights)[0] == pytest.approx(0.25)
    faded = reach.spot_irradiance_w_m2(point, down, lights, np.array([4.0]))[0]
    assert faded == pytest.approx(0.25 * (1 - (2 / 4) ** 4) ** 2)
