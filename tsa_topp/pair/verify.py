"""The exact verifier of the pair: the judge of every pair planner.

:func:`verify_pair` samples a :class:`~tsa_topp.pair.trajectory.PairTrajectory` densely (every
piece from its left to its right end, both sides of a break seen), evaluates the full pair model
(E20–E22 with E2–E10 per string, nothing linearized) and reports per side the worst value against
its limit — the report shape and tolerances of :func:`tsa_topp.verify`, with the checks
``torque_1, torque_2, speed_1, speed_2, tension_1, tension_2`` (and ``tension_max_i`` when a
T_max is set). Ratios: max |τ_i|/τ_n,i and max |θ̇_i|/θ̇_n,i ≤ 1, min T_i/T_min,i ≥ 1,
max T_i/T_max,i ≤ 1. The ends are reported and judged in string space (ρ q, ρ q̇, ρ q̈) under the
single device's keys and tolerances, so a pair report reads as a single device's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import require_instance, require_int
from ..verify import DEFAULT_TOL, Check, Judge, VerificationReport, check_tol, judge_ends
from .trajectory import PairTrajectory
from .transition import PairTransition

__all__ = ["verify_pair", "PairVerificationReport", "CHECKS"]

#: the checks every report has (``tension_max_i`` join them when that T_max is finite)
CHECKS = ("torque_1", "torque_2", "speed_1", "speed_2", "tension_1", "tension_2")


@dataclass(frozen=True)
class PairVerificationReport(VerificationReport):
    """:class:`~tsa_topp.verify.VerificationReport` of a pair plan, which stands in for it.

    ``boundary``, ``jerk_peak`` and ``accel_jump_max`` have the keys and units of
    :func:`~tsa_topp.verify.verify`, at the strings (Y = ρ q: both strings move by ρ Δq): positions
    [m], velocities [m/s] and accelerations [m/s²] at both ends, judged against the same tolerances,
    max ρ |q⃛| [m/s³] and the largest jump of ρ q̈ across a break [m/s²]. Added: ``torque_jump_max``
    — the largest jump of either motor torque across a break [N·m] (0 when both are continuous) —
    and ``tension_jump_max``, that of T₂ [N].
    """

    torque_jump_max: float = 0.0
    tension_jump_max: float = 0.0


def pair_checks(transition: PairTransition) -> tuple[Check, ...]:
    """The pair's checks (:data:`CHECKS` in that order, then ``tension_max_i`` where T_max,i is set)."""
    sides = transition.limits.sides
    checks = [Check(f"{name}_{i}", f"{quantity}_{i}", getattr(side, limit), upper, f"X_{i}")
              for name, quantity, limit, upper in (("torque", "torque", "max_torque", True),
                                                   ("speed", "theta_dot", "max_speed", True),
                                                   ("tension", "tension", "min_tension", False))
              for i, side in enumerate(sides, 1)]
    return tuple(checks) + tuple(Check(f"tension_max_{i}", f"tension_{i}", t_max, True, f"X_{i}")
                                 for i, t_max in enumerate(transition.limits.max_tensions, 1) if math.isfinite(t_max))


def verify_pair(trajectory: PairTrajectory, transition: PairTransition | None = None, tol: float = DEFAULT_TOL,
                min_samples: int = 20000) -> PairVerificationReport:
    """Judge a pair trajectory against the exact model and limits.

    Parameters
    ----------
    trajectory : PairTrajectory
    transition : PairTransition, optional — defaults to ``trajectory.transition``; pass another to
        judge the same motion under other limits or another pair
    tol : float — relative tolerance on each constraint
    min_samples : int — lower bound on the number of samples (each piece gets ≥ 5)

    Returns
    -------
    PairVerificationReport
    """
    require_instance("trajectory", trajectory, PairTrajectory)
    tr = trajectory.transition if transition is None else require_instance("transition", transition, PairTransition)
    check_tol(tol)
    require_int("min_samples", min_samples, 1)
    if tr is not trajectory.transition:  # judge the same motion under the other move's model
        trajectory = PairTrajectory(tr, trajectory.breaks, trajectory.q_coeffs, trajectory.tension_coeffs)
    smp = trajectory.dense(min_samples)
    # dense() lays the samples out piece by piece, equally many each: one piece per column here
    shape = (smp.t.size // (trajectory.breaks.size - 1), trajectory.breaks.size - 1)
    judge = Judge(pair_checks(tr))
    state = {k: getattr(smp, k).reshape(shape[::-1]).T for k in
             ("torque_1", "torque_2", "theta_dot_1", "theta_dot_2", "tension_1", "tension_2", "X_1", "X_2", "t")}
    judge.add(state, shape, lambda j, k: state["t"][j, k])
    checks, problems, sampling_error = judge.result(tol)

    # the ends and the jumps of q̈ from the pieces' coefficients, as verify does; the ends judged in
    # string space Y = ρ q (|Ẏ_i| = ρ |q̇| on both strings), under the keys and tolerances of verify
    rho, n = tr.params.pulley_radius, trajectory.breaks.size - 1
    (q_first, q_last), (qd_first, qd_last), (qdd_first, qdd_last) = (trajectory.piece_ends(k) for k in range(3))
    boundary, monotone, ends = judge_ends(
        (q_first[0], qd_first[0], qdd_first[0]), (q_last[-1], qd_last[-1], qdd_last[-1]), tr.start, tr.goal,
        float(rho * np.min(tr.direction * smp.qd)), rho,
        lambda v, unit: f" at the strings ({v / rho:.3g} {unit.replace('m', 'rad', 1)} at the joint)")
    jumps = {"qdd": float(np.max(np.abs(qdd_first[1:] - qdd_last[:-1]))) if n > 1 else 0.0,
             "torque": 0.0, "tension": 0.0}
    if n > 1:
        inner = trajectory.breaks[1:-1]
        left, right = trajectory.samples_at(inner, np.arange(n - 1)), trajectory.samples_at(inner, np.arange(1, n))
        jumps["torque"] = float(max(np.max(np.abs(right.torque_1 - left.torque_1)),
                                    np.max(np.abs(right.torque_2 - left.torque_2))))
        jumps["tension"] = float(np.max(np.abs(right.tension_2 - left.tension_2)))
    return PairVerificationReport(
        feasible=not (problems + ends), checks=checks, boundary=boundary, monotone=monotone,
        jerk_peak=rho * float(np.max(np.abs(smp.qddd))), accel_jump_max=rho * jumps["qdd"],
        duration=trajectory.duration, n_samples=int(smp.t.size), tol=tol, problems=tuple(problems + ends),
        torque_jump_max=jumps["torque"], tension_jump_max=jumps["tension"], sampling_error=sampling_error)
