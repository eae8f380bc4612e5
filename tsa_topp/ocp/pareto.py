"""The smoothing trade-off: sweep w_x, measure t_f against jerk, find the knee.

Jerk metrics, both variants alike:

* ``jerk_peak`` / ``jerk_sq`` — continuous time, max |X⃛| [m/s³] and ∫ X⃛² dt [m²/s⁵] of the
  returned polynomials; **inf** when Ẍ jumps (the ``ocp`` variant's piecewise-constant s̈ has
  Dirac jerks at every break);
* ``jerk_peak_1khz`` / ``jerk_sq_1khz`` — the same from the acceleration sampled at the 1 kHz loop
  rate (finite differences), which is what a controller feeding τ* forward actually sees; finite for
  both variants, so the two fronts can be drawn on one plot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np

from ..errors import InvalidParameterError
from ..transition import Transition
from ..verify import verify

__all__ = ["ParetoPoint", "pareto_sweep", "sweep_front", "jerk_metrics", "knee", "JUMP_TOL"]

#: Ẍ jumps below this [m/s²] count as continuous (solver round-off at the breaks)
JUMP_TOL = 1e-6


@dataclass(frozen=True)
class ParetoPoint:
    """One plan of a sweep.

    Attributes
    ----------
    weight : float — w_x (NaN for a point of a budget sweep)
    duration : float — t_f [s]
    jerk_peak, jerk_sq : float — max |X⃛| [m/s³], ∫ X⃛² dt [m²/s⁵] (inf if Ẍ jumps)
    jerk_peak_1khz, jerk_sq_1khz : float — the same from 1 kHz samples of Ẍ
    accel_jump : float — largest jump of Ẍ across a break [m/s²]
    feasible : bool — verify() verdict
    iterations : int — solver iterations
    plan_time : float — wall time of the plan [s]
    time_budget : float or None — b of a budget sweep (None for a weight sweep)
    """

    weight: float
    duration: float
    jerk_peak: float
    jerk_sq: float
    jerk_peak_1khz: float
    jerk_sq_1khz: float
    accel_jump: float
    feasible: bool
    iterations: int
    plan_time: float
    time_budget: float | None = None


def jerk_metrics(traj, rate_hz: float = 1000.0, *, judge: Callable = verify, channel: str = "X",
                 coeffs: np.ndarray | None = None, scale: float = 1.0) -> dict[str, float]:
    """Continuous-time and sampled jerk measures of a plan (see the module docstring), with the
    verdict of its device's verifier.

    Parameters
    ----------
    traj : a plan (``dense``, ``sample``, ``breaks``, ``degree``)
    rate_hz : float — the loop rate of the sampled measures [Hz]
    judge : callable — the device's verifier (default :func:`~tsa_topp.verify.verify`)
    channel : str — the sampled coordinate whose derivatives are read (``"X"``: samples ``Xdd``, ``Xddd``)
    coeffs : ndarray, optional — the coordinate's piece coefficients (default ``traj.coeffs``)
    scale : float — payload motion per unit of the coordinate (the pair's ρ: jerk at the strings);
        the verifier's ``accel_jump_max`` is in payload units already
    """
    rep = judge(traj)
    coeffs = traj.coeffs if coeffs is None else coeffs
    if rep.accel_jump_max > JUMP_TOL:
        peak, sq = np.inf, np.inf
    else:
        smp = traj.dense(min_samples=20000)
        peak = float(np.max(np.abs(scale * getattr(smp, channel + "ddd"))))
        if traj.degree == 3:  # constant jerk 6 c_0 per piece: exact integral
            sq = float(np.sum((6.0 * scale * coeffs[0]) ** 2 * np.diff(traj.breaks)))
        else:
            sq = float(np.trapezoid((scale * getattr(smp, channel + "ddd")) ** 2, smp.t))
    smp = traj.sample(rate_hz)
    dj = np.diff(scale * getattr(smp, channel + "dd")) * rate_hz
    return dict(
        jerk_peak=peak, jerk_sq=sq, jerk_peak_1khz=float(np.max(np.abs(dj))),
        jerk_sq_1khz=float(np.sum(dj**2) / rate_hz), accel_jump=rep.accel_jump_max,
        feasible=rep.feasible,
    )


def pareto_sweep(transition: Transition, weights: Iterable[float] | None = None, variant: str = "ocp-jerk",
                 intervals: int = 100, solver: str = "ipopt",
                 budgets: Iterable[float] | None = None) -> list[ParetoPoint]:
    """Plan ``transition`` for each weight, or for each time budget (in the given order, each
    warm-started from the last).

    Parameters
    ----------
    transition : Transition
    weights : iterable of float, optional — w_x values (units of the variant, see :mod:`.problem`)
    variant : str — ``"ocp"`` or ``"ocp-jerk"``
    intervals, solver : as in :func:`~tsa_topp.ocp.plan_ocp`
    budgets : iterable of float, optional — time budgets b (instead of ``weights``): the front in
        the units a user thinks in, t_f = (1 + b) t_f* against smoothness

    Returns
    -------
    list[ParetoPoint], one per weight or budget

    Raises
    ------
    InvalidParameterError — neither or both of ``weights`` and ``budgets``
    """
    from .planner import cached_ocp  # planner imports this module's package

    if (weights is None) == (budgets is None):
        raise InvalidParameterError("pareto_sweep needs either weights or budgets")
    planner = cached_ocp(transition.params, transition.limits, intervals, variant, solver)
    sweep = [(float(w), None) for w in weights] if weights is not None else [(None, float(b)) for b in budgets]
    return sweep_front(planner, transition, sweep, jerk_metrics)


def sweep_front(planner, transition, sweep: Sequence[tuple], metrics: Callable) -> list[ParetoPoint]:
    """Plan ``transition`` with ``planner`` (an OCP planner of any device) for each (weight, budget)
    of ``sweep`` in order, each warm-started from the last, measured by ``metrics(plan)``; a
    budget of None is not passed (a device without time budgets)."""
    out: list[ParetoPoint] = []
    prev = None
    for w, b in sweep:
        traj = planner.solve(transition, w, warm_start=prev, **({} if b is None else {"time_budget": b}))
        m = metrics(traj)
        out.append(ParetoPoint(
            weight=math.nan if w is None else w, duration=traj.duration, iterations=int(traj.info.details["iterations"]),
            plan_time=float(traj.info.plan_time_s), time_budget=b, **m,
        ))
        prev = traj
    return out


def knee(points: Sequence[ParetoPoint], t_ref: float, tolerance: float = 0.05) -> ParetoPoint:
    """The smoothest point (largest weight) whose t_f ≤ (1 + tolerance) t_ref.

    Raises
    ------
    ValueError — no point is that fast.
    """
    ok = [p for p in points if p.duration <= (1.0 + tolerance) * t_ref]
    if not ok:
        raise ValueError(f"no plan within {tolerance:.0%} of t_ref = {t_ref * 1e3:.4g} ms")
    return max(ok, key=lambda p: p.weight)
