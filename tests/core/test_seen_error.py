"""The error where the camera looks (bake/core/seen_error.py), no Blender: the gathered truth
against levels whose bounce is known, and the sampled shadows against their exact sums."""

import numpy as np
import pytest

from indirect_spotlights.bake.core import seen_error
from indirect_spotlights.bake.core.seen import Seen
from test_shadows import Rectangles

EXITANCE_W_M2 = 3.0
TEXEL_M = 0.2


def _lit_ceiling(lit_x_below=10.0):
    """A 20 x 20 m ceiling at z = 2 m facing down, lit from below by a sun shining straight
    up: its texels where x < lit_x_below, each of EXITANCE_W_M2 (the rest in the sun's
    shadow, as no texel)."""
    n = int(20.0 / TEXEL_M)
    centres = -10.0 + (np.arange(n) + 0.5) * TEXEL_M
    x, y = np.meshgrid(centres, centres, indexing="xy")  # row-major: rows along y
    pixel = np.arange(n * n)
    keep = x.ravel() < lit_x_below
    positions = np.column_stack([x.ravel(), y.ravel(), np.full(n * n, 2.0)])[keep]
    normals = np.tile([0.0, 0.0, -1.0], (len(positions), 1))
    flux = np.full(len(positions), EXITANCE_W_M2 * TEXEL_M ** 2)
    texels = seen_error.SunTexels(positions, normals, flux, flux / TEXEL_M ** 2,
                                  np.array([0.0, 0.0, 1.0]), pixel[keep], (n, n), TEXEL_M)
    return texels, Rectangles([(2, 2.0, ((-10, 10), (-10, 10)), -1.0)])


def _floor_receivers(xs):
    positions = np.column_stack([xs, np.zeros(len(xs)), np.zeros(len(xs))])
    normals = np.tile([0.0, 0.0, 1.0], (len(xs), 1))
    return Seen(positions, normals, np.arange(len(xs)), (1, len(xs)))


def test_stratified_rays_are_cosine_weighted_over_each_normal_s_hemisphere():
    normal = np.array([[0.0, 0.6, 0.8]])
    rays = seen_error.stratified_rays(normal, 4096, seed=1)
    cos = rays @ normal[0]
    assert rays.shape == (4096, 3) and np.allclose(np.linalg.norm(rays, axis=1), 1.0)
    assert cos.min() >= 0.0
    assert abs(cos.mean() - 2.0 / 3.0) < 0.005  # the mean of cos under a cosine density
    assert abs((cos ** 2).mean() - 0.5) < 0.005


def test_a_lit_ceiling_over_a_floor_gathers_its_exitance_times_the_view_it_fills():
    texels, level = _lit_ceiling()
    halves = seen_error.gathered_truth(level, np.zeros(3), texels, _floor_receivers([0.0]),
                                       reach_m=100.0, gather_rays=2048)
    truth = halves.mean(axis=0)
    # A square of half-side 10 m at 2 m fills sin^2 of its half-angle and a little more of
    # the cosine-weighted view: 100 / 104 for the inscribed disk.
    assert EXITANCE_W_M2 * 100.0 / 104.0 <= truth[0] <= EXITANCE_W_M2


def test_the_half_of_the_ceiling_in_the_sun_s_shadow_gives_nothing():
    texels, level = _lit_ceiling(lit_x_below=0.0)
    full, _ = _lit_ceiling()
    receivers = _floor_receivers([0.0])
    half = seen_error.gathered_truth(level, np.zeros(3), texels, receivers, 100.0, 1024)
    whole = seen_error.gathered_truth(level, np.zeros(3), full, receivers, 100.0, 1024)
    assert abs(half.mean() / whole.mean() - 0.5) < 0.03


def test_a_hit_off_the_texels_plane_or_from_behind_is_no_texel():
    texels, _ = _lit_ceiling()
    points = np.array([[0.05, 0.05, 2.0], [0.05, 0.05, 1.0], [0.05, 0.05, 2.0]])
    up, down = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]
    found = seen_error.grid_texel(texels, points, np.array([up, up, down]))
    assert found[0] >= 0 and np.allclose(texels.positions_m[found[0]], [0.1, 0.1, 2.0])
    assert found[1] == -1 and found[2] == -1


def _light_matrix(s, m, seed=0):
    return np.random.default_rng(seed).random((s, m)) ** 4


def _spots_at(points_m):
    """Shadowed spots pointing down, one point each at points_m (s, 3)."""
    s = len(points_m)
    return seen_error.Emitted(np.asarray(points_m, float)[:, None, :],
                              np.tile([0.0, 0.0, -1.0], (s, 1)), np.ones(s), np.zeros(s),
                              np.zeros(s, bool), np.ones(s, bool))


def test_with_nothing_in_between_every_light_arrives_exactly():
    unshadowed = _light_matrix(60, 50)
    receivers = _floor_receivers(np.arange(50.0))
    arrived = seen_error._visible_part(unshadowed, _spots_at(np.zeros((60, 3))), receivers,
                                       lambda a, b: np.ones(len(a), bool), TEXEL_M, seed=3)
    assert np.allclose(arrived, unshadowed.sum(axis=0), rtol=1e-12)


def test_few_lights_are_each_tested_so_a_hidden_one_gives_nothing():
    unshadowed = _light_matrix(seen_error.TOP_LIGHTS, 20)
    lights_m = np.zeros((seen_error.TOP_LIGHTS, 3))
    lights_m[::2, 0] = 1.0  # every other light stands behind a wall

    def visible(from_m, to_m):
        return from_m[:, 0] == 0.0

    arrived = seen_error._visible_part(unshadowed, _spots_at(lights_m),
                                       _floor_receivers(np.arange(20.0)), visible, TEXEL_M,
                                       seed=3)
    assert np.allclose(arrived, unshadowed[1::2].sum(axis=0), rtol=1e-12)


def test_the_tail_is_drawn_in_proportion_to_its_light_and_never_from_the_head():
    s, m = 40, 20_000
    weights = np.random.default_rng(5).random(s)
    unshadowed = np.tile(weights[:, None], (1, m))
    head = np.argpartition(-unshadowed, seen_error.TOP_LIGHTS - 1, axis=0)[:seen_error.TOP_LIGHTS]
    drawn, share = seen_error._tail_draws(unshadowed, head, seed=7)
    tail = np.setdiff1d(np.arange(s), head[:, 0])
    counts = np.bincount(drawn.ravel(), minlength=s)
    assert counts[head[:, 0]].sum() == 0
    expected = weights[tail] / weights[tail].sum()
    assert np.allclose(counts[tail] / counts.sum(), expected, atol=0.004)
    assert np.allclose(share, weights[tail].sum() / seen_error.TAIL_SAMPLES)


def test_a_receiver_no_tail_light_reaches_draws_nothing():
    unshadowed = _light_matrix(40, 3)
    unshadowed[:, 1] = 0.0
    head = np.argpartition(-unshadowed, seen_error.TOP_LIGHTS - 1, axis=0)[:seen_error.TOP_LIGHTS]
    drawn, share = seen_error._tail_draws(unshadowed, head, seed=7)
    assert share[1] == 0.0 and drawn.min() >= 0 and drawn.max() < 40


def test_an_area_light_s_shadow_rays_start_where_its_light_comes_from():
    # Four points of a light at x = -1, 0, 1, 10, all at 1 m over the receiver at x = 0:
    # the far one gives almost nothing, the middle one the most.
    points = np.array([[[-1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [10.0, 0.0, 1.0]]])
    r = 40_000
    drawn = seen_error._drawn_points(np.repeat(points, r, axis=0), np.tile([0, 0, -1.0], (r, 1)),
                                     np.zeros(r), np.zeros((r, 3)), np.tile([0, 0, 1.0], (r, 1)),
                                     seed=4)
    share = np.array([np.mean(drawn[:, 0] == x) for x in (-1.0, 0.0, 1.0, 10.0)])
    weight = np.array([1 / 4, 1.0, 1 / 4, 1 / 101 ** 2])  # cos * cos / d^2 = 1 / d^4
    assert np.allclose(share, weight / weight.sum(), atol=0.01)


@pytest.mark.parametrize("scale, expected", [(1.0, 0.0), (2.0, 1.0), (0.5, 0.5)])
def test_the_block_error_is_the_relative_l1_of_the_blocks(scale, expected):
    receivers = Seen(np.zeros((32, 3)), np.zeros((32, 3)), np.arange(32), (4, 8))
    truth = np.random.default_rng(2).random(32)
    assert seen_error.block_error(truth * scale, truth, receivers) == pytest.approx(expected)


def test_the_truth_s_two_halves_are_independent_and_their_noise_shrinks_with_more_rays():
    texels, level = _lit_ceiling(lit_x_below=0.0)  # half lit: each ray a coin toss
    receivers = Seen(np.column_stack([np.linspace(-3, 3, 64), np.zeros(64), np.zeros(64)]),
                     np.tile([0.0, 0.0, 1.0], (64, 1)), np.arange(64), (8, 8))
    noise = []
    for rays in (32, 512):
        halves = seen_error.gathered_truth(level, np.zeros(3), texels, receivers, 100.0, rays)
        assert not np.array_equal(halves[0], halves[1])
        noise.append(seen_error.noise_floor(halves, receivers))
    assert 0.0 < noise[1] < noise[0] / 2.5  # 16 times the rays: a quarter of the noise


@pytest.mark.parametrize("raw, noise, expected", [(0.05, 0.05, 0.0), (0.04, 0.06, 0.0),
                                                  (0.5, 0.3, 0.4), (0.2, 0.0, 0.2)])
def test_the_truth_s_noise_is_taken_out_in_quadrature(raw, noise, expected):
    assert seen_error.without_noise(raw, noise) == pytest.approx(expected)


def test_no_figure_without_a_camera_or_without_the_sun_s_view():
    class Rsm:
        pixel_index, image_shape, texel_count = None, None, 10

    assert seen_error.sun_texels(Rsm()) is None
    assert seen_error.camera_error(None, None, Rsm(), 10.0, None, None, "SPOT", None,
                                   None) is None


def test_a_figure_mostly_noise_says_only_that_the_error_is_under_the_raw_one():
    assert seen_error.shown_range(0.10, 0.08) == (0.0, 0.10)  # 0.06 without the noise
    # ...and never under what the range would have said (0.08 without the noise):
    assert seen_error.shown_range(0.10, 0.06) == pytest.approx(
        (0.0, 0.08 * seen_error.SHOWN_RATIO[1]))
    assert seen_error.shown_range(0.0, 0.0) == (0.0, 0.0)
    low, high = seen_error.shown_range(0.5, 0.14)  # 0.48 without the noise
    assert (low, high) == pytest.approx((0.48 * seen_error.SHOWN_RATIO[0],
                                         0.48 * seen_error.SHOWN_RATIO[1]))
    assert high / low < 2.0  # issue #33: a range at most a factor of 2 wide


def test_a_view_that_sees_no_bounce_counts_what_the_lights_throw_there_as_error():
    receivers = Seen(np.zeros((16, 3)), np.zeros((16, 3)), np.arange(16), (4, 4))
    dark = np.zeros(16)
    assert seen_error.block_error(dark, dark, receivers, dark_w_m2=0.001) == 0.0
    assert seen_error.block_error(np.full(16, 0.01), dark, receivers,
                                  dark_w_m2=0.001) == pytest.approx(10.0)


def _wall_between():
    """A wall at y = 1 m between a light at y = 2 m and receivers on the floor at y = 0."""
    from indirect_spotlights.bake.core import landing

    wall = Rectangles([(1, 1.0, ((-50, 50), (-50, 50)), -1.0)])
    receivers = _floor_receivers(np.linspace(-0.5, 0.5, 8))
    return receivers, landing.visibility_test(wall, np.zeros(3))


@pytest.mark.parametrize("shadow", [True, False])
def test_a_light_behind_a_wall_lights_the_room_only_without_its_shadow(shadow):
    receivers, visible = _wall_between()
    light = seen_error.Emitted(np.array([[[0.0, 2.0, 1.0]]]), np.array([[0.0, -0.6, -0.8]]),
                               np.array([10.0]), np.zeros(1), np.ones(1, bool),
                               np.array([shadow]))
    arrived = seen_error.baked_irradiance(light, receivers, visible, TEXEL_M)
    if shadow:
        assert np.all(arrived == 0.0)
    else:  # as the render does: a light without a shadow shines through walls
        assert np.all(arrived > 0.0)


def test_the_foot_of_a_wall_is_not_the_sunlit_floor_beside_it():
    texels, _ = _lit_ceiling()
    point = np.array([[0.05, 0.05, 2.0 - 0.02]])  # 2 cm off the ceiling's plane
    up = np.array([[0.3, 0.0, 0.95]])
    assert seen_error.grid_texel(texels, point, up, np.array([[0.0, 0.0, -1.0]]))[0] >= 0
    assert seen_error.grid_texel(texels, point, up, np.array([[-1.0, 0.0, 0.0]]))[0] == -1
