"""The named records a sun's batch becomes (bake/core/light_records.py), no Blender."""

import types

import numpy as np
import pytest

from indirect_spotlights.bake.core import light_models, light_records
from indirect_spotlights.bake.core.clustering import AggregateLights


def _batch(flux=((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), (4.0, 4.0, 4.0)), share=None, **changes):
    k = len(flux)
    lights = AggregateLights(np.arange(3.0 * k).reshape(k, 3), np.tile([0.0, 0.0, 1.0], (k, 1)),
                             np.array(flux, float), np.full(k, 5), np.full(k, 0.5),
                             np.zeros(0, np.int64), np.full(k, 0.2))
    fields = dict(sun=None, lights=lights, offset_m=0.1, reach_m=7.0, intensity=2.0,
                  shadows=None, bounce=1, light_model=light_models.SPOT, clearance_m=None,
                  edge_directions=None, area_sides_m=None, sources=None,
                  returned_share=share, diffuse_only=True)
    return types.SimpleNamespace(**(fields | changes))


def test_every_light_with_flux_gets_a_record_and_a_source():
    records = light_records.light_records(_batch())
    assert len(records) == 2  # the dark cluster gets none
    light, source = records[0]
    assert light.light_type == "SPOT" and light.shadow and light.reach_m == 7.0
    assert light.flux_w == (1.0, 2.0, 3.0) and light.texel_count == 5 and not light.returns
    assert source.position_m == (0.0, 1.0, 2.0) and source.normal == (0.0, 0.0, 1.0)
    assert records[1][1].position_m == (6.0, 7.0, 8.0)


def test_a_return_light_follows_its_light_turned_round_with_its_share_of_the_flux():
    records = light_records.light_records(_batch(share=np.array([0.25, 0.0, 0.0])))
    (light, source), (returned, its_source) = records[:2]
    assert returned.returns and returned.direction == (-0.0, -0.0, -1.0)
    np.testing.assert_allclose(np.add(light.flux_w, returned.flux_w), [1.0, 2.0, 3.0])
    assert returned.power_w == pytest.approx(light.power_w / 3.0)
    assert its_source.position_m == source.position_m and len(its_source.seeds_m) == 0


def test_a_value_that_is_not_finite_is_refused():
    with pytest.raises(ValueError, match="NaN or infinite"):
        light_records.light_records(_batch(flux=((np.nan, 1.0, 1.0),)))
