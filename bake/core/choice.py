"""Which clustering an adaptive bake ships: its own lights, or the thesis clustering of the
same capture where that is estimated better. NumPy only.

The adaptive mode is far better than the thesis on most levels, and worse on a few (on the
samurai monastery, clusters that hold texels their light cannot see). Both clusterings of
one capture cost a fraction of a second, so an adaptive bake makes both and ships the thesis
clustering where its estimated error (refine.estimated_error, at the held-out receivers the
report uses) is clearly lower (MARGIN); pressing Bake never gives lights that their own figure
says are clearly worse than the reference method's. The report says which it chose and why.
"""

from __future__ import annotations

from .decisions import Decision

MARGIN = 0.9
"""The thesis clustering ships only where its estimate is below this share of the adaptive
lights': a near tie keeps the adaptive lights, so that a sun turned by a float32 step, or
the same level far from the origin, does not flip between the two."""


def choice_decision(thesis_chosen: bool, errors: tuple[float, float], adaptive_lights: int,
                    thesis_lights: int, sun_name: str) -> Decision:
    """What weighing the two clusterings of one capture gave. errors : (adaptive, thesis)
    estimated errors, fractions."""
    adaptive, thesis = errors
    if thesis_chosen:
        decided = f"the thesis clustering ({thesis_lights} lights)"
        why = f"its estimated error is {thesis:.0%}, the adaptive lights' {adaptive:.0%}"
    else:
        decided = f"the adaptive lights ({adaptive_lights} lights)"
        why = (f"their estimated error is {adaptive:.0%}, the thesis clustering's "
               f"{thesis:.0%}" + (": too close to change for" if thesis < adaptive else ""))
    return Decision("clustering", decided, why, _figures(
        thesis_chosen, errors, adaptive_lights, thesis_lights, sun_name))


def _figures(thesis_chosen, errors, adaptive_lights, thesis_lights, sun_name) -> dict:
    adaptive, thesis = errors
    return {"chosen": "thesis" if thesis_chosen else "adaptive",
            "estimated_error_adaptive": round(adaptive, 4),
            "estimated_error_thesis": round(thesis, 4), "lights_adaptive": adaptive_lights,
            "lights_thesis": thesis_lights, "margin": MARGIN, "sun": sun_name}
