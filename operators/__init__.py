"""Operators: thin wrappers that call the bake pipeline."""

from .bake import INDIRECT_SPOTLIGHTS_OT_bake
from .clear import INDIRECT_SPOTLIGHTS_OT_clear
from .evaluate import INDIRECT_SPOTLIGHTS_OT_evaluate

classes = (INDIRECT_SPOTLIGHTS_OT_bake, INDIRECT_SPOTLIGHTS_OT_clear,
           INDIRECT_SPOTLIGHTS_OT_evaluate)
