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
from ..errors import InvalidParameterError
from ..verify import DEFAULT_TOL, POSITION_TOL, VELOCITY_TOL, ConstraintCheck, VerificationReport, piece_reach
from .trajectory import PairTrajectory
from .transition import PairTransition

__all__ = ["verify_pair", "PairVerificationReport", "CHECKS"]

#: the checks every report has (``tension_max_i`` join them when that T_max is finite)
CHECKS = ("torque_1", "torque_2", "speed_1", "speed_2", "tension_1", "tension_2")


@dataclass(frozen=True)
class PairVerificationReport(VerificationReport):
    """:class:`~tsa_topp.verify.VerificationReport` of a pair plan, which stands in for it.

    ``boundary`` has the keys and units of :func:`~tsa_topp.verify.verify`, at the strings
    (Y = ρ q: both strings move by ρ Δq): positions [m], velocities [m/s] and accelerations [m/s²]
    at both ends, judged against the same tolerances. ``jerk_peak`` is max |q⃛| [rad/s³],
    ``accel_jump_max`` the largest jump of q̈ across a break [rad/s²] (joint units: ρ times them is
    the strings'). Added: ``torque_jump_max`` — the largest jump of either motor torque across a
    break [N·m] (0 when both are continuous) — and ``tension_jump_max``, that of T₂ [N].
    """

    torque_jump_max: float = 0.0
    tension_jump_max: float = 0.0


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
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0.0 <= tol < 1.0:
        raise InvalidParameterError(f"tol = {tol!r} must be a number in [0, 1)")
    require_int("min_samples", min_samples, 1)
    if tr is not trajectory.transition:  # judge the same motion under the other move's model
        trajectory = PairTrajectory(tr, trajectory.breaks, trajectory.q_coeffs, trajectory.tension_coeffs)
    smp = trajectory.dense(min_samples)
    pieces = trajectory.breaks.size - 1     # dense() lays the samples out piece by piece, equally many each
    checks: dict[str, ConstraintCheck] = {}
    reach: dict[str, float] = {}
    problems: list[str] = []

    def add(name, values, limit, upper: bool, X):
        ratio = (np.abs(values) if upper else values) / limit
        i = int(np.argmax(ratio)) if upper else int(np.argmin(ratio))
        r = float(ratio[i])
        viol = r - 1.0 if upper else 1.0 - r
        checks[name] = ConstraintCheck(name, float(values[i]), float(limit), r, viol, float(smp.t[i]), float(X[i]))
        if viol > tol:
            problems.append(f"{name} ratio {r:.9g} breaks its limit at t = {smp.t[i]:.6g} s")
        rows = (pieces, values.size // pieces)
        if rows[1] > 2:
            reach[name] = piece_reach((values / limit).reshape(rows), ratio.reshape(rows), upper)

    for i, side in enumerate(tr.limits.sides, 1):
        X = getattr(smp, f"X_{i}")
        add(f"torque_{i}", getattr(smp, f"torque_{i}"), side.max_torque, True, X)
        add(f"speed_{i}", getattr(smp, f"theta_dot_{i}"), side.max_speed, True, X)
        add(f"tension_{i}", getattr(smp, f"tension_{i}"), side.min_tension, False, X)
    for i, t_max in enumerate(tr.limits.max_tensions, 1):
        if math.isfinite(t_max):
            add(f"tension_max_{i}", getattr(smp, f"tension_{i}"), t_max, True, getattr(smp, f"X_{i}"))
    checks = {k: checks[k] for k in (*CHECKS, "tension_max_1", "tension_max_2") if k in checks}

    # the ends and the jumps of q̈ from the pieces' coefficients, as verify does; the ends judged in
    # string space Y = ρ q (|Ẏ_i| = ρ |q̇| on both strings), under the keys and tolerances of verify
    tf, rho = trajectory.duration, tr.params.pulley_radius
    (q_first, q_last), (qd_first, qd_last), (qdd_first, qdd_last) = (trajectory.piece_ends(k) for k in range(3))
    boundary = {"start_position_m": rho * abs(q_first[0] - tr.start), "goal_position_m": rho * abs(q_last[-1] - tr.goal),
                "start_velocity_m_s": rho * abs(qd_first[0]), "goal_velocity_m_s": rho * abs(qd_last[-1]),
                "start_acceleration_m_s2": rho * abs(qdd_first[0]), "goal_acceleration_m_s2": rho * abs(qdd_last[-1])}
    for key, tol_end, unit in (("start_position_m", POSITION_TOL, "m"), ("goal_position_m", POSITION_TOL, "m"),
                               ("start_velocity_m_s", VELOCITY_TOL, "m/s"), ("goal_velocity_m_s", VELOCITY_TOL, "m/s")):
        if boundary[key] > tol_end:
            problems.append(f"{key} error {boundary[key]:.3g} {unit} at the strings ({boundary[key] / rho:.3g} "
                            f"{unit.replace('m', 'rad', 1)} at the joint) exceeds {tol_end:g} {unit}")
    d = tr.direction
    monotone = bool(rho * np.min(d * smp.qd) >= -VELOCITY_TOL)
    if not monotone:
        problems.append(f"motion reverses: min sgn(Δq)·q̇ = {np.min(d * smp.qd):.3g} rad/s")

    n = trajectory.breaks.size - 1
    jumps = {"qdd": float(np.max(np.abs(qdd_first[1:] - qdd_last[:-1]))) if n > 1 else 0.0,
             "torque": 0.0, "tension": 0.0}
    if n > 1:
        inner = trajectory.breaks[1:-1]
        left, right = trajectory.samples_at(inner, np.arange(n - 1)), trajectory.samples_at(inner, np.arange(1, n))
        jumps["torque"] = float(max(np.max(np.abs(right.torque_1 - left.torque_1)),
                                    np.max(np.abs(right.torque_2 - left.torque_2))))
        jumps["tension"] = float(np.max(np.abs(right.tension_2 - left.tension_2)))
    return PairVerificationReport(
        feasible=not problems, checks=checks, boundary=boundary, monotone=monotone,
        jerk_peak=float(np.max(np.abs(smp.qddd))), accel_jump_max=jumps["qdd"], duration=tf,
        n_samples=int(smp.t.size), tol=tol, problems=tuple(problems),
        torque_jump_max=jumps["torque"], tension_jump_max=jumps["tension"],
        sampling_error={k: max(0.0, abs(reach[k] - checks[k].ratio)) if np.isfinite(reach.get(k, np.nan)) else 0.0
                        for k in checks},
    )
