"""Operators: thin wrappers that call the bake pipeline and the emit helpers."""

from .bake import INDIRECT_SPOTLIGHTS_OT_bake, INDIRECT_SPOTLIGHTS_OT_rebake_all
from .evaluate import INDIRECT_SPOTLIGHTS_OT_evaluate
from .live import INDIRECT_SPOTLIGHTS_OT_live
from .lights import (INDIRECT_SPOTLIGHTS_OT_clear, INDIRECT_SPOTLIGHTS_OT_select,
                     INDIRECT_SPOTLIGHTS_OT_show)

classes = (INDIRECT_SPOTLIGHTS_OT_bake, INDIRECT_SPOTLIGHTS_OT_rebake_all,
           INDIRECT_SPOTLIGHTS_OT_clear, INDIRECT_SPOTLIGHTS_OT_select,
           INDIRECT_SPOTLIGHTS_OT_show, INDIRECT_SPOTLIGHTS_OT_evaluate,
           INDIRECT_SPOTLIGHTS_OT_live)
