"""Error-driven clustering, area-light shaping, light models and the error estimate, no bpy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from indirect_spotlights.bake.core import area_lights, estimate, light_models, refine
from indirect_spotlights.bake.core.clustering import aggregate, drain


def adaptive_lights(positions_m, normals, flux_w, area_m2, texel_size_m: float, budget: int,
                    error_target: float = 0.0, model: str = "SPOT", landing=None):
    """(AggregateLights anchored on their texels, estimated error) of an adaptive run, as the
    bake makes them; see refine.adaptive_label_steps."""
    labels, error = drain(refine.adaptive_label_steps(positions_m, normals, flux_w, area_m2,
                                                      texel_size_m, budget, error_target, model,
                                                      landing), None)
    lights = aggregate(labels, positions_m, normals, flux_w, area_m2)
    return refine.anchored(lights, positions_m, normals, texel_size_m), error


def _room(texel_m=0.05):
    """A 3 x 3 m floor lit white and a 3 x 1.5 m red wall standing on it: (p, n, flux, area)."""
    g = np.arange(0.0, 3.0, texel_m) + texel_m / 2
    x, y = np.meshgrid(g, g)
    floor = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    x, z = np.meshgrid(g, g[: len(g) // 2])
    wall = np.c_[x.ravel(), np.full(x.size, 3.0), z.ravel()]
    positions = np.vstack([floor, wall])
    normals = np.vstack([np.tile([0.0, 0.0, 1.0], (len(floor), 1)),
                         np.tile([0.0, -1.0, 0.0], (len(wall), 1))])
    flux = np.vstack([np.full((len(floor), 3), 0.01), np.tile([0.01, 0.002, 0.002], (len(wall), 1))])
    return positions, normals, flux, np.full(len(positions), texel_m ** 2), texel_m


def test_budget_is_kept_and_flux_is_exact_per_light():
    p, n, f, a, t = _room()
    budget = int(0.02 * len(p))
    lights, error = adaptive_lights(p, n, f, a, t, budget, model="AREA")
    assert lights.count == budget
    sums = np.zeros((lights.count, 3))
    np.add.at(sums, lights.labels, f)
    np.testing.assert_allclose(lights.flux_w, sums, rtol=1e-12)
    np.testing.assert_allclose(lights.flux_w.sum(axis=0), f.sum(axis=0), rtol=1e-9)
    # Every light sits on one of its own texels: on a lit surface, never inside geometry.
    for row in range(lights.count):
        own = p[lights.labels == row]
        assert np.min(np.linalg.norm(own - lights.positions_m[row], axis=1)) == 0.0
    assert 0.0 < error < 0.08
    # Spots cannot take the Lambertian profile of the reported estimate's reference: they
    # stay further off it, though their splits aim at one spot per texel and get close.
    spots, spot_error = adaptive_lights(p, n, f, a, t, budget)
    assert 0.0 < spot_error < 0.08
    assert (refine.estimated_error(spots, p, n, f, a, t, "SPOT")
            > 1.5 * refine.estimated_error(lights, p, n, f, a, t, "AREA"))


def test_more_lights_lower_the_estimate_and_a_target_stops_early():
    p, n, f, a, t = _room()
    errors = [adaptive_lights(p, n, f, a, t, budget, model="AREA")[1]
              for budget in (6, 24, 96)]
    assert errors[0] > errors[1] > errors[2]
    lights, error = adaptive_lights(p, n, f, a, t, 500, error_target=0.1, model="AREA")
    assert error <= 0.1 and lights.count < 96


def test_deterministic_and_shuffle_stable():
    p, n, f, a, t = _room()
    first, error = adaptive_lights(p, n, f, a, t, 60)
    again, error_again = adaptive_lights(p, n, f, a, t, 60)
    np.testing.assert_array_equal(first.labels, again.labels)
    assert error == error_again
    shuffle = np.random.default_rng(7).permutation(len(p))
    moved, error_moved = adaptive_lights(p[shuffle], n[shuffle], f[shuffle], a[shuffle], t, 60)
    # The same lights in the same order (numbered by their texels, not by input order); only
    # float summation order differs.
    np.testing.assert_allclose(moved.positions_m, first.positions_m, atol=1e-12)
    np.testing.assert_allclose(moved.flux_w, first.flux_w, rtol=1e-12)
    np.testing.assert_array_equal(moved.labels, first.labels[shuffle])
    assert error_moved == pytest.approx(error, rel=1e-9)
    # Area lights are shaped, turned and placed from the texels as a set as well.
    placed = area_lights.area_placement(first, p, n, a)
    placed_moved = area_lights.area_placement(moved, p[shuffle], n[shuffle], a[shuffle])
    for field in dataclasses.fields(area_lights.AreaPlacement):
        np.testing.assert_allclose(getattr(placed_moved, field.name), getattr(placed, field.name),
                                   atol=1e-12, err_msg=field.name)


def test_estimate_is_small_for_an_area_light_per_texel_and_large_for_one_light():
    # The reference is one Lambertian emitter per texel: an area light per texel is nearly
    # it, a spot per texel is off by its 3c^2 - 2c^3 profile, one light for the room far off.
    p, n, f, a, t = _room()
    per_texel = aggregate(np.arange(len(p)), p, n, f, a)
    assert refine.estimated_error(per_texel, p, n, f, a, t, "AREA") < 0.01
    assert refine.estimated_error(per_texel, p, n, f, a, t, "SPOT") > 0.05
    one = aggregate(np.zeros(len(p), dtype=np.int64), p, n, f, a)
    assert refine.estimated_error(one, p, n, f, a, t, "AREA") > 0.5


def test_landing_rays_follow_the_flux_and_the_cosine_and_ignore_texel_order():
    p, n, f, a, t = _room()
    scalar = f.sum(axis=1)
    key = estimate.position_hash(p)
    origins, directions, picked = estimate.landing_rays(p, n, scalar, key, 20000, seed=3,
                                                        lift_m=1e-3)
    np.testing.assert_allclose(origins, p[picked] + n[picked] * 1e-3)
    on_wall = np.isclose(origins[:, 1], 3.0 - 1e-3)  # lifted off the wall, towards -y
    wall_share = scalar[n[:, 1] < 0].sum() / scalar.sum()
    assert on_wall.mean() == pytest.approx(wall_share, abs=0.01)
    normal = np.where(on_wall[:, None], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0])
    cosine = np.einsum("ij,ij->i", directions, normal)
    assert cosine.min() >= 0.0
    assert cosine.mean() == pytest.approx(2.0 / 3.0, abs=0.01)  # cosine-weighted: E[cos] = 2/3
    np.testing.assert_allclose(origins[~on_wall, 2], 1e-3)  # lifted off the floor
    shuffle = np.random.default_rng(1).permutation(len(p))
    moved = estimate.landing_rays(p[shuffle], n[shuffle], scalar[shuffle], key[shuffle], 20000,
                                  seed=3, lift_m=1e-3)
    np.testing.assert_array_equal(moved[0], origins)
    np.testing.assert_array_equal(moved[1], directions)
    np.testing.assert_array_equal(shuffle[moved[2]], picked)
    # The order sorted once by the caller gives the same rays (landing_receivers' rounds).
    sorted_once = estimate.landing_rays(p, n, scalar, key, 20000, seed=3, lift_m=1e-3,
                                        order=estimate.key_order(p, key))
    for given, found in zip(sorted_once, (origins, directions, picked)):
        np.testing.assert_array_equal(given, found)


def test_irradiance_on_axis_by_hand():
    # A Lambertian point of flux 2 W at 3 m straight above a receiver facing it, radius 0.5 m,
    # texel 0.1 m: E = Phi / pi / (d^2 + r^2 + t^2).
    e = estimate.irradiance(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.array([2.0]),
                            np.array([0.25]), np.array([True]), np.array([[0.0, 0.0, 3.0]]),
                            np.array([[0.0, 0.0, -1.0]]), 0.1)
    assert e[0, 0] == pytest.approx(2.0 / np.pi / (9.0 + 0.25 + 0.01))
    # At 60 degrees off axis the spot's profile 3c^2 - 2c^3 gives 0.5, the disk's c 0.5 too;
    # at cos 0.25 the spot gives 0.15625 against the disk's 0.25.
    assert light_models.profile("SPOT", np.array(0.25)) == pytest.approx(0.15625)
    assert light_models.profile("AREA", np.array(0.25)) == pytest.approx(0.25)


def test_light_models_power_size_and_offset():
    flux = np.array([[2.0, 1.0, 0.5], [0.0, 0.0, 0.0]])
    for model, per_flux in (("SPOT", 4.0), ("AREA", 1.0)):
        power, color = light_models.power_and_color(model, flux)
        np.testing.assert_allclose(power, [per_flux * 2.0, 0.0])
        back = light_models.flux_of(light_models.blender_type(model), power, color)
        np.testing.assert_allclose(back, flux)
    area = np.array([4.0, 1e-4])  # squares of 2 m and 1 cm
    offset, size = light_models.geometry("SPOT", area, 0.1)
    np.testing.assert_allclose(offset, 0.1)
    np.testing.assert_allclose(size, 0.0)
    offset, size = light_models.geometry("AREA", area, 0.1)
    np.testing.assert_allclose(offset, 0.005)
    np.testing.assert_allclose(size, [2.0, 0.01])
    with pytest.raises(ValueError, match="unknown light model"):
        light_models.geometry("CONE", area, 0.1)


def test_bad_budget_is_refused():
    p, n, f, a, t = _room()
    with pytest.raises(ValueError, match="at least 1"):
        adaptive_lights(p, n, f, a, t, 0)


def _placed(lights, positions_m, normals, area_m2):
    """area_lights.area_placement's (clearance_m, edges, sides_m, shift_m)."""
    placed = area_lights.area_placement(lights, positions_m, normals, area_m2)
    return placed.clearance_m, placed.edges, placed.sides_m, placed.shift_m


def test_area_lights_take_their_clusters_shape_and_rise_clear_of_a_tilt():
    p, n, f, a, t = _room()
    floor = n[:, 2] > 0.5
    # A 3 x 0.5 m strip of floor: a 3 x 0.5 m rectangle along x, flat on the floor.
    strip = floor & (p[:, 1] < 0.5)
    one = np.zeros(int(strip.sum()), dtype=np.int64)
    light = refine.anchored(aggregate(one, p[strip], n[strip], f[strip], a[strip]), p[strip],
                            n[strip], t)
    clearance, edge, sides, shift = _placed(light, p[strip], n[strip], a[strip])
    assert clearance == pytest.approx([0.0], abs=1e-12)
    # A grid of texels, not a sheet; its long side along x.
    np.testing.assert_allclose(np.sort(sides[0])[::-1], [3.0, 0.5], rtol=0.02)
    long = edge[0] if sides[0, 0] >= sides[0, 1] else np.cross(light.directions[0], edge[0])
    assert abs(long @ [1.0, 0.0, 0.0]) == pytest.approx(1.0)
    assert sides.prod() == pytest.approx(light.area_m2[0])
    # Floor and wall in one light: its axis tilts 45 degrees-ish off the floor it sits on.
    # It rises by its half-extent along the tilt times the sine, never more than a square of
    # its area turned with a side across the tilt would (which it then is).
    labels = np.zeros(len(p), dtype=np.int64)
    both = refine.anchored(aggregate(labels, p, n, f, a), p, n, t)
    clearance, edge, sides, shift = _placed(both, p, n, a)
    sine = np.linalg.norm(np.cross(both.directions[0], [0.0, 0.0, 1.0]))
    assert 0.3 < sine < 0.6
    assert 0.0 < clearance[0] <= np.sqrt(both.area_m2[0]) / 2.0 * sine * (1 + 1e-9)
    # Seen along its tilted axis the texels cover less than their area: the rectangle keeps
    # within what they cover.
    assert 0.5 * both.area_m2[0] < sides.prod() < both.area_m2[0]
    assert abs(edge[0] @ both.directions[0]) < 1e-12  # in the light's plane
    assert np.linalg.norm(edge[0]) == pytest.approx(1.0)


def _patch(side_m, texel_m, turn_deg):
    """A square patch of floor texels, side_m a side, turned turn_deg about z: (p, n, f, a)."""
    g = np.arange(0.0, side_m, texel_m) + texel_m / 2 - side_m / 2
    x, y = (c.ravel() for c in np.meshgrid(g, g))
    c, s = np.cos(np.radians(turn_deg)), np.sin(np.radians(turn_deg))
    p = np.c_[c * x - s * y, s * x + c * y, np.zeros(x.size)]
    n = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    return p, n, np.full((len(p), 3), 0.01), np.full(len(p), texel_m ** 2)


def test_an_area_light_lines_up_with_its_patch_and_stays_within_it():
    # A 2 m square of 0.1 m texels turned 30 degrees: its spread is round, so only the
    # bounding-box turns find its sides (within half a turn step, 5.6 degrees).
    p, n, f, a = _patch(2.0, 0.1, 30.0)
    one = np.zeros(len(p), dtype=np.int64)
    light = refine.anchored(aggregate(one, p, n, f, a), p, n, 0.1)
    clearance, edge, sides, shift = _placed(light, p, n, a)
    angle = np.degrees(np.arctan2(edge[0, 1], edge[0, 0])) % 90.0
    assert abs(angle - 30.0) <= 45.0 / area_lights.ORIENTATIONS + 1e-9
    assert sides.prod() == pytest.approx(light.area_m2[0], rel=1e-9)
    # Anchored on a corner texel instead, the rectangle moves back over the patch: its centre
    # within a texel of the patch's.
    corner = int(np.argmax(p[:, 0]))
    at_corner = dataclasses.replace(light, positions_m=p[corner][None, :])
    clearance, edge, sides, shift = _placed(at_corner, p, n, a)
    assert np.linalg.norm(p[corner] + shift[0] - p.mean(axis=0)) < 0.1
    assert clearance == pytest.approx([0.0], abs=1e-12)
    assert abs(shift[0] @ n[0]) < 1e-12  # in its plane
    moved = area_lights.moved(at_corner, shift, p)
    np.testing.assert_allclose(moved.positions_m, p[corner] + shift)
    assert moved.radius_m[0] == pytest.approx(np.linalg.norm(p - moved.positions_m[0], axis=1).max())



def _l_floor_and_wall(texel_m=0.1):
    """A 4 x 4 m floor less a 3 x 3 m corner (an L of two 1 m arms) lit white, and a 4 x 1.5 m
    wall along its edge y = -2: (p, n, f, a, t, floor mask)."""
    p, n, f, a = _patch(4.0, texel_m, 0.0)
    keep = (p[:, 0] < -1.0) | (p[:, 1] < -1.0)
    g = np.arange(-2.0, 2.0, texel_m) + texel_m / 2
    x, z = np.meshgrid(g, np.arange(0.0, 1.5, texel_m) + texel_m / 2)
    wall = np.c_[x.ravel(), np.full(x.size, -2.0), z.ravel()]
    positions = np.vstack([p[keep], wall])
    normals = np.vstack([n[keep], np.tile([0.0, 1.0, 0.0], (len(wall), 1))])
    floor = np.arange(len(positions)) < keep.sum()
    return (positions, normals, np.full((len(positions), 3), 0.01),
            np.full(len(positions), texel_m ** 2), texel_m, floor)


def test_a_rectangle_leaves_out_part_of_an_l_shaped_cluster_and_that_steers_the_splits():
    p, n, f, a, t, floor = _l_floor_and_wall()
    texels = refine._Texels(p, n, f, a, t, reference="AREA")
    # Any 7 m² rectangle within the L's 4 x 4 m extent covers at most 4.75 m² of it (a
    # 4 x 1.75 m one along an arm), so at least 32% of its flux is left out.
    members, starts, _ = texels.groups((~floor).astype(np.int64))
    share = texels.outside_share(members, starts)
    assert 0.32 - 0.02 <= share[0] <= 0.5
    assert share[1] == pytest.approx(0.0)  # the wall is a rectangle
    # A square patch is its own rectangle; turned 30 degrees, the nearest fixed turn (33.75)
    # leaves out a few corner texels.
    for turn_deg, most in ((0.0, 0.0), (30.0, 0.06)):
        square, sn, sf, sa = _patch(2.0, 0.1, turn_deg)
        whole = refine._Texels(square, sn, sf, sa, 0.1, reference="AREA")
        members, starts, _ = whole.groups(np.zeros(len(square), dtype=np.int64))
        assert 0.0 <= whole.outside_share(members, starts)[0] <= most + 1e-12
    # Each round ranks the clusters by estimated error times 1 + OUTSIDE_WEIGHT x that share.
    history = []
    labels, _ = drain(refine.adaptive_label_steps(p, n, f, a, t, 12, model="AREA",
                                                  history=history), None)
    (splits,) = history
    ranked, _ = splits.rounds[0]
    members, starts, found = texels.groups(splits.initial)
    priority = (np.abs(texels.differences(members, starts, "AREA")).sum(axis=1)
                * (1.0 + refine.OUTSIDE_WEIGHT * texels.outside_share(members, starts)))
    assert list(ranked) == list(found[np.argsort(-priority, kind="stable")][:len(ranked)])


def test_an_area_light_is_no_longer_than_its_cluster():
    # A 3 x 0.5 m strip: the spread of a grid of texel centres asks for a rectangle 0.25% too
    # long; kept within the strip, it is the strip, area kept.
    p, n, f, a, t = _room()
    strip = (n[:, 2] > 0.5) & (p[:, 1] < 0.5)
    one = np.zeros(int(strip.sum()), dtype=np.int64)
    light = refine.anchored(aggregate(one, p[strip], n[strip], f[strip], a[strip]), p[strip],
                            n[strip], t)
    clearance, edge, sides, shift = _placed(light, p[strip], n[strip], a[strip])
    np.testing.assert_allclose(np.sort(sides[0])[::-1], [3.0, 0.5], rtol=1e-9)
    np.testing.assert_allclose(light.positions_m[0] + shift[0], [1.5, 0.25, 0.0], atol=1e-9)


def test_a_runs_splits_give_the_labels_of_smaller_budgets():
    # The pipeline clusters again at a smaller budget to make room for return lights; the
    # first run's splits give that clustering without its estimates, label for label.
    p, n, f, a, t = _room()
    history = []
    drain(refine.adaptive_label_steps(p, n, f, a, t, 90, model="AREA", history=history), None)
    (splits,) = history
    for budget in (6, 7, 20, 33, 64, 89, 90):
        fresh, _ = drain(refine.adaptive_label_steps(p, n, f, a, t, budget, model="AREA"), None)
        replayed = splits.labels_within(budget)
        assert replayed is not None
        np.testing.assert_array_equal(replayed, fresh, err_msg=f"budget {budget}")
    # Below six lights a run starts from one cluster, not from the six normal axes.
    assert splits.labels_within(5) is None


def test_no_lights_get_no_rectangles():
    from indirect_spotlights.bake.core.clustering import AggregateLights
    none = AggregateLights(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                           np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0, dtype=np.int64),
                           np.zeros(0))
    placed = area_lights.area_placement(none, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    assert [getattr(placed, field.name).shape for field in dataclasses.fields(placed)] == [
        (0,), (0, 3), (0, 2), (0, 3)]


@pytest.mark.parametrize("model", ["SPOT", "AREA"])
def test_split_halves_that_take_their_parents_sums_match_a_fresh_estimate(model):
    # Each round a split's halves sum their samples' light partly from their parent's sum
    # (the parent's samples are split between them); after many rounds every cluster's
    # difference vector must still be what estimating it from scratch gives.
    p, n, f, a, t = _room()
    texels = refine._Texels(p, n, f, a, t, reference=model)
    labels = refine._initial_labels(texels.normals, 200)
    k = int(labels.max()) + 1
    clusters = refine._Clusters(texels, model, capacity=200)
    clusters.evaluate(labels, None)
    for _ in range(40):
        if k >= 120:
            break
        ranked = clusters.ranked(k, take=min(120 - k, max(1, int(refine.SPLIT_SHARE * k))))
        changed, _, k = refine._split_round(texels, labels, ranked, k, clusters.splittable)
        clusters.resplit(labels, np.array(changed), None)
    assert k == 120
    members, starts, found = texels.groups(labels)
    fresh = texels.differences(members, starts, model)
    kept = clusters.differences(found)
    np.testing.assert_allclose(kept, fresh, rtol=1e-9, atol=1e-12 * np.abs(fresh).max())
    # The samples of a cluster's first keys are reused: a parent of more than 64 texels had
    # some of them, so the test has exercised both halves' ways of summing.
    assert (np.diff(np.append(starts, len(members))) > estimate.SAMPLES_PER_CLUSTER).any()


def test_a_fine_capture_splits_a_sample_and_every_texel_follows_the_splits(monkeypatch):
    # Over COARSE_TEXELS texels a run splits a hash-chosen sample and labels every texel from
    # the splits' planes. The room at 1 cm (101,250 texels) against a sample of a tenth.
    monkeypatch.setattr(refine, "COARSE_TEXELS", 10000)
    p, n, f, a, t = _room(texel_m=0.01)
    history = []
    labels, _ = drain(refine.adaptive_label_steps(p, n, f, a, t, 60, history=history), None)
    assert np.array_equal(np.unique(labels), np.arange(60))  # the budget, every light used
    (splits,) = history
    sample = splits.whole.sample
    assert 10000 <= len(sample) < 10100
    # The texels of the sample are labelled as a run over the sample alone labels them.
    scale = len(p) / len(sample)
    alone, _ = drain(refine.adaptive_label_steps(p[sample], n[sample], f[sample] * scale,
                                                 a[sample] * scale, t * np.sqrt(scale), 60),
                     None)
    pairs = np.unique(np.stack([labels[sample], alone], axis=1), axis=0)
    assert len(pairs) == 60
    # Each light's texels lie together: the floor's and the wall's never share a light, and
    # a light spans little more than its share of the room.
    wall = n[:, 1] != 0.0
    assert not np.any(np.bincount(labels, weights=wall) * np.bincount(labels, weights=~wall))
    lights = aggregate(labels, p, n, f, a)
    np.testing.assert_allclose(lights.flux_w.sum(axis=0), f.sum(axis=0), rtol=1e-9)
    # Shuffled texels: the same lights (the sample is chosen by position hashes).
    order = np.random.default_rng(2).permutation(len(p))
    shuffled, _ = drain(refine.adaptive_label_steps(p[order], n[order], f[order], a[order], t,
                                                    60), None)
    np.testing.assert_array_equal(shuffled, labels[order])
    # A smaller budget's labels come from the same planes.
    fewer = splits.labels_within(30)
    fresh, _ = drain(refine.adaptive_label_steps(p, n, f, a, t, 30), None)
    np.testing.assert_array_equal(fewer, fresh)


def test_the_default_budget_is_two_percent_of_a_256_capture():
    # A finer capture of the same frame gets as many lights; a coarser one 2% of its own.
    assert refine.default_budget(40000, 256) == 800
    assert refine.default_budget(160000, 512) == 800
    assert refine.default_budget(640000, 1024) == 800
    assert refine.default_budget(10000, 128) == 200
    assert refine.default_budget(1024 * 1024, 1024) == 1311  # lit all over: under 4,096


def test_a_fine_capture_is_sampled_on_the_pixels_of_a_256_capture():
    # RSM 1024, four rows and columns a coarse texel: every fourth row and column, texels
    # unlit anywhere left out; none below twice the coarse size or without pixels.
    rows, columns = np.meshgrid(np.arange(1024), np.arange(1024), indexing="ij")
    lit = (rows + columns) % 3 != 0
    pixel_index = (rows * 1024 + columns)[lit]
    sample = refine.grid_sample(pixel_index, (1024, 1024), 4)
    chosen = pixel_index[sample]
    assert np.all(chosen // 1024 % 4 == 0) and np.all(chosen % 1024 % 4 == 0)
    assert len(sample) == np.sum(lit & (rows % 4 == 0) & (columns % 4 == 0))
    assert np.all(np.diff(sample) > 0)
    assert refine.grid_sample(pixel_index, (1024, 1024), 1) is None
    assert refine.grid_sample(None, None, 4) is None


def test_a_capture_counts_its_texels_along_one_of_a_256_capture():
    from indirect_spotlights.bake.core.rsm import ReflectiveShadowMap

    def rsm(resolution):
        return ReflectiveShadowMap(np.zeros((1, 3)), np.tile([0.0, 0.0, 1.0], (1, 1)),
                                   np.ones((1, 3)), np.ones(1), 0.01, np.array([0, 0, -1.0]),
                                   resolution, "Sun")

    assert [rsm(r).coarse_step for r in (128, 256, 300, 512, 1024)] == [1, 1, 1, 2, 4]
