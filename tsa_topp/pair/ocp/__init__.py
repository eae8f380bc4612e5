"""The pair's smooth time-optimal OCPs (docs/model.md §6.5), on the OCP scaffolding of :mod:`tsa_topp.ocp`.

- :mod:`.problem` — what is optimized (variants, weights, units)
- :mod:`.transcription` — the pair's stage: its rows, the free tension T₂, its costs
- :mod:`.planner` — the warm start and pieces of T₂, :func:`plan_pair_ocp`, :func:`plan_pair_ocp_jerk`
- :mod:`.pareto` — the w_x sweep (Pareto front t_f vs jerk)
"""
from __future__ import annotations

from .pareto import pair_jerk_metrics, pair_pareto_sweep
from .planner import PairOCPPlanner, cached_pair_ocp, pair_initial_guess, plan_pair_ocp, plan_pair_ocp_jerk
from .problem import DEFAULT_SMOOTHING, PairOCPProblem

__all__ = ["PairOCPPlanner", "PairOCPProblem", "cached_pair_ocp", "pair_initial_guess", "plan_pair_ocp",
           "plan_pair_ocp_jerk", "DEFAULT_SMOOTHING", "pair_pareto_sweep", "pair_jerk_metrics"]
