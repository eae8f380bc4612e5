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

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable, Sequence

import numpy as np

from . import compiled, model
from .checks import require_instance, require_int
from .errors import InvalidParameterError
from .params import TSAParams
from .trajectory import Trajectory
from .transition import POSITION_TOL, Transition

__all__ = ["verify", "VerificationReport", "ConstraintCheck", "Check", "Judge", "judge_ends", "DEFAULT_TOL",
           "POSITION_TOL", "VELOCITY_TOL", "check_tol", "piece_extremes", "piece_reach"]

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


def piece_extremes(signed: np.ndarray, value: np.ndarray, upper: bool, axis: int = 1
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Per piece, the sampled worst of ``value`` and the curvature bound max|Δ²| / 8 of ``signed``.

    Parameters
    ----------
    signed : ndarray — the signed model quantity, the samples of each piece along ``axis`` (≥ 3)
    value : ndarray — what is judged (|τ|, |θ̇| or T, or their ratios), the same layout
    upper : bool — the worst is the largest (True) or the smallest value
    axis : int — the samples' axis: 1 for one piece per row, 0 for one piece per column

    Returns
    -------
    worst : ndarray — per piece, the max (``upper``) or min of ``value``; NaN where one is NaN
    miss : ndarray — per piece, max|Δ²signed| / 8, how far the quantity can bulge between samples
        δ apart (max |r''| δ² / 8, with the second difference Δ²r ≈ r'' δ²; docs/model.md §4)
    """
    # along the first axis, by slicing (np.diff and np.max cost more in Python than in arithmetic
    # on the short rows of a block)
    if axis != 0:
        signed, value = np.swapaxes(signed, 0, axis), np.swapaxes(value, 0, axis)
    d1 = signed[1:] - signed[:-1]
    miss = np.maximum.reduce(np.abs(d1[1:] - d1[:-1]), axis=0) / 8.0
    return (np.maximum if upper else np.minimum).reduce(value, axis=0), miss


def piece_reach(signed: np.ndarray, ratio: np.ndarray, upper: bool) -> float:
    """The worst ratio a constraint can reach between samples, from samples laid out one piece per
    row (shape (pieces, m ≥ 3)): per piece the sampled worst ± max|Δ²| / 8 of the *signed* quantity
    over its limit (the δ²/8 curvature bound of docs/model.md §4; |τ| has a kink where τ crosses
    zero, far from its worst), the worst of those over the pieces. One definition for every
    device's verifier (:func:`verify` uses its parts, :func:`piece_extremes`;
    :func:`tsa_topp.pair.verify_pair`)."""
    worst, miss = piece_extremes(signed, ratio, upper, axis=1)
    return float(np.max(worst + miss)) if upper else float(np.min(worst - miss))


@dataclass(frozen=True)
class Check:
    """One constraint a device's verifier judges: the worst of a sampled model quantity against its
    limit (the single device's three, the pair's per side; a device lists its own).

    Attributes
    ----------
    name : str — its key in the report ("torque", "tension_1", …)
    quantity : str — the sampled model quantity it reads (``"theta_dot"``, ``"torque_2"``, …)
    limit : float — the bound, in the quantity's unit (N·m, rad/s, N)
    upper : bool — |value| ≤ limit (True) or value ≥ limit (a tension floor)
    at : str — the sampled contraction reported where the worst is (``X_worst``) [m]
    """

    name: str
    quantity: str
    limit: float
    upper: bool
    at: str = "X"


class Judge:
    """The worst sample of each :class:`Check` and the worst it can reach between samples, over
    blocks of dense samples laid out one piece per column (shape (m, pieces)), fed in time order.

    The reductions have the semantics of one reduction over all samples in time order: the first
    worst sample wins, NaN is the worst (np.argmax and np.argmin pick it) and propagates through
    min and max. Every device's verifier judges through it (:func:`verify`,
    :func:`tsa_topp.pair.verify_pair`).
    """

    def __init__(self, checks: Sequence[Check]):
        self.checks = tuple(checks)
        self._worst: dict[str, tuple] = {}
        # per check, the worst of (a piece's sampled worst ± its curvature bound) over the pieces
        self._reach = {c.name: (-np.inf if c.upper else np.inf) for c in self.checks}

    def add(self, state: dict[str, np.ndarray], shape: tuple[int, int], time: Callable[[int, int], float]) -> None:
        """One block: ``state`` maps each check's quantity and contraction to its samples (shape
        ``shape`` = (m, pieces), or one value per piece broadcast along it); ``time(j, k)`` is the
        time [s] of sample j of the block's piece k (asked for the block's worst only)."""
        for c in self.checks:
            signed = state[c.quantity]
            if signed.shape != shape:  # constant along each piece (a linear X(t)'s tension)
                signed = np.broadcast_to(signed, shape)
            # the judged value |τ|, |θ̇| or T, unscaled: the ratio is taken of the worst only, a
            # division by a positive limit keeping the order
            value = np.abs(signed) if c.upper else signed
            piece_worst, miss = piece_extremes(signed, value, c.upper, axis=0)
            if c.upper:
                self._reach[c.name] = max(self._reach[c.name], float((piece_worst + miss).max()) / c.limit)
            else:
                self._reach[c.name] = min(self._reach[c.name], float((piece_worst - miss).min()) / c.limit)
            # the first worst sample in time order: the first worst piece, its first worst sample
            k = int(piece_worst.argmax() if c.upper else piece_worst.argmin())
            j = int(value[:, k].argmax() if c.upper else value[:, k].argmin())
            r, best = float(value[j, k]) / c.limit, self._worst.get(c.name)
            if best is None or (not np.isnan(best[0]) and (np.isnan(r) or (r > best[0] if c.upper else r < best[0]))):
                X = state[c.at]
                self._worst[c.name] = (r, float(signed[j, k]), float(time(j, k)),
                                       float(X[j, k] if X.shape == shape else np.broadcast_to(X, shape)[j, k]))

    def take(self, worst: dict[str, tuple], reach: dict[str, float]) -> None:
        """The same reductions made elsewhere over all the samples (the compiled pass,
        :func:`tsa_topp.compiled.scan_dense`): per check (ratio, signed value, t [s], X [m]) of the
        worst sample and the worst reach, in place of the blocks :meth:`add` would have fed."""
        self._worst = {c.name: tuple(worst[c.name]) for c in self.checks}
        self._reach = {c.name: float(reach[c.name]) for c in self.checks}

    def result(self, tol: float) -> tuple[dict[str, ConstraintCheck], list[str], dict[str, float]]:
        """(the checks of the report, a problem per check broken beyond ``tol``, the sampling error
        of each, :attr:`VerificationReport.sampling_error`)."""
        checks: dict[str, ConstraintCheck] = {}
        problems: list[str] = []
        for c in self.checks:
            r, value, t_worst, X_worst = self._worst[c.name]
            viol = r - 1.0 if c.upper else 1.0 - r
            checks[c.name] = ConstraintCheck(c.name, value, c.limit, r, viol, t_worst, X_worst)
            if viol > tol:
                problems.append(f"{c.name} ratio {r:.9g} breaks its limit at t = {t_worst:.6g} s")
        reach = self._reach
        error = {k: max(0.0, abs(reach[k] - checks[k].ratio)) if math.isfinite(reach[k]) else 0.0 for k in checks}
        return checks, problems, error


def judge_ends(first: Sequence[float], last: Sequence[float], start: float, goal: float, min_along: float,
               scale: float = 1.0, note: Callable[[float, str], str] | None = None
               ) -> tuple[dict[str, float], bool, list[str]]:
    """The boundary conditions and the monotonicity of a motion, judged in payload (or string)
    units by :data:`POSITION_TOL` and :data:`VELOCITY_TOL`, for every device.

    Parameters
    ----------
    first, last : (y, ẏ, ÿ) of the device's coordinate at the start and at the end of the motion
    start, goal : the move's ends in that coordinate
    min_along : min sgn(Δ)·ẏ over the samples, scaled [m/s]
    scale : float — metres of payload (or string) per unit of the coordinate (1; the pair's ρ)
    note : callable, optional — ``note(value, unit)``: words after a broken value in payload units
        (the pair's: the same in joint units)

    Returns
    -------
    boundary : dict — :attr:`VerificationReport.boundary`; monotone : bool; problems : list of str
    """
    ends = ((first, start, "start"), (last, goal, "goal"))
    boundary = {f"{w}_position_m": float(scale * abs(y[0] - target)) for y, target, w in ends}
    boundary |= {f"{w}_velocity_m_s": float(scale * abs(y[1])) for y, _, w in ends}
    boundary |= {f"{w}_acceleration_m_s2": float(scale * abs(y[2])) for y, _, w in ends}
    problems = []
    for kind, unit, bound in (("position", "m", POSITION_TOL), ("velocity", "m/s", VELOCITY_TOL)):
        for w in ("start", "goal"):
            key = f"{w}_{kind}_{unit.replace('/', '_')}"
            if boundary[key] > bound:
                problems.append(f"{key} error {boundary[key]:.3g} {unit}{note(boundary[key], unit) if note else ''} "
                                f"exceeds {bound:g} {unit}")
    monotone = bool(min_along >= -VELOCITY_TOL)
    if not monotone:
        problems.append(f"motion reverses: min sgn(Δ)·Ẋ = {min_along:.3g} m/s{note(min_along, 'm/s') if note else ''}")
    return boundary, monotone, problems


def check_tol(tol) -> float:
    """A verifier's relative tolerance: a number in [0, 1), else InvalidParameterError."""
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0.0 <= tol < 1.0:
        raise InvalidParameterError(f"tol = {tol!r} must be a number in [0, 1)")
    return tol


#: Samples per block of :func:`verify` (whole pieces): each array operation costs a few µs of
#: numpy's own before any arithmetic, so fewer blocks are cheaper, but a block's arrays are
#: allocated afresh and, above glibc's trim threshold, faulted in again on every call (see
#: :meth:`Trajectory.dense_blocks`). 4096 took the least CPU time on the 20k samples of the
#: reference plan (2048 and 8192 both more; ``benchmarks/bench_references.py``).
_BLOCK_SAMPLES = 4096


def _derivatives(coeffs: np.ndarray, orders: int) -> list[np.ndarray]:
    """Coefficients (highest power first, one column per piece) of X and its derivatives up to
    ``orders − 1``, each from the one before as :class:`Trajectory` computes them, so that the
    samples are its values bit for bit."""
    out = [coeffs]
    for _ in range(1, orders):
        c = out[-1]
        deg = c.shape[0] - 1
        out.append(np.zeros((1, c.shape[1])) if deg == 0 else c[:-1] * _powers(deg))
    return out


@lru_cache(maxsize=32)
def _powers(deg: int) -> np.ndarray:
    """deg, deg − 1, …, 1 as a column of floats (an integer multiplier would be cast element by
    element), read-only: made once per degree."""
    out = np.arange(deg, 0, -1, dtype=float)[:, None]
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _fractions(m: int) -> np.ndarray:
    """The samples' positions in a piece, np.linspace(0, 1, m) as a column, read-only: made once
    per density."""
    out = np.linspace(0.0, 1.0, m)[:, np.newaxis]
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _checks(max_torque: float, max_speed: float, min_tension: float) -> tuple[Check, ...]:
    """The single device's three checks for these limits (made once per limits)."""
    return (Check("torque", "torque", max_torque, True), Check("speed", "theta_dot", max_speed, True),
            Check("tension", "tension", min_tension, False))


def _horner(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Σ_k c[k] τ^(deg−k); each row of c (one value per piece) broadcasts along the columns of τ,
    and a constant polynomial stays one value per piece."""
    out = c[0]
    for row in c[1:]:
        out = out * tau + row
    return out


def _numpy_scan(p: TSAParams, d: float, breaks: np.ndarray, coeffs: np.ndarray, frac: np.ndarray, cols: int,
                judge: Judge) -> tuple:
    """The verifier's dense pass with numpy (:func:`tsa_topp.compiled.scan_dense` compiles it):
    the samples block by block of ``cols`` pieces into ``judge``; returns (min sgn(Δ)·Ẋ over the
    samples, max |X⃛|, (X, Ẋ, Ẍ) at the start and at the end of the motion, the largest Ẍ jump
    across a break [m/s²])."""
    coeffs = _derivatives(coeffs, 4)
    n, m = breaks.size - 1, frac.shape[0]
    # reductions over the samples block by block (Judge: as one reduction over all in time order)
    min_along, jerk_peak = np.inf, 0.0
    for first in range(0, n, cols):
        pieces = slice(first, min(first + cols, n))
        start, end = breaks[:-1][pieces], breaks[1:][pieces]
        # t = min(start + frac·h, end), inside the piece so that it is that piece's value, and
        # τ = t − start in place: t itself is recomputed for the worst sample only (the same
        # arithmetic on scalars), so that it does not add to the block's memory
        tau = np.minimum(start + frac * (end - start), end)
        tau -= start
        X, Xd, Xdd, Xddd = (_horner(c[:, pieces], tau) for c in coeffs)
        del tau
        # d = ±1: min(d·Ẋ) without the product
        min_along = np.minimum(min_along, Xd.min() if d > 0 else -Xd.max())
        jerk_peak = np.maximum(jerk_peak, np.abs(Xddd).max())
        _, theta_dot, _, tension, torque = model.motor_state(p, X, Xd, Xdd, d)
        del Xd, Xdd, Xddd
        state = {"torque": torque, "theta_dot": theta_dot, "tension": tension, "X": X}
        judge.add(state, (m, start.size),
                  lambda j, k: min(start[k] + frac[j, 0] * (end[k] - start[k]), end[k]))
        del X, theta_dot, tension, torque, state
    # one-sided values at the breaks, from the pieces' coefficients (as Trajectory.piece_ends; not
    # the samples, whose last time in a piece may round one ulp below its break)
    h_last = breaks[-1] - breaks[-2]
    X_last, Xd_last = (_horner(c[:, -1], h_last) for c in coeffs[:2])
    Xdd_first, Xdd_last = coeffs[2][-1], _horner(coeffs[2], np.diff(breaks))
    # acceleration jumps across breaks: start of piece i+1 against the end of piece i
    jump = float(np.max(np.abs(Xdd_first[1:] - Xdd_last[:-1]))) if Xdd_first.size > 1 else 0.0
    return (min_along, jerk_peak, (coeffs[0][-1, 0], coeffs[1][-1, 0], Xdd_first[0]), (X_last, Xd_last, Xdd_last[-1]),
            jump)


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

    Notes
    -----
    The samples are those of :meth:`Trajectory.dense` (every piece from its left to its right end,
    equally many in each), evaluated with :func:`~tsa_topp.model.motor_state` once per sample.
    They are laid out one piece per column — shape (m, pieces) — in blocks of whole pieces, so that
    every array operation runs along the pieces (contiguous, long) and a piece's own reductions
    (its worst, its second differences) are operations between rows.
    """
    require_instance("trajectory", trajectory, Trajectory)
    tr = trajectory.transition if transition is None else require_instance("transition", transition, Transition)
    check_tol(tol)
    require_int("min_samples", min_samples, 1)
    lim, d, p = tr.limits, tr.direction, tr.params
    judge = Judge(_checks(lim.max_torque, lim.max_speed, lim.min_tension))
    breaks = trajectory.breaks
    n = breaks.size - 1
    m = max(5, int(np.ceil(min_samples / n)))  # as Trajectory.dense(min_samples)
    frac = _fractions(m)
    cols = max(1, _BLOCK_SAMPLES // m)
    # the dense pass compiled, with the same results bit for bit (tsa_topp.compiled); None without numba
    fast = compiled.scan_dense(p, d, breaks, trajectory.coeffs, frac[:, 0], cols,
                               [(c.name, c.quantity, c.upper, c.limit) for c in judge.checks])
    if fast is not None:
        judge.take(fast.worst, fast.reach)
        min_along, jerk_peak, first, last, jump = fast.min_along, fast.jerk_peak, fast.start, fast.end, \
            fast.accel_jump_max
    else:
        min_along, jerk_peak, first, last, jump = _numpy_scan(p, d, breaks, trajectory.coeffs, frac, cols, judge)
    checks, problems, sampling_error = judge.result(tol)
    boundary, monotone, ends = judge_ends(first, last, tr.start, tr.goal, float(min_along))
    problems += ends
    return VerificationReport(
        feasible=not problems,
        checks=checks,
        boundary=boundary,
        monotone=monotone,
        jerk_peak=float(jerk_peak),
        accel_jump_max=jump,
        duration=trajectory.duration,
        n_samples=n * m,
        tol=tol,
        problems=tuple(problems),
        sampling_error=sampling_error,
    )
