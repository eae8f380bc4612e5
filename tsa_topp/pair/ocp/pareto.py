"""The pair's smoothing trade-off: sweep w_x, measure t_f against jerk (as :mod:`tsa_topp.ocp.pareto`).

Jerk in string space, X⃛ = ρ q⃛ [m/s³], so the fronts of the pair and of the single device share
their axes; ``jerk_peak`` / ``jerk_sq`` are inf when q̈ jumps (the ``ocp`` variant), the ``_1khz``
measures come from q̈ sampled at the loop rate. :func:`tsa_topp.ocp.knee` picks the knee.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np

from ...ocp.pareto import JUMP_TOL, ParetoPoint
from ..trajectory import PairTrajectory
from ..transition import PairTransition
from ..verify import verify_pair

__all__ = ["pair_jerk_metrics", "pair_pareto_sweep"]


def pair_jerk_metrics(traj: PairTrajectory, rate_hz: float = 1000.0) -> dict[str, float]:
    """Continuous-time and 1 kHz string-space jerk of a pair plan, with its ``verify_pair`` verdict."""
    rep = verify_pair(traj)
    rho = traj.transition.params.pulley_radius
    if rep.accel_jump_max * rho > JUMP_TOL:
        peak, sq = np.inf, np.inf
    else:
        smp = traj.dense(min_samples=20000)
        peak = float(np.max(np.abs(rho * smp.qddd)))
        if traj.degree == 3:  # constant jerk per piece: exact integral
            sq = float(np.sum((6.0 * rho * traj.q_coeffs[0]) ** 2 * np.diff(traj.breaks)))
        else:
            sq = float(np.trapezoid((rho * smp.qddd) ** 2, smp.t))
    smp = traj.sample(rate_hz)
    dj = np.diff(rho * smp.qdd) * rate_hz
    return dict(jerk_peak=peak, jerk_sq=sq, jerk_peak_1khz=float(np.max(np.abs(dj))),
                jerk_sq_1khz=float(np.sum(dj**2) / rate_hz), accel_jump=rep.accel_jump_max * rho,
                feasible=rep.feasible)


def pair_pareto_sweep(transition: PairTransition, weights: Iterable[float], variant: str = "ocp-jerk",
                      intervals: int = 100, solver: str = "ipopt") -> list[ParetoPoint]:
    """Plan ``transition`` for each w_x (in order, each warm-started from the last).

    Returns
    -------
    list[ParetoPoint] — one per weight (jerks in m/s³ at the strings, ``accel_jump`` in m/s²)
    """
    from .planner import get_pair_planner

    planner = get_pair_planner(transition.params, transition.limits, intervals, variant, solver)
    out: list[ParetoPoint] = []
    prev = None
    for w in weights:
        traj = planner.solve(transition, float(w), warm_start=prev)
        out.append(ParetoPoint(weight=float(w), duration=traj.duration, iterations=int(traj.info.details["iterations"]),
                               plan_time=float(traj.info.plan_time_s), **pair_jerk_metrics(traj)))
        prev = traj
    return out
