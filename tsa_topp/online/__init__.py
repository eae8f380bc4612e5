"""The online planner (docs/model.md §7): a smooth plan of any move inside one 1 kHz control period.

- :mod:`.cache` — the on-disk cache of prepared atlases (``TSA_TOPP_CACHE``), keyed by every parameter
- :mod:`.atlas` — ``ocp-jerk`` plans over (position, stroke) of one device and their blend
- :mod:`.check` — the sampled feasibility check and the time dilation
- :mod:`.planner` — :func:`plan_online`, :func:`plan_from_atlas` (its atlas path: the C's twin), :func:`prepare`
- :mod:`.emit` — C from a CasADi function (the export's arithmetic)
- :mod:`.firmware` — the float export on an emulated Cortex-M7, its instructions counted
- :mod:`.export` — :func:`~.export.export_c`: the same planner as C99 for the rig's microcontroller
"""
from __future__ import annotations

from .atlas import DEFAULT_SPEC, Atlas, AtlasSpec, Blend, get_atlas, holdable_range
from .cache import CACHE_ENV, cache_dir
from .check import CheckResult, SampledCheck
from .planner import DEFAULT_TIME_BUDGET, MAX_DILATION, MIN_DILATION, AtlasPlan, plan_from_atlas, plan_online, prepare

__all__ = ["plan_online", "plan_from_atlas", "AtlasPlan", "prepare", "DEFAULT_TIME_BUDGET", "MIN_DILATION", "MAX_DILATION", "Atlas", "AtlasSpec", "Blend",
           "DEFAULT_SPEC", "get_atlas", "holdable_range", "SampledCheck", "CheckResult", "CACHE_ENV", "cache_dir"]
