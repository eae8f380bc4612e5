"""The smooth time-optimal OCP planner (docs/model.md §2.4): problem statement, transcription, solve.

The scaffolding every device shares (the pair's OCP, :mod:`tsa_topp.pair.ocp`, adds only its stage
and its options) and the single TSA's planner:

- :mod:`.problem` — what is optimized (variants, weights, units)
- :mod:`.transcription` — multiple shooting into one CasADi nlpsol, built once; a device's :class:`Stage`
- :mod:`.shooting` — warm start, back-off loop, pieces: :class:`ShootingPlanner`
- :mod:`.planner` — the single TSA's :class:`OCPPlanner`, :func:`plan_ocp`, :func:`plan_ocp_jerk`
- :mod:`.pareto` — the w_x sweep (Pareto front t_f vs jerk) and its knee
"""
from __future__ import annotations

from .pareto import ParetoPoint, knee, pareto_sweep
from .planner import (OCPPlanner, OCPSolution, cached_ocp, initial_guess, plan_ocp, plan_ocp_jerk,
                      reference_duration)
from .problem import DEFAULT_SMOOTHING, DEFAULT_TIME_BUDGET, OCPProblem
from .shooting import ShootingPlanner
from .transcription import Stage

__all__ = [
    "OCPPlanner", "OCPSolution", "OCPProblem", "cached_ocp", "initial_guess",
    "plan_ocp", "plan_ocp_jerk", "reference_duration", "DEFAULT_SMOOTHING", "DEFAULT_TIME_BUDGET",
    "pareto_sweep", "ParetoPoint", "knee", "ShootingPlanner", "Stage",
]
