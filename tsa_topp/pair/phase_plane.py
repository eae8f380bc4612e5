r"""Exact phase-plane time-optimal plan of the pair (bang-bang): the pair's reference t_f*.

The single device's algorithm (:mod:`tsa_topp.phase_plane`: roof, backward and forward folds of
:mod:`tsa_topp.reachability`, the verify-driven back-off), on the pair's arrays: along q(s) = q_i +
s Δq, :class:`PairTimeScaling` gives the exact s̈ interval, the projection over the free tension
of :mod:`tsa_topp.pair.constraints` (q̈ = Δq s̈, q̇ = Δq ṡ), and the speed ceiling ṡ ≤ min_i J_i
θ̇_n,i / (ρ |Δq|). What is the pair's own:

* the grid (:func:`rotation_grid`), uniform in the motors' total rotation |θ₁ − θ₁(0)| + |θ₂ −
  θ₂(0)| (fine where either string is near zero twist, where J → 0), end intervals split;
* the free tension T₂ of the plan: at both ends and the middle of every piece the lowest that
  meets every constraint with that piece's s̈ (:func:`~tsa_topp.pair.constraints.lowest_tension`,
  the least co-contraction the motion needs; on the acceleration bound the corner's, the only
  admissible one), quadratic in time per piece (it may jump at a break, as a bang-bang plan's
  torques do). It is smooth in the state except where the constraint that sets it changes (a kink,
  e.g. where string 1 reaches T_min on the deceleration arc): a piece holding such a switch is
  split there first (bisection in time). Measured on the reference move at K = 1000: a linear T₂
  let T₁ = T₂ + ΔT dip 1.8e-4 below T_min, a quadratic straddling the kinks 4.7e-4; split and
  quadratic, the plan keeps every bound within the single device's first back-off.

``policy="min-tension"`` plans the baseline's co-contraction instead (the lower tension held at
T_min, exact, no linearization): the time limit of that policy, which the toppra baseline
approaches from above.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import model
from ..checks import require_instance, require_int
from ..constraints import split_ends
from ..phase_plane import END_SPLITS, NumericEnd, PhasePlaneProfile, plan_profiles, profile_on
from ..errors import InvalidParameterError
from ..plan_info import PlanInfo
from .constraints import POLICIES, LimitValues, accel_interval, binding, joint_nodes, lowest_tension, speed_ceiling
from .model import string_motion
from .params import PairLimits
from .trajectory import PairTrajectory
from .transition import PairTransition, angle_text
from .verify import verify_pair

__all__ = ["PairTimeScaling", "PairProfile", "pair_profile", "plan_pair_phase_plane", "rotation_grid",
           "profile_to_pair_trajectory", "DEFAULT_GRIDPOINTS"]

DEFAULT_GRIDPOINTS = 1000


def rotation_grid(transition: PairTransition, intervals: int, end_splits: int = END_SPLITS) -> np.ndarray:
    """Path parameters uniform in the motors' total rotation, the end intervals halved
    ``end_splits`` times more; shape (intervals + 1 + 2 end_splits,), s_0 = 0, s_end = 1."""
    pp = transition.params
    fine = np.linspace(0.0, 1.0, 16 * intervals + 1)
    q = transition.start + fine * transition.delta
    total = np.zeros_like(fine)
    for i, p in enumerate(pp.strings, 1):
        theta = model.theta_of_x(p, string_motion(pp, i, q, 0.0, 0.0)[0])
        total += np.abs(theta - theta[0])
    s = split_ends(np.interp(np.linspace(0.0, total[-1], intervals + 1), total, fine), end_splits)
    s[0], s[-1] = 0.0, 1.0
    return s


class PairTimeScaling:
    """The pair's constraints on one path grid: the speed ceiling and the exact s̈ interval.

    Parameters
    ----------
    transition : PairTransition
    s : ndarray, shape (K,) — path parameters
    limits : PairLimits, optional — overrides ``transition.limits`` (back-off margins)
    policy : str — "optimal" (the free tension chosen, exact projection) or "min-tension"
    """

    def __init__(self, transition: PairTransition, s: np.ndarray, limits: PairLimits | None = None,
                 policy: str = "optimal"):
        if policy not in POLICIES:
            raise InvalidParameterError(f"co-contraction policy {policy!r} unknown; valid: {', '.join(POLICIES)}")
        self.transition, self.policy = transition, policy
        self.limits = transition.limits if limits is None else limits
        self.s = np.asarray(s, dtype=float)
        self.q = transition.start + self.s * transition.delta
        self.nodes = joint_nodes(transition.params, self.q, transition.direction)
        self.lv = LimitValues.of(self.limits)

    def sd_max(self) -> np.ndarray:
        """Speed ceiling ṡ_max at the nodes, shape (K,)."""
        return speed_ceiling(self.nodes, self.transition.params, self.limits) / abs(self.transition.delta)

    def _to_path(self, lo, hi):
        dq = self.transition.delta
        return (lo / dq, hi / dq) if dq > 0 else (hi / dq, lo / dq)

    def accel_bounds(self, sd, index=slice(None)):
        """Exact (lo, hi) of s̈ at (s[index], sd), arrays; lo > hi where empty."""
        dq = self.transition.delta
        return self._to_path(*accel_interval(self.nodes.at(dq * np.asarray(sd, dtype=float), index), self.lv,
                                             self.policy))

    def sdd_end(self, upper: bool, index=slice(None), reverse: bool = False) -> NumericEnd:
        """One end of :meth:`accel_bounds` as a function of ṡ with its slope (the folds of
        :mod:`tsa_topp.reachability`, through :func:`tsa_topp.phase_plane.reachable_profile`)."""
        return NumericEnd(self, upper, index, reverse)

    def binding(self, k: int, sd: float, upper: bool = True) -> str:
        """The corner that sets the upper (or lower) s̈ bound at node ``k``, named by its limits."""
        dq = self.transition.delta
        return binding(self.nodes.at(dq * sd, slice(k, k + 1)), self.lv, upper == (dq > 0), self.policy)

    def tension(self, s, sd, sdd, which: bool = False):
        """The plan's free tension T₂ [N] at path states (s, ṡ, s̈) (arrays, any s in [0, 1]): the
        least co-contraction that meets every constraint, or the policy's (``which``: with the index
        of the constraint that sets it, :func:`~tsa_topp.pair.constraints.lowest_tension`)."""
        tr = self.transition
        nodes = joint_nodes(tr.params, tr.start + np.asarray(s, dtype=float) * tr.delta, tr.direction)
        return lowest_tension(nodes.at(tr.delta * np.asarray(sd, dtype=float)), self.lv,
                              tr.delta * np.asarray(sdd, dtype=float), self.policy, which)

    def where(self, k: int) -> str:
        return f"q = {angle_text(float(self.q[k]))} (s = {self.s[k]:.4f})"


@dataclass(frozen=True)
class PairProfile(PhasePlaneProfile):
    """The discrete time-optimal profile of a pair move (:class:`tsa_topp.PhasePlaneProfile`), with
    the limits and co-contraction policy it was planned under (the free tension follows from them)."""

    limits: PairLimits
    policy: str


def pair_profile(transition: PairTransition, gridpoints: int = DEFAULT_GRIDPOINTS, limits: PairLimits | None = None,
                 policy: str = "optimal") -> PairProfile:
    """Discrete time-optimal profile of a pair move on ``gridpoints`` intervals (no back-off).

    Parameters
    ----------
    transition : PairTransition
    gridpoints : int — number of intervals K (≥ 10), uniform in the motors' total rotation
    limits : PairLimits, optional — overrides ``transition.limits``
    policy : str — "optimal" or "min-tension" (module docstring)

    Raises
    ------
    InfeasibleTransitionError — the controllable set empties somewhere (the message names where
        and the corner, i.e. the limits, that bind)
    """
    require_instance("transition", transition, PairTransition)
    s = rotation_grid(transition, require_int("gridpoints", gridpoints, 10))
    ts = PairTimeScaling(transition, s, limits, policy)
    return profile_on(ts, PairProfile, limits=ts.limits, policy=policy)  # the single device's algorithm


def _kinks(tension, s0, sd0, u, h) -> np.ndarray:
    """Per piece, the time in (0, h) where the constraint setting T₂ switches (h where none)."""
    def label(tau):
        return tension(s0 + (sd0 + 0.5 * u * tau) * tau, sd0 + u * tau, u)[1]

    first, mid, last = label(0.0 * h), label(0.5 * h), label(h)
    kinked = np.flatnonzero((first != mid) | (mid != last))
    out = h.copy()
    if kinked.size:
        lo, hi = np.zeros(kinked.size), h[kinked]
        args = (s0[kinked], sd0[kinked], u[kinked])
        for _ in range(40):
            tau = 0.5 * (lo + hi)
            same = tension(args[0] + (args[1] + 0.5 * args[2] * tau) * tau, args[1] + args[2] * tau, args[2])[1] \
                == first[kinked]
            lo, hi = np.where(same, tau, lo), np.where(same, hi, tau)
        out[kinked] = hi
    return out


def profile_to_pair_trajectory(transition: PairTransition, prof: PairProfile,
                               info: PlanInfo | None = None) -> PairTrajectory:
    """The constant-acceleration pieces of a profile as a :class:`PairTrajectory`: a piece whose
    free tension switches constraint is split at the switch, T₂ is quadratic on every piece."""
    ts = PairTimeScaling(transition, prof.s, prof.limits, prof.policy)

    def tension(s, sd, u):
        return ts.tension(s, sd, u, which=True)

    s0, sd0, u, h = prof.s[:-1], prof.sd[:-1], prof.sdd, prof.dt
    cut = _kinks(tension, s0, sd0, u, h)
    split = cut < h
    # sub-pieces: every piece from its start (to the kink), and the rest of the split ones
    start = np.concatenate([np.zeros(h.size), cut[split]])
    length = np.concatenate([cut, h[split] - cut[split]])
    owner = np.concatenate([np.arange(h.size), np.flatnonzero(split)])
    order = np.lexsort((start, owner))
    start, length, owner = start[order], length[order], owner[order]
    s_a = s0[owner] + (sd0[owner] + 0.5 * u[owner] * start) * start
    sd_a, u_a = sd0[owner] + u[owner] * start, u[owner]
    T = [tension(s_a + (sd_a + 0.5 * u_a * tau) * tau, sd_a + u_a * tau, u_a)[0]
         for tau in (0.0 * length, 0.5 * length, length)]
    breaks = np.concatenate([[0.0], np.cumsum(length)])
    s_coeffs = np.vstack([0.5 * u_a, sd_a, s_a])
    tl, tm, tr = T
    t_coeffs = np.vstack([2.0 * (tl - 2.0 * tm + tr) / length**2, (4.0 * tm - 3.0 * tl - tr) / length, tl])
    return PairTrajectory.from_path_pieces(transition, breaks, s_coeffs, t_coeffs, info=info)


def plan_pair_phase_plane(transition: PairTransition, gridpoints: int = DEFAULT_GRIDPOINTS,
                          policy: str = "optimal") -> PairTrajectory:
    """Time-optimal bang-bang plan of a pair move, feasible in continuous time by :func:`verify_pair`.

    Parameters
    ----------
    transition : PairTransition
    gridpoints : int — number of path intervals K
    policy : str — "optimal" (the time-optimal co-contraction, the pair's t_f*) or "min-tension"

    Returns
    -------
    PairTrajectory — ``info`` (:class:`~tsa_topp.PlanInfo`): ``margin`` is the relative back-off
    that made the states between nodes feasible; ``details``: ``gridpoints``, ``policy``

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError, PlannerError
    """
    require_instance("transition", transition, PairTransition)
    require_int("gridpoints", gridpoints, 10)  # an unknown policy: refused by the first PairTimeScaling
    return plan_profiles(transition, lambda limits: profile_to_pair_trajectory(
        transition, pair_profile(transition, gridpoints, limits, policy)), "pair phase-plane",
        {"gridpoints": int(gridpoints), "policy": policy}, judge=verify_pair)
