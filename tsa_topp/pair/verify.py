"""The exact verifier of the pair: the judge of every pair planner.

:func:`verify_pair` samples a :class:`~tsa_topp.pair.trajectory.PairTrajectory` densely (every
piece from its left to its right end, both sides of a break seen), evaluates the full pair model
(E20–E22 with E2–E10 per string, nothing linearized) and reports per side the worst value against
its limit — the report shape and tolerances of :func:`tsa_topp.verify`, with the checks
``torque_1, torque_2, speed_1, speed_2, tension_1, tension_2`` (and ``tension_max_i`` when a
T_max is set). Ratios: max |τ_i|/τ_n,i and max |θ̇_i|/θ̇_n,i ≤ 1, min T_i/T_min,i ≥ 1,
max T_i/T_max,i ≤ 1. Positions and velocities at the ends are judged in string space (ρ q, ρ q̇)
against the single device's tolerances.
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
    """:class:`~tsa_topp.verify.VerificationReport` of a pair plan.

    ``boundary`` has |q(0) − q_i|, |q(t_f) − q_f| [rad], |q̇| [rad/s] and |q̈| [rad/s²] at both ends;
    ``jerk_peak`` is max |q⃛| [rad/s³], ``accel_jump_max`` the largest jump of q̈ across a break
    [rad/s²]. Added: ``torque_jump_max`` — the largest jump of either motor torque across a break
    [N·m] (0 when both are continuous) — and ``tension_jump_max``, that of T₂ [N].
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

    tf, rho = trajectory.duration, tr.params.pulley_radius
    first, last = np.array([0]), np.array([trajectory.breaks.size - 2])
    q0, qd0, qdd0, _ = (v[0] for v in trajectory.derivatives([0.0], piece=first))
    q1, qd1, qdd1, _ = (v[0] for v in trajectory.derivatives([tf], piece=last))
    boundary = {"start_position_rad": abs(q0 - tr.start), "goal_position_rad": abs(q1 - tr.goal),
                "start_velocity_rad_s": abs(qd0), "goal_velocity_rad_s": abs(qd1),
                "start_acceleration_rad_s2": abs(qdd0), "goal_acceleration_rad_s2": abs(qdd1)}
    for key in ("start_position_rad", "goal_position_rad"):
        if rho * boundary[key] > POSITION_TOL:
            problems.append(f"{key} error {boundary[key]:.3g} rad exceeds {POSITION_TOL / rho:.3g} rad "
                            f"({POSITION_TOL:g} m at the strings)")
    for key in ("start_velocity_rad_s", "goal_velocity_rad_s"):
        if rho * boundary[key] > VELOCITY_TOL:
            problems.append(f"{key} error {boundary[key]:.3g} rad/s exceeds {VELOCITY_TOL / rho:.3g} rad/s")
    d = tr.direction
    monotone = bool(rho * np.min(d * smp.qd) >= -VELOCITY_TOL)
    if not monotone:
        problems.append(f"motion reverses: min sgn(Δq)·q̇ = {np.min(d * smp.qd):.3g} rad/s")

    n = trajectory.breaks.size - 1
    jumps = {"qdd": 0.0, "torque": 0.0, "tension": 0.0}
    if n > 1:
        inner = trajectory.breaks[1:-1]
        left, right = trajectory.samples_at(inner, np.arange(n - 1)), trajectory.samples_at(inner, np.arange(1, n))
        jumps["qdd"] = float(np.max(np.abs(right.qdd - left.qdd)))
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
