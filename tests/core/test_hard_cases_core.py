"""Hard cases of the NumPy core (no bpy): scale-aware limits, texture smoothing for the colour
test, degenerate and extreme input. Every case checks finite output, conserved flux and a
sensible light count."""

import numpy as np
import pytest

from indirect_spotlights.bake.core import matching, rsm
from indirect_spotlights.bake.core.clustering import cluster
from indirect_spotlights.bake.core.matching import MatchLimits, limits_for_level

from test_clustering import combine, patch

UP = np.array([0.0, 0.0, 1.0])


def assert_sound(lights, flux, n_max):
    """Finite lights, flux conserved per channel, 1..n_max lights."""
    for name in ("positions_m", "directions", "flux_w", "area_m2"):
        assert np.all(np.isfinite(getattr(lights, name))), name
    np.testing.assert_allclose(lights.flux_w.sum(axis=0), flux.sum(axis=0), rtol=1e-12)
    assert 1 <= lights.count <= n_max


# --- limits at any scale --------------------------------------------------------------------------

def test_thesis_limits_are_kept_for_ordinary_levels():
    limits = MatchLimits()
    # The thesis's 12 m scene at 128 texels, a 30 m level at 256, the Cornell box (2.6 m).
    for texel_m, level_m in ((12.0 / 128, 12.0), (30.0 / 256, 30.0), (2.6 / 256, 2.6)):
        assert limits_for_level(limits, texel_m, level_m) is limits


def test_kilometre_level_gets_a_distance_of_eight_texels():
    # 1 km at 256 texels: 3.9 m texels; 1 m would make every texel its own light.
    texel_m = 1000.0 / 256
    used = limits_for_level(MatchLimits(), texel_m, 1000.0)
    assert used.distance_m == pytest.approx(matching.MIN_DISTANCE_TEXELS * texel_m)
    assert used.depth_m == pytest.approx(used.distance_m * 0.1)  # the thesis's 1 : 0.1 kept
    assert (used.direction, used.color) == (0.1, 0.1)


def test_millimetre_model_gets_half_its_size():
    # A 12 mm model at 256 texels: 1 m would merge every wall facing one way.
    used = limits_for_level(MatchLimits(), 0.012 / 256, 0.012)
    assert used.distance_m == pytest.approx(0.006)
    assert used.depth_m == pytest.approx(0.0006)


def test_texel_minimum_wins_when_the_bounds_cross():
    # 8 texels across a level: the minimum (a whole level) beats half the level.
    used = limits_for_level(MatchLimits(), 1.0, 8.0)
    assert used.distance_m == pytest.approx(8.0)


@pytest.mark.parametrize("texel, level", [(0.0, 1.0), (1.0, 0.0), (np.nan, 1.0), (1.0, np.inf)])
def test_limits_for_level_rejects_bad_sizes(texel, level):
    with pytest.raises(ValueError):
        limits_for_level(MatchLimits(), texel, level)


def _plane_scene(scale):
    """A floor, a wall and a red patch, 12 m across at scale 1, jittered (no exact ties)."""
    rng = np.random.default_rng(5)
    spacing = 0.12
    floor = patch([0, 0, 0], [1, 0, 0], [0, 1, 0], 12.0, 12.0, spacing, UP, [0.6, 0.6, 0.6],
                  rng, 0.3)
    wall = patch([0, 0, 0.01], [0, 1, 0], [0, 0, 1], 12.0, 4.0, spacing, [1, 0, 0],
                 [0.2, 0.6, 0.2], rng, 0.3)
    red = patch([4, 4, 0.3], [1, 0, 0], [0, 1, 0], 2.0, 2.0, spacing, UP, [0.9, 0.1, 0.1],
                rng, 0.3)
    positions, normals, flux, area = combine(floor, wall, red)
    return positions * scale, normals, flux, area * scale ** 2, spacing * scale, 12.0 * scale


@pytest.mark.parametrize("scales", [(2.0 ** -10, 2.0 ** -14), (2.0 ** 7, 2.0 ** 12)],
                         ids=["millimetre (half the level)", "kilometre (eight texels)"])
def test_clamped_limits_give_the_same_lights_at_any_scale(scales):
    """A model scaled by powers of two (exact in floating point) whose limits are clamped at
    both scales bakes the same clusters, scaled: 12 mm and 0.7 mm models alike, 1.5 km and
    49 km levels alike."""
    lights = []
    for scale in scales:
        positions, normals, flux, area, texel_m, level_m = _plane_scene(scale)
        limits = limits_for_level(MatchLimits(), texel_m, level_m)
        assert limits.distance_m != 1.0
        lights.append(cluster(positions, normals, flux, area, limits=limits))
        assert_sound(lights[-1], flux, len(positions) // 20)
    np.testing.assert_array_equal(lights[0].labels, lights[1].labels)
    ratio = scales[1] / scales[0]
    np.testing.assert_allclose(lights[1].positions_m, lights[0].positions_m * ratio,
                               rtol=1e-12, atol=0)


def test_millimetre_and_kilometre_light_counts_stay_sensible():
    """Metre limits used as they are: a millimetre model collapses to a light per wall and
    colour, a kilometre level to a light per texel. Clamped, both stay in between."""
    counts = {}
    for scale in (1e-3, 1.0, 1e3):
        positions, normals, flux, area, texel_m, level_m = _plane_scene(scale)
        fixed = cluster(positions, normals, flux, area).count
        used = limits_for_level(MatchLimits(), texel_m, level_m)
        clamped = cluster(positions, normals, flux, area, limits=used)
        assert_sound(clamped, flux, len(positions))
        counts[scale] = (fixed, clamped.count)
    n = len(_plane_scene(1.0)[0])
    assert counts[1e-3][0] <= 3 and counts[1e3][0] == n  # the failure the clamp prevents
    assert counts[1.0][0] == counts[1.0][1]  # a 12 m level is left alone
    assert 5 <= counts[1e-3][1] <= counts[1.0][1]
    assert counts[1.0][1] <= counts[1e3][1] <= n // 20


# --- texture smoothing for the colour test --------------------------------------------------------

def _image_texels(h, w, colour_of):
    """Every texel of an h x w image on a floor, 0.1 m apart; colour_of(rows, cols) -> (n, 3)."""
    rows, cols = np.divmod(np.arange(h * w), w)
    positions = np.column_stack([cols * 0.1, -rows * 0.1, np.zeros(h * w)])
    normals = np.tile(UP, (h * w, 1))
    return positions, normals, colour_of(rows, cols), np.arange(h * w)


def test_smoothing_averages_continuous_texture_variation():
    rng = np.random.default_rng(0)
    base = np.array([0.6, 0.5, 0.4])
    _, normals, flux, index = _image_texels(64, 64, lambda r, c: base * rng.uniform(
        0.7, 1.3, size=(len(r), 3)))
    smoothed = rsm.texture_smoothed_flux(flux, normals, index, (64, 64), 6, 0.5)
    spread = np.std(matching.chromaticity(flux), axis=0).max()
    assert np.std(matching.chromaticity(smoothed), axis=0).max() < spread / 3


def test_smoothing_keeps_distinct_colours_apart():
    red, green = np.array([0.8, 0.1, 0.1]), np.array([0.1, 0.8, 0.1])
    _, normals, flux, index = _image_texels(
        32, 32, lambda r, c: np.where((c < 16)[:, None], red, green))
    smoothed = rsm.texture_smoothed_flux(flux, normals, index, (32, 32), 8, 0.5)
    np.testing.assert_allclose(smoothed, flux, rtol=1e-6)  # single precision inside


def test_smoothing_does_not_mix_a_floor_and_a_wall():
    # Same image, left half a floor (normal +z), right half a wall (+x), one colour each but
    # close enough in colour to mix if they faced the same way.
    normals = np.where((np.arange(32 * 32) % 32 < 16)[:, None], UP, [1.0, 0.0, 0.0])
    flux = np.where((np.arange(32 * 32) % 32 < 16)[:, None], [0.6, 0.5, 0.4], [0.5, 0.5, 0.5])
    smoothed = rsm.texture_smoothed_flux(flux, normals, np.arange(32 * 32), (32, 32), 8, 0.5)
    np.testing.assert_allclose(smoothed, flux, rtol=1e-6)  # single precision inside


def test_smoothing_with_holes_radius_zero_and_an_image_edge():
    flux = np.array([[1.0, 2.0, 3.0], [3.0, 2.0, 1.0], [1.0, 1.0, 1.0]])
    normals = np.tile(UP, (3, 1))
    index = np.array([0, 2, 8])  # corners of a 3 x 3 image, mostly empty
    np.testing.assert_array_equal(rsm.texture_smoothed_flux(flux, normals, index, (3, 3), 0, 0.5),
                                  flux)
    out = rsm.texture_smoothed_flux(flux, normals, index, (3, 3), 1000, 2.0)
    assert out.shape == (3, 3) and np.all(np.isfinite(out))


def test_noise_textured_floor_does_not_explode_the_light_count():
    """The thesis's colour test on a noise-like texture: hundreds of lights where a plain
    floor has a few; with the smoothed colour the count is back near the plain floor's."""
    rng = np.random.default_rng(1)
    h = w = 120  # 12 m x 12 m, 0.1 m texels
    base = np.array([0.6, 0.5, 0.4])
    positions, normals, plain, index = _image_texels(h, w, lambda r, c: np.tile(base, (len(r), 1)))
    noisy = plain * rng.uniform(0.6, 1.4, size=plain.shape)
    area = np.full(len(positions), 0.01)
    plain_count = cluster(positions, normals, plain, area).count
    raw = cluster(positions, normals, noisy, area)
    radius = round(0.25 * 1.0 / 0.1)
    smoothed = rsm.texture_smoothed_flux(noisy, normals, index, (h, w), radius, 0.5)
    labels = cluster(positions, normals, smoothed, area).labels
    from indirect_spotlights.bake.core.clustering import aggregate
    lights = aggregate(labels, positions, normals, noisy, area)
    assert_sound(lights, noisy, 2 * plain_count)
    assert raw.count > 5 * plain_count


# --- degenerate and extreme input -----------------------------------------------------------------

def test_black_and_fully_saturated_texels():
    """The thesis's colour test divides by the colour's length: black must not give NaN, and
    pure primaries must not match each other."""
    positions = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0], [0.4, 0, 0]])
    flux = np.array([[0.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.0, 0, 0]])
    lights = cluster(positions, np.tile(UP, (5, 1)), flux, np.full(5, 0.01))
    assert_sound(lights, flux, 5)
    assert lights.count == 4  # red, green, blue apart; the two black texels together
    assert lights.labels[0] == lights.labels[4]


def test_double_sided_thin_wall_sides_never_merge():
    """Two sides of a 1 cm wall, normals opposite, lit the same: the direction test parts them."""
    rng = np.random.default_rng(3)
    front = patch([0, 0, 0], [0, 1, 0], [0, 0, 1], 3.0, 3.0, 0.1, [1, 0, 0], [0.5] * 3, rng, 0.2)
    back = patch([-0.01, 0, 0], [0, 1, 0], [0, 0, 1], 3.0, 3.0, 0.1, [-1, 0, 0], [0.5] * 3, rng, 0.2)
    positions, normals, flux, area = combine(front, back)
    lights = cluster(positions, normals, flux, area)
    n = len(front[0])
    assert set(lights.labels[:n]).isdisjoint(lights.labels[n:])
    assert_sound(lights, flux, n)
    np.testing.assert_allclose(np.abs(lights.directions[:, 0]), 1.0, atol=1e-12)


def test_all_texels_identical_and_coplanar_at_every_scale():
    for position in ([0.0, 0, 0], [2e4, -2e4, 300.0], [1e9, 0, 0]):
        m = 400
        positions = np.tile(position, (m, 1))
        flux = np.full((m, 3), 0.25)
        lights = cluster(positions, np.tile(UP, (m, 1)), flux, np.full(m, 1e-4))
        assert_sound(lights, flux, 1)
        np.testing.assert_array_equal(lights.positions_m[0], position)


def test_overflowing_input_is_refused_clearly():
    positions = np.array([[0.0, 0, 0], [0.5, 0, 0]])
    normals = np.tile(UP, (2, 1))
    with pytest.raises(ValueError, match="too large"):
        cluster(positions, normals, np.full((2, 3), 1e308), np.ones(2))
    with pytest.raises(ValueError, match="too large"):
        cluster(positions + 1.5e308, normals, np.ones((2, 3)), np.ones(2))
    far = np.array([[0.0, 0, 0], [1e7, 1e7, 1e7]])
    with pytest.raises(ValueError, match="distance limit"):
        cluster(far, normals, np.ones((2, 3)), np.ones(2), limits=MatchLimits(distance_m=1e-3))


def test_smoothing_matches_a_texel_by_texel_reference():
    """The shifted-image implementation against the definition, texel by texel: the average
    flux of the lit grid neighbours (2 SMOOTHING_TAPS + 1)² facing the same dominant axis
    with colour directions closer than the range; holes, edges and two normals."""
    rng = np.random.default_rng(5)
    h, w, radius, colour_range = 13, 11, 4, 0.3
    index = np.sort(rng.choice(h * w, 100, replace=False))
    flux = rng.uniform(0.05, 1.0, (100, 3)) * rng.choice([0.3, 1.0], (100, 1))
    normals = np.where((index % 3 == 0)[:, None], [1.0, 0.0, 0.0], UP)
    got = rsm.texture_smoothed_flux(flux, normals, index, (h, w), radius, colour_range)
    chroma = matching.chromaticity(flux)
    axis = np.argmax(np.abs(normals), axis=1) * 2 + (normals[np.arange(100),
                                                      np.argmax(np.abs(normals), axis=1)] < 0)
    at = {int(i): k for k, i in enumerate(index)}
    step = max(1, round(radius / rsm.SMOOTHING_TAPS))
    reach = step * rsm.SMOOTHING_TAPS
    for k, i in enumerate(index):
        r, c = divmod(int(i), w)
        total, count = np.zeros(3), 0
        for dy in range(-reach, reach + 1, step):
            for dx in range(-reach, reach + 1, step):
                rr, cc = r + dy, c + dx
                j = at.get(rr * w + cc) if 0 <= rr < h and 0 <= cc < w else None
                if j is None or axis[j] != axis[k]:
                    continue
                if np.sum((chroma[j] - chroma[k]) ** 2) < colour_range ** 2:
                    total += flux[j]
                    count += 1
        np.testing.assert_allclose(got[k], total / count, rtol=1e-5)


def test_sampling_keys_survive_the_round_trip_from_40_km():
    """Texels rendered near the origin come back shifted by the render origin; shifted back,
    coordinates near zero lose their last bits (the level 40 km out). The keys that order the
    stratified samples must not see that, and must still tell texels a micrometre apart."""
    from indirect_spotlights.bake.core.estimate import position_hash

    rng = np.random.default_rng(3)
    local = rng.uniform(-3.0, 3.0, (2000, 3)).astype(np.float32).astype(np.float64)
    # Rendered positions are float32; a wall at x = 0 comes back a few ulps off zero.
    local[:100, 0] = rng.uniform(-2e-5, 2e-5, 100).astype(np.float32)
    origin = np.array([40000.0, -40000.0, 0.0])
    back = (local + origin) - origin
    changed = np.any(back != local, axis=1)
    assert changed.sum() > 50  # the round trip rounded these
    bits = np.ascontiguousarray(local).view(np.uint64)
    assert np.any(np.ascontiguousarray(back).view(np.uint64) != bits)
    np.testing.assert_array_equal(position_hash(back), position_hash(local))
    apart = local + np.array([1e-6, 0.0, 0.0])
    assert not np.any(position_hash(apart) == position_hash(local))
