r"""Exact phase-plane time-optimal plan (bang-bang), the reference t_f* of the project.

Reachability on a grid s_k (K intervals uniform in the motor angle θ, the end intervals split
geometrically: :func:`~tsa_topp.constraints.theta_uniform_grid`) in the (s, x = ṡ²) plane with
s̈ = u_k constant on each interval, so x_{k+1} = x_k + 2 u_k Δs_k and the motion is exactly a chain of constant-acceleration
pieces. On every interval u_k must lie in the exact admissible interval
[s̈_min, s̈_max](s, ṡ) of :mod:`tsa_topp.constraints` (quadratic compliance and viscous terms
solved, not linearized) **at both of its ends**, and x ≤ x_max(s) = min(ṡ_max², MVC) at the nodes.

1. Backward pass (maximal deceleration from rest at the goal): the largest x_k from which the
   controllable x_{k+1} ≤ x̄_{k+1} is reachable, x_k = x̄_{k+1} − 2 u Δs with
   u = max(s̈_min(s_k, x_k), s̈_min(s_{k+1}, x̄_{k+1})).
2. Forward pass (maximal acceleration from rest at the start), roofed by the backward curve:
   u_k = min(s̈_max(s_k, x_k), s̈_max(s_{k+1}, x_{k+1}), (x̄_{k+1} − x_k)/(2Δs)).

Each step is implicit (u depends on the x it produces); both passes are the one fold of
:mod:`tsa_topp.reachability`, solved for all nodes at once by Newton sweeps to 1e-13 instead of
node by node in Python (``benchmarks/bench_references.py`` times it). The forward step is its
exact fixed point; until issue 14 it stopped after three decreasing min() iterations, which
undershoot that fixed point wherever s̈_max falls with speed, and made t_f longer by up to ~4e-6
relative on the suite's moves (median 2e-8; ~100 times below the discretization error at K = 2000,
whose first-order convergence is unchanged).

The switch is where the two curves meet; the speed ceiling and the torque MVC are the roof. The
discrete profile converges to the continuous one at first order in Δs (measured in the tests).

Between nodes the constraints are not imposed; :func:`plan_phase_plane` therefore lets
:func:`~tsa_topp.verify.verify` judge the result and, if a bound is exceeded in between, backs the
limits off past the measured excess and re-plans (:mod:`tsa_topp.backoff`; ε is reported).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .constraints import TimeScaling, theta_uniform_grid
from .reachability import solve_fold
from .errors import InfeasibleTransitionError
from .params import Limits
from .plan_info import PlanInfo
from .trajectory import Trajectory
from .transition import Transition
from .backoff import plan_with_backoff
from .checks import require_instance, require_int
from .verify import verify

__all__ = ["PhasePlaneProfile", "phase_plane_profile", "plan_phase_plane", "DEFAULT_GRIDPOINTS", "END_SPLITS",
           "MAX_MARGIN_ROUNDS", "INITIAL_MARGIN", "roof",
           "backward_pass", "forward_pass", "reachable_profile", "NumericEnd", "profile_on", "plan_profiles"]

DEFAULT_GRIDPOINTS = 2000
#: A forward step may end this far below x = 0 (relative to max(x, 1)) before it counts as a stall.
_STALL_TOL = 1e-12
MAX_MARGIN_ROUNDS = 8
#: times the first and the last grid interval are halved towards the ends (constraints.split_ends):
#: leaving and reaching rest, the bounds bind over ever shorter stretches of s
END_SPLITS = 12
#: First back-off. Leaving rest, the torque inside the first pieces exceeds its node values by a
#: relative ~1.3e-5 whatever the grid (measured on the reference and grid transitions; the excess
#: is scale-invariant in the geometric end splits), so starting there saves a second plan on most
#: moves for a t_f longer by ~3e-5 relative, eight times below the K = 2000 discretization error
#: on 5 → 30 mm (on strokes below ~0.5 mm it is the larger one: toppra then plans ~4e-5 faster).
INITIAL_MARGIN = 3e-5


@dataclass(frozen=True)
class PhasePlaneProfile:
    """The discrete time-optimal profile.

    Attributes
    ----------
    s : ndarray, shape (K+1,) — grid
    sd : ndarray, shape (K+1,) — ṡ at the nodes [1/s]
    sdd : ndarray, shape (K,) — s̈ on each interval [1/s²]
    dt : ndarray, shape (K,) — duration of each interval [s]
    sd_ceiling : ndarray, shape (K+1,) — roof sqrt(x_max) (speed ceiling and MVC) [1/s]
    sd_backward : ndarray, shape (K+1,) — maximal-deceleration (controllable) curve [1/s]
    """

    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    dt: np.ndarray
    sd_ceiling: np.ndarray
    sd_backward: np.ndarray

    @property
    def duration(self) -> float:
        return float(np.sum(self.dt))



def roof(ts) -> np.ndarray:
    """x_max per node: the speed ceiling squared, lowered to the MVC where the interval empties.

    ``ts`` is any device's constraints on one grid (:class:`~tsa_topp.constraints.TimeScaling`,
    :class:`~tsa_topp.pair.phase_plane.PairTimeScaling`): ``sd_max()``, ``accel_bounds(sd, index)``,
    ``binding(k, sd, upper)`` and ``where(k)``; the algorithm never knows which device it holds."""
    x_ceil = ts.sd_max() ** 2
    lo, hi = ts.accel_bounds(0.0)
    bad = np.flatnonzero(~(lo <= hi))
    if bad.size:
        k = int(bad[0])
        raise InfeasibleTransitionError(
            f"no admissible acceleration at rest at {ts.where(k)}: "
            f"{ts.binding(k, 0.0, upper=True)} leaves none that {ts.binding(k, 0.0, upper=False)} allows")
    lo, hi = ts.accel_bounds(np.sqrt(x_ceil))
    idx = np.flatnonzero(~(lo <= hi))
    if idx.size:  # bisection on x where the ceiling itself is inadmissible
        a, b = np.zeros(idx.size), x_ceil[idx]
        for _ in range(60):
            mid = 0.5 * (a + b)
            lo, hi = ts.accel_bounds(np.sqrt(mid), idx)
            ok = lo <= hi
            a, b = np.where(ok, mid, a), np.where(ok, b, mid)
        x_ceil = x_ceil.copy()
        x_ceil[idx] = a
    return x_ceil


def backward_pass(ts, x_max: np.ndarray) -> np.ndarray:
    """Maximal-deceleration curve x̄ (shape (K+1,)) from rest at the goal, roofed by ``x_max``.

    The fold (R) of :mod:`~tsa_topp.reachability` walked from the goal with the rate −s̈_min:
    x_k = min(x_max,k, x̄_{k+1} − 2 Δs_k max(s̈_min(s_k, x_k), s̈_min(s_{k+1}, x̄_{k+1}))).
    ``ts`` also gives ``s`` (the grid) and ``sdd_end(upper, reverse=...)`` (one end of the interval
    as a function of ṡ with its slope).
    """
    ds_k = np.diff(ts.s)
    lower = ts.sdd_end(upper=False, reverse=True)

    def rate(sd_from_goal):
        lo, slope = lower(sd_from_goal)
        return -lo, -slope

    ceiling = x_max[::-1].copy()
    ceiling[0] = 0.0  # at rest at the goal
    fold = solve_fold(rate, ceiling, ds_k[::-1])
    if fold.failed is not None:
        k = ds_k.size - fold.failed  # grid index of the first node the goal cannot be reached from
        u = -fold.rate[fold.failed - 1]
        raise InfeasibleTransitionError(
            f"cannot decelerate to rest at the goal: controllable set empty at {ts.where(k)}; the minimum "
            f"admissible s̈ there is {u:.4g} 1/s², set by {ts.binding(k, 0.0, upper=False)}")
    return fold.x[::-1]


def forward_pass(ts, xb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximal-acceleration curve x (shape (K+1,)) from rest at the start, roofed by ``xb``, and
    the constant s̈ of each interval (shape (K,)).

    The fold (R) with the rate s̈_max:
    x_{k+1} = min(x̄_{k+1}, x_k + 2 Δs_k min(s̈_max(s_k, x_k), s̈_max(s_{k+1}, x_{k+1}))).
    """
    ds_k = np.diff(ts.s)
    ceiling = xb.copy()
    ceiling[0] = 0.0  # at rest at the start
    fold = solve_fold(ts.sdd_end(upper=True), ceiling, ds_k, floor_rel=_STALL_TOL)
    x = fold.x
    last = ds_k.size if fold.failed is None else fold.failed  # steps 0 … last-1 are defined
    u = (x[1:last + 1] - x[:last]) / (2.0 * ds_k[:last])
    x0 = np.maximum(x[:last], 0.0)
    lo0 = ts.sdd_end(upper=False, index=slice(0, last))(np.sqrt(x0), slope=False)
    # the s̈ the forward pass takes may undercut s̈_min only by the backward fold's residual
    below = np.flatnonzero(u < lo0 - 1e-6 * np.maximum(1.0, np.abs(lo0)))
    if below.size:
        k = int(below[0])
        raise InfeasibleTransitionError(
            f"forward pass left the controllable set at {ts.where(k)}: s̈ = {u[k]:.4g} below its minimum "
            f"{lo0[k]:.4g} 1/s², set by {ts.binding(k, math.sqrt(x0[k]), upper=False)}")
    if fold.failed is not None:
        k = fold.failed - 1
        raise InfeasibleTransitionError(
            f"the motion stalls before {ts.where(k + 1)}: the largest admissible s̈ there is {u[k]:.4g} 1/s² "
            f"< 0, set by {ts.binding(k + 1, math.sqrt(x0[k]))}")
    xf = np.maximum(x, 0.0)
    return xf, (xf[1:] - xf[:-1]) / (2.0 * ds_k)


class NumericEnd:
    """One end of a device's s̈ interval at fixed grid points as a function of ṡ, with its slope by a
    forward difference: the ``sdd_end`` of a device whose interval has no closed-form slope (the
    pair's projection over its free tension). The slope only steers the fold's Newton sweeps; their
    fixed point is the exact interval's (:mod:`~tsa_topp.reachability`).

    Parameters
    ----------
    ts : object with ``s`` and ``accel_bounds(sd, index)``; upper : bool — s̈_max or s̈_min
    index : slice or int array — which grid points; reverse : bool — from the last to the first
    """

    def __init__(self, ts, upper: bool, index=slice(None), reverse: bool = False):
        idx = np.arange(np.asarray(ts.s).size)[index]
        self._ts, self._upper, self._idx = ts, upper, idx[::-1] if reverse else idx

    def _end(self, sd):
        lo, hi = self._ts.accel_bounds(sd, self._idx)
        return hi if self._upper else lo

    def __call__(self, sd, slope: bool = True):
        sd = np.asarray(sd, dtype=float)
        end = self._end(sd)
        if not slope:
            return end
        h = 1e-7 * (1.0 + np.abs(sd))
        with np.errstate(invalid="ignore"):
            return end, (self._end(sd + h) - end) / h


def reachable_profile(ts) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The discrete time-optimal profile on ``ts``'s grid, for any device's constraints:
    (ṡ at the nodes, s̈ per interval, Δt per interval, the roof x_max, the backward curve x̄).

    Raises InfeasibleTransitionError where the controllable set empties or the motion stalls (the
    message names where, :meth:`where`, and the constraint that binds, :meth:`binding`)."""
    x_max = roof(ts)
    xb = backward_pass(ts, x_max)
    xf, u_k = forward_pass(ts, xb)
    if xf[1] <= 0.0:
        raise InfeasibleTransitionError(
            f"cannot leave rest at {ts.where(0)}: {ts.binding(0, 0.0)} admits no acceleration towards the goal")
    sd = np.sqrt(xf)
    with np.errstate(divide="ignore"):
        dt = 2.0 * np.diff(ts.s) / (sd[:-1] + sd[1:])
    if not np.all(np.isfinite(dt)):
        k = int(np.flatnonzero(~np.isfinite(dt))[0])
        raise InfeasibleTransitionError(f"the profile stalls (ṡ = 0) at {ts.where(k)}, held by {ts.binding(k, 0.0)}")
    return sd, u_k, dt, x_max, xb


def profile_on(ts, cls: type = PhasePlaneProfile, **extra):
    """The discrete time-optimal profile on any device's constraints ``ts`` (:func:`reachable_profile`)
    as a ``cls`` (:class:`PhasePlaneProfile` or a device's subclass, with its ``extra`` fields)."""
    sd, u_k, dt, x_max, xb = reachable_profile(ts)
    return cls(ts.s, sd, u_k, dt, np.sqrt(x_max), np.sqrt(xb), **extra)


def plan_profiles(transition, plan_at: Callable[[Any], Any], what: str, details: dict[str, Any],
                  judge: Callable[[Any], Any] = verify):
    """The verify-driven plan of any device's phase plane: ``plan_at(limits)`` (the move's own limits
    as None) plans on the limits backed off from :data:`INITIAL_MARGIN` until ``judge`` accepts the
    plan (:func:`~tsa_topp.backoff.plan_with_backoff`); its ``info`` is a "phase-plane"
    :class:`~tsa_topp.PlanInfo` with ``details``."""
    t0 = time.perf_counter()
    traj, margin, rounds = plan_with_backoff(lambda m: plan_at(transition.limits.tightened(m) if m else None), what,
                                             margin=INITIAL_MARGIN, max_rounds=MAX_MARGIN_ROUNDS, judge=judge)
    traj.info = PlanInfo("phase-plane", time.perf_counter() - t0, rounds, margin, details=details)
    return traj


def phase_plane_profile(
    transition: Transition, gridpoints: int = DEFAULT_GRIDPOINTS, limits: Limits | None = None
) -> PhasePlaneProfile:
    """Discrete time-optimal (s, ṡ) profile on ``gridpoints`` intervals.

    Parameters
    ----------
    transition : Transition
    gridpoints : int — number of intervals K (≥ 10), uniform in θ; the first and last are split further
    limits : Limits, optional — overrides ``transition.limits`` (used for back-off margins)

    Raises
    ------
    InfeasibleTransitionError — the controllable set empties somewhere along the path.
    PlannerError — the reachability sweeps did not settle (:data:`~tsa_topp.reachability.MAX_SWEEPS`).
    """
    require_instance("transition", transition, Transition)
    s = theta_uniform_grid(transition, require_int("gridpoints", gridpoints, 10), END_SPLITS)
    return profile_on(TimeScaling(transition, s, limits))


def profile_to_trajectory(transition: Transition, prof: PhasePlaneProfile, info: PlanInfo | None = None) -> Trajectory:
    """The constant-acceleration pieces of a profile as a :class:`Trajectory` (exact, degree 2)."""
    breaks = np.concatenate([[0.0], np.cumsum(prof.dt)])
    coeffs = np.vstack([0.5 * prof.sdd, prof.sd[:-1], prof.s[:-1]])
    return Trajectory.from_path_pieces(transition, breaks, coeffs, info)


def plan_phase_plane(transition: Transition, gridpoints: int = DEFAULT_GRIDPOINTS) -> Trajectory:
    """Time-optimal bang-bang plan, feasible in continuous time by the exact verifier.

    Parameters
    ----------
    transition : Transition
    gridpoints : int — number of path intervals K

    Returns
    -------
    Trajectory — ``info`` (:class:`~tsa_topp.PlanInfo`): ``margin`` is the relative back-off that
    made the states between nodes feasible; ``details``: ``gridpoints``.

    Raises
    ------
    InfeasibleTransitionError, PlannerError
    """
    require_instance("transition", transition, Transition)
    require_int("gridpoints", gridpoints, 10)
    return plan_profiles(transition, lambda limits: profile_to_trajectory(
        transition, phase_plane_profile(transition, gridpoints, limits)), "phase-plane",
        {"gridpoints": int(gridpoints)})
