"""The exact verifier: the judge of every planner.

:func:`verify` samples a :class:`~tsa_topp.trajectory.Trajectory` densely (every piece from its
left to its right end, so both sides of an acceleration jump are seen), evaluates the full planning
model (E2–E10, no term dropped, once per sample) and reports, per constraint, the worst value and
how it stands against its limit, plus the boundary conditions, monotonicity and jerk.

Ratios are "worst value as a fraction of the limit": max |τ|/τ_n and max |θ̇|/θ̇_n must be ≤ 1,
min T/T_min must be ≥ 1. A trajectory is *feasible* when each holds within ``tol`` (relative) and
it starts and ends at rest at the transition's end points.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .checks import require_instance, require_int
from .constraints import MotorSpeedConstraint, TensionConstraint, TorqueConstraint
from .errors import InvalidParameterError
from .trajectory import Trajectory
from .transition import POSITION_TOL, Transition

__all__ = ["verify", "VerificationReport", "ConstraintCheck", "DEFAULT_TOL", "POSITION_TOL", "VELOCITY_TOL",
           "piece_reach"]

DEFAULT_TOL = 1e-6
#: Boundary tolerances: far below the 18 µm linear encoder and any firmware resolution (POSITION_TOL
#: [m] is defined in :mod:`tsa_topp.transition`, where the minimum stroke derives from it).
VELOCITY_TOL = 1e-6  # m/s


@dataclass(frozen=True)
class ConstraintCheck:
    """One constraint judged over the dense samples.

    Attributes
    ----------
    name : str — "torque", "speed" or "tension"
    worst : float — worst model value (τ [N·m], θ̇ [rad/s] or T [N]), signed
    limit : float — the bound it is judged against
    ratio : float — worst value as a fraction of the limit
    violation : float — relative excess beyond the limit (≤ 0 when kept)
    t_worst, X_worst : float — where it occurs [s], [m]
    """

    name: str
    worst: float
    limit: float
    ratio: float
    violation: float
    t_worst: float
    X_worst: float


@dataclass(frozen=True)
class VerificationReport:
    """Result of :func:`verify`.

    Attributes
    ----------
    feasible : bool — every constraint within ``tol``, boundary conditions met, monotone
    checks : dict[str, ConstraintCheck]
    boundary : dict[str, float] — |X(0) − X_i| [m], |X(t_f) − X_f| [m], |Ẋ(0)|, |Ẋ(t_f)| [m/s],
        and the end accelerations |Ẍ(0)|, |Ẍ(t_f)| [m/s²] (informative: bang-bang starts with a jump)
    monotone : bool — Ẋ never opposes the direction of the move (beyond VELOCITY_TOL)
    jerk_peak : float — max |X⃛| inside the pieces [m/s³]
    accel_jump_max : float — largest jump of Ẍ across a break [m/s²] (0 for continuous Ẍ)
    duration : float — t_f [s]
    n_samples : int
    tol : float
    sampling_error : dict[str, float] — per constraint, how far the true worst ratio can lie beyond
        the sampled one between two samples of a piece: for a smooth r with its worst between
        samples δ apart the miss is at most max |r''| δ² / 8, and the samples' second difference
        Δ²r ≈ r'' δ²; so each piece can reach its sampled worst ± max |Δ²r| / 8, and this is how far
        the worst of those lies beyond the reported worst (an estimate from the samples, not a
        proof — docs/model.md §4)
    """

    feasible: bool
    checks: dict[str, ConstraintCheck]
    boundary: dict[str, float]
    monotone: bool
    jerk_peak: float
    accel_jump_max: float
    duration: float
    n_samples: int
    tol: float
    problems: tuple[str, ...] = field(default=())
    sampling_error: dict[str, float] = field(default_factory=dict)

    @property
    def margins(self) -> dict[str, float]:
        """Worst value as a fraction of its limit, per constraint."""
        return {k: c.ratio for k, c in self.checks.items()}

    @property
    def max_violation(self) -> float:
        """Largest relative excess over all constraints (≤ 0 when all are kept)."""
        return max(c.violation for c in self.checks.values())

    def summary(self) -> str:
        lines = [f"feasible: {self.feasible}  (t_f = {self.duration * 1e3:.3f} ms, {self.n_samples} samples)"]
        for c in self.checks.values():
            lines.append(
                f"  {c.name:8s} worst {c.worst:+.6g} vs limit {c.limit:.6g}: ratio {c.ratio:.6f} "
                f"at t = {c.t_worst * 1e3:.2f} ms"
            )
        lines += [f"  problem: {p}" for p in self.problems]
        return "\n".join(lines)


def piece_reach(signed: np.ndarray, ratio: np.ndarray, upper: bool) -> float:
    """The worst ratio a constraint can reach between samples, from samples laid out one piece per
    row (shape (pieces, m ≥ 3)): per piece the sampled worst ± max|Δ²| / 8 of the *signed* quantity
    over its limit (the δ²/8 curvature bound of docs/model.md §4; |τ| has a kink where τ crosses
    zero, far from its worst), the worst of those over the pieces. One definition for every
    device's verifier (:func:`verify`, :func:`tsa_topp.pair.verify_pair`)."""
    miss = np.max(np.abs(signed[:, 2:] - 2.0 * signed[:, 1:-1] + signed[:, :-2]), axis=1) / 8.0
    if upper:
        return float(np.max(np.max(ratio, axis=1) + miss))
    return float(np.min(np.min(ratio, axis=1) - miss))


def verify(
    trajectory: Trajectory,
    transition: Transition | None = None,
    tol: float = DEFAULT_TOL,
    min_samples: int = 20000,
) -> VerificationReport:
    """Judge a trajectory against the exact model and limits.

    Parameters
    ----------
    trajectory : Trajectory
    transition : Transition, optional — the move to judge the motion X(t) against; defaults to
        ``trajectory.transition``. Pass the requested move to judge a planner by what it was asked
        for, not by what its plan says: the model is evaluated with *this* transition's device
        parameters and friction sign, the limits and boundary conditions are this transition's
    tol : float — relative tolerance on each constraint
    min_samples : int — lower bound on the number of samples (each piece gets ≥ 5)

    Returns
    -------
    VerificationReport
    """
    require_instance("trajectory", trajectory, Trajectory)
    tr = trajectory.transition if transition is None else require_instance("transition", transition, Transition)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0.0 <= tol < 1.0:
        raise InvalidParameterError(f"tol = {tol!r} must be a number in [0, 1)")
    require_int("min_samples", min_samples, 1)
    if tr != trajectory.transition:  # the same pieces, evaluated with the judged move's device and sign
        trajectory = Trajectory(tr, trajectory.breaks, trajectory.coeffs, trajectory.info)
    lim, d = tr.limits, tr.direction
    # (constraint, worst is the largest ratio, the model quantity reported, its limit)
    judged = ((TorqueConstraint(lim), True, "torque", lim.max_torque),
              (MotorSpeedConstraint(lim), True, "theta_dot", lim.max_speed),
              (TensionConstraint(lim), False, "tension", lim.min_tension))
    con_limit = {con.name: limit for con, _, _, limit in judged}
    # reductions over the samples block by block (Trajectory.dense_blocks: small blocks keep the
    # call's memory small), with the semantics of one reduction over all of them: the first worst
    # sample wins, NaN is the worst (np.argmax and np.argmin pick it) and propagates through min, max
    worst: dict[str, tuple] = {}
    # per constraint, the worst of (a piece's sampled worst ± its curvature bound) over the pieces
    reach = {con.name: (-np.inf if upper else np.inf) for con, upper, *_ in judged}
    n_samples, min_along, jerk_peak = 0, np.inf, 0.0
    for blk in trajectory.dense_blocks(min_samples):
        for con, upper, quantity, _ in judged:
            ratio = con.ratio(blk.state)
            if ratio.ndim == 2 and ratio.shape[1] > 2:  # rows are pieces
                r_reach = piece_reach(getattr(blk.state, quantity) / con_limit[con.name], ratio, upper)
                reach[con.name] = max(reach[con.name], r_reach) if upper else min(reach[con.name], r_reach)
            i = int(np.argmax(ratio)) if upper else int(np.argmin(ratio))
            r, best = float(ratio.flat[i]), worst.get(con.name)
            if best is None or (not np.isnan(best[0]) and (np.isnan(r) or (r > best[0] if upper else r < best[0]))):
                worst[con.name] = (r, float(getattr(blk.state, quantity).flat[i]), float(blk.t.flat[i]),
                                   float(blk.X.flat[i]))
        n_samples += blk.t.size
        min_along = np.minimum(min_along, np.min(d * blk.Xd))
        jerk_peak = np.maximum(jerk_peak, np.max(np.abs(blk.Xddd)))

    checks: dict[str, ConstraintCheck] = {}
    problems: list[str] = []
    for con, upper, _, limit in judged:
        r, value, t_worst, X_worst = worst[con.name]
        viol = r - 1.0 if upper else 1.0 - r
        checks[con.name] = ConstraintCheck(con.name, value, limit, r, viol, t_worst, X_worst)
        if viol > tol:
            problems.append(f"{con.name} ratio {r:.9g} breaks its limit at t = {t_worst:.6g} s")

    tf = trajectory.duration
    # one-sided values at the breaks, from the pieces' coefficients (not the samples, whose last
    # time in a piece may round one ulp below its break)
    (X_first, X_last), (Xd_first, Xd_last), (Xdd_first, Xdd_last) = (trajectory.piece_ends(k) for k in range(3))
    boundary = {
        "start_position_m": abs(X_first[0] - tr.start),
        "goal_position_m": abs(X_last[-1] - tr.goal),
        "start_velocity_m_s": abs(Xd_first[0]),
        "goal_velocity_m_s": abs(Xd_last[-1]),
        "start_acceleration_m_s2": abs(Xdd_first[0]),
        "goal_acceleration_m_s2": abs(Xdd_last[-1]),
    }
    for key in ("start_position_m", "goal_position_m"):
        if boundary[key] > POSITION_TOL:
            problems.append(f"{key} error {boundary[key]:.3g} m exceeds {POSITION_TOL:g} m")
    for key in ("start_velocity_m_s", "goal_velocity_m_s"):
        if boundary[key] > VELOCITY_TOL:
            problems.append(f"{key} error {boundary[key]:.3g} m/s exceeds {VELOCITY_TOL:g} m/s")
    min_along = float(min_along)
    monotone = bool(min_along >= -VELOCITY_TOL)
    if not monotone:
        problems.append(f"motion reverses: min sgn(Δ)·Ẋ = {min_along:.3g} m/s")

    # acceleration jumps across breaks: start of piece i+1 against the end of piece i
    jump = float(np.max(np.abs(Xdd_first[1:] - Xdd_last[:-1]))) if Xdd_first.size > 1 else 0.0
    return VerificationReport(
        feasible=not problems,
        checks=checks,
        boundary=boundary,
        monotone=monotone,
        jerk_peak=float(jerk_peak),
        accel_jump_max=jump,
        duration=tf,
        n_samples=n_samples,
        tol=tol,
        problems=tuple(problems),
        sampling_error={k: max(0.0, abs(reach[k] - checks[k].ratio)) if np.isfinite(reach[k]) else 0.0
                        for k in checks},
    )
