"""The pair's smoothing trade-off: sweep w_x, measure t_f against jerk (:mod:`tsa_topp.ocp.pareto`).

Jerk in string space, X⃛ = ρ q⃛ [m/s³], so the fronts of the pair and of the single device share
their axes; ``jerk_peak`` / ``jerk_sq`` are inf when q̈ jumps (the ``ocp`` variant), the ``_1khz``
measures come from q̈ sampled at the loop rate. :func:`tsa_topp.ocp.knee` picks the knee.
"""
from __future__ import annotations

from typing import Iterable

from ...ocp.pareto import ParetoPoint, jerk_metrics, sweep_front
from ..trajectory import PairTrajectory
from ..transition import PairTransition
from ..verify import verify_pair
from .planner import cached_pair_ocp

__all__ = ["pair_jerk_metrics", "pair_pareto_sweep"]


def pair_jerk_metrics(traj: PairTrajectory, rate_hz: float = 1000.0) -> dict[str, float]:
    """Continuous-time and 1 kHz string-space jerk of a pair plan, with its ``verify_pair`` verdict."""
    return jerk_metrics(traj, rate_hz, judge=verify_pair, channel="q", coeffs=traj.q_coeffs,
                        scale=traj.transition.params.pulley_radius)


def pair_pareto_sweep(transition: PairTransition, weights: Iterable[float], variant: str = "ocp-jerk",
                      intervals: int = 100, solver: str = "ipopt") -> list[ParetoPoint]:
    """Plan ``transition`` for each w_x (in order, each warm-started from the last): one
    :class:`~tsa_topp.ocp.ParetoPoint` per weight (jerks in m/s³ at the strings, ``accel_jump`` in m/s²)."""
    planner = cached_pair_ocp(transition.params, transition.limits, intervals, variant, solver)
    return sweep_front(planner, transition, [(float(w), None) for w in weights], pair_jerk_metrics)
