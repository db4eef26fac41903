"""The fusion rules there are, listed: a rule is picked by its name from the layout's
``fusion.method``. A new rule is one more entry here (and its module)."""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from .distance import DistanceOptions, DistanceRule
from .interface import RuleSpec
from .paper import PaperOptions, PaperRule
from .where import WhereOptions, WhereRule

RULES: Mapping[str, RuleSpec] = MappingProxyType({spec.name: spec for spec in (
    RuleSpec("where", WhereRule, WhereOptions,
             "ours: soft frustum visibility, learnt error model, one detection per sensor, "
             "global assignment, stream evidence, false reports judged"),
    RuleSpec("paper", PaperRule, PaperOptions,
             "the paper: angle rule for parallel pairs, distance + sensor-id + nearest rule "
             "for facing pairs"),
    RuleSpec("distance", DistanceRule, DistanceOptions,
             "baseline: merge every pair closer than Td, keep the biggest ROI"),
)})

__all__ = ["RULES", "RuleSpec"]
