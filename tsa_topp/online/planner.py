"""``plan_online``: a smooth plan of any move from the prepared atlas in well under a millisecond.

The query blends the atlas's neighbouring ``ocp-jerk`` time-scalings (:mod:`.atlas`) and runs the
blended shape at the shortest duration the sampled check (:mod:`.check`) passes, searched by uniform
dilation around the blended duration (:func:`_shortest_duration`: a few checks), and returns it as
cubic pieces (continuous Ẍ, Ẍ = 0 at both ends, like ``ocp-jerk``). Every node's plan is at its
time budget with its limits active, so the blend's shortest feasible duration tracks the exact
plan's t_f more closely than the interpolated t_f does. Rest at both ends and monotone motion are
checked on every blend (:func:`~.check.rest_to_rest_problems`, O(N)), not assumed. Where the atlas
does not cover the move (a twist below its ``min_twist``, a refused corner), no duration of the
search passes or the blend fails that check, the answer is the exact ``ocp-jerk`` plan of the move
(slow, but never a worse guarantee), or its typed refusal.
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import model
from ..checks import require_instance, require_number
from ..errors import InvalidParameterError
from ..plan_info import PlanInfo
from ..trajectory import Trajectory
from ..transition import Transition
from ..status import PlanStatus
from .atlas import DEFAULT_SPEC, AtlasSpec, Blend, get_atlas
from .check import CheckResult, SampledCheck, rest_to_rest_problems

__all__ = ["plan_online", "plan_from_atlas", "AtlasPlan", "trajectory_of", "blend_trajectory", "prepare", "at_rest", "excesses", "extrapolate", "DEFAULT_TIME_BUDGET", "MIN_DILATION", "MAX_DILATION"]

#: the default smoothness: the smoothest plan within 5 % of t_f* (as ``ocp-jerk``)
DEFAULT_TIME_BUDGET = 0.05
#: the range of duration factors (uniform dilation t → t/λ, factor 1/λ) searched around the blended
#: duration; beyond the largest (``max_dilation``, default MAX_DILATION) the exact ``ocp-jerk`` plans
#: the move. 1.1: measured on 300 random moves, 9 % of the blends need more than 1.03 (shapes near
#: the holding-torque edge and on long strokes), and the exact fallback costs ~100x the query
MIN_DILATION, MAX_DILATION = 0.5, 1.1
#: the search stops when the shortest passing factor is known to this relative accuracy, or when a
#: passing duration has its binding bound within this (relative) of its limit
DURATION_TOL = 2e-3
MAX_EVALUATIONS = 6
#: a bracket this narrow (relative) ends the search: DURATION_TOL with room for rounding, since the
#: search itself places a failing factor exactly DURATION_TOL below a passing one, and a tie decided
#: by the last bits would differ between this code and the exported C (:mod:`.export`); the room
#: (1e-3 of it) covers the float build, whose factors carry ~1e-7 relative rounding (1e-9 did not:
#: one move in 300 ended one check later in float)
BRACKET = DURATION_TOL * (1.0 + 1e-3)
_CHECKS = ("sampled", "dense")


def checked_budget(time_budget) -> float:
    from ..ocp.problem import check_budget

    return check_budget(DEFAULT_TIME_BUDGET if time_budget is None else time_budget)


def prepare(params, limits, time_budget: float | None = None, atlas: AtlasSpec = DEFAULT_SPEC,
            progress: Callable[[int, int], None] | None = None):
    """Compute (or read from the cache) the whole atlas of a device; returns the Atlas.

    Parameters
    ----------
    params : TSAParams; limits : Limits
    time_budget : float, optional — as for :func:`plan_online`
    atlas : AtlasSpec — the resolution
    progress : callable, optional — ``progress(done, total)`` [nodes] at the start and after each
        node computed (minutes in all for the default spec); each node is also one INFO line on the
        ``tsa_topp.online`` logger
    """
    return get_atlas(params, limits, checked_budget(time_budget), atlas).prepare(progress)


def trajectory_of(transition: Transition, plan: "AtlasPlan", info: PlanInfo | None = None) -> Trajectory:
    """The :class:`~tsa_topp.Trajectory` of an OK :class:`AtlasPlan` (N cubic pieces).

    Raises
    ------
    InvalidParameterError — the plan is not OK (it has no duration)
    """
    if plan.status != PlanStatus.OK:
        raise InvalidParameterError(f"an atlas plan with status {plan.status.name} has no trajectory")
    return blend_trajectory(transition, plan.blend.coeffs, plan.duration, info)


#: −(3, 2, 1, 0) as a column: T^−(3−j) turns row j of a blend's σ-local coefficients into seconds
_POWERS = -np.arange(3, -1, -1, dtype=float)[:, None]
_POWERS.setflags(write=False)


@functools.lru_cache(maxsize=8)
def _steps(intervals: int) -> np.ndarray:
    """0, 1, …, N (read-only): the breaks of N equal pieces in units of one piece."""
    steps = np.arange(intervals + 1)
    steps.setflags(write=False)
    return steps


def blend_trajectory(transition: Transition, coeffs: np.ndarray, duration: float,
                     info: PlanInfo | None = None) -> Trajectory:
    """The atlas's blend (cubic pieces of s in σ = (t − t_k)/T, shape (4, N)) dilated to ``duration``
    [s], as the Trajectory of ``transition``."""
    N = coeffs.shape[1]
    scale = duration ** _POWERS  # σ = (t − t_k)/T
    # Trajectory.from_path_pieces without its two classmethod hops (every online plan builds one)
    return Trajectory(transition, duration / N * _steps(N), Trajectory.path_coeffs(transition, coeffs * scale), info)


def _violation(bounds: dict) -> float:
    """The largest relative excess of the check's bounds (≤ 0 where every limit is kept)."""
    return max(bounds["torque"] - 1.0, bounds["speed"] - 1.0, 1.0 - bounds["tension"])


def excesses(bounds: dict) -> tuple[float, float, float, int]:
    """The relative excess of each of the check's bounds (torque, speed, tension) and which binds
    (the first largest: the one :func:`_violation` returns)."""
    e = (bounds["torque"] - 1.0, bounds["speed"] - 1.0, 1.0 - bounds["tension"])
    b = 0
    if e[1] > e[b]:
        b = 1
    if e[2] > e[b]:
        b = 2
    return e[0], e[1], e[2], b


def _falls(before: tuple, last: tuple) -> bool:
    """Whether the bound binding at the last failing factor was exceeded more at the one before."""
    b = last[2][3]
    return before[2][b] > last[2][b]


def extrapolate(before: tuple, last: tuple, target: float) -> float:
    """The factor at which the excess e of the bound binding at ``last`` reaches ``target``, e taken
    as a + b/f² through its values at the two failing factors (f0 < f1, e0 > e1); inf where that
    curve never reaches it. ``before`` and ``last``: (factor, violation, :func:`excesses`)."""
    f0, f1, k = before[0], last[0], last[2][3]
    e0, e1 = before[2][k], last[2][k]
    u0, u1 = 1.0 / (f0 * f0), 1.0 / (f1 * f1)
    u = u1 + (u0 - u1) * (target - e1) / (e0 - e1)
    return 1.0 / math.sqrt(u) if u > 0.0 else math.inf


def _sampled_judge(transition: Transition, blend):
    check = SampledCheck(transition, blend.coeffs)

    def judge(duration: float) -> tuple[bool, float, dict, CheckResult]:
        res = check(duration)
        return res.passed, _violation(res.bounds), res.bounds, res
    return judge


def _dense_judge(transition: Transition, blend):
    from ..verify import verify

    def judge(duration: float) -> tuple[bool, float, dict, CheckResult]:
        traj = blend_trajectory(transition, blend.coeffs, duration)
        rep = verify(traj)
        m = rep.margins
        tq = rep.checks["torque"]
        return rep.feasible, _violation(m), m, CheckResult(rep.feasible, m, (tq.worst / tq.limit, tq.X_worst))
    return judge


def at_rest(params, X: float, direction: float) -> tuple[float, float]:
    """(τ [N·m], T [N]) holding the payload at rest at X [m] (a Python float) with the friction
    sign ``direction``: ``model.motor_torque(params, X, 0, 0, direction)`` and ``model.tension(…)``
    bit for bit (tests/tsa_topp/test_online.py), on Python floats.

    :func:`~tsa_topp.model.path_terms` and :func:`~tsa_topp.model.motor_state_from` in their order,
    with the helix on floats (:func:`~tsa_topp.model.helix_on_floats`: the model's ``sqrt`` is
    numpy's, whose scalars make every later operation a numpy one)."""
    p, L, r = params, params.length, params.radius
    twist, axial = model.helix_on_floats(L, 2.0 * L, X)
    J = model.jacobian_on(r, twist, axial)
    dJ = model.jacobian_dx_on(r * L**2, twist, axial)
    dC = model.compliance_dtheta(p, twist / r)
    theta_dot, theta_ddot = model.motor_rates_of(J, dJ, 0.0, 0.0)
    T = model.tension_of(p.mass, p.payload_viscous, p.payload_coulomb, model.load_force(p, X), 0.0, 0.0, direction)
    return model.torque_of(p.inertia, p.motor_viscous, p.motor_coulomb, theta_dot, theta_ddot, J, dC, T,
                           direction), T


def _guess(transition: Transition, f: float, res: CheckResult) -> float:
    """The factor at which the binding bound would just hold, from the check at factor f (a guess,
    never trusted): the speed scales as 1/f; torque and tension as their static value plus a
    dynamic part scaling as 1/f² (the viscous terms scale as 1/f: ignored here)."""
    lim = transition.limits
    b = res.bounds
    need = [b["speed"]]
    r, X = res.torque_worst
    tau, tension = at_rest(transition.params, X, transition.direction)
    s = tau / lim.max_torque
    edge = math.copysign(1.0, r) * (b["torque"] - abs(r)) + r  # the bound, signed like the worst sample
    if abs(math.copysign(1.0, r) - s) > 1e-9:
        need.append(math.sqrt(max((edge - s) / (math.copysign(1.0, r) - s), 1e-6)))
    s_t = tension / lim.min_tension
    if s_t - 1.0 > 1e-9:
        need.append(math.sqrt(max((s_t - b["tension"]) / (s_t - 1.0), 1e-6)))
    return f * max(need) * (1.0 + 0.5 * DURATION_TOL)


def _shortest_duration(transition: Transition, judge, duration: float, max_dilation: float = MAX_DILATION):
    """The shortest duration of the blended shape the judge passes, searched in
    [MIN_DILATION, max_dilation] × ``duration`` to :data:`DURATION_TOL` relative, with at most
    :data:`MAX_EVALUATIONS` judgements; (duration, bounds, evaluations), duration and bounds None
    where none passed.

    Guesses come from the bounds (:func:`_guess`) until a failing and a passing factor bracket the
    edge, then regula falsi on the violation; a passing factor whose binding bound is within
    DURATION_TOL of its limit ends the search (typically after two checks). Only a factor the
    judge passed is returned. The secants aim at a violation of −DURATION_TOL/2, the middle of the
    band that ends the search, not at its edge: regula falsi on the violation once a factor passed;
    while none did, the excess of the bound that binds at the last failing factor, through its
    values at the last two, as a + b/f² (a torque's or a tension's dynamic part scales as 1/f²),
    not the violation on a line: the violation's binding bound may change between the two (the
    tension at the first, the torque at the second) and near the holding-torque edge it falls
    ever slower with f. Measured on bench_online.py's 1,000 moves, the moves that took four checks
    went from 19 (the line on the violation) to 4.
    """
    # (factor, violation, excesses) of the longest failing, (factor, violation, bounds) of the shortest passing
    fail = hold = None
    fail_before = None  # the failing (factor, violation, excesses) before ``fail``, while none passed
    target = -0.5 * DURATION_TOL
    f = 1.0
    for n in range(1, MAX_EVALUATIONS + 1):
        passed, v, bounds, res = judge(duration * f)
        if passed and (hold is None or f < hold[0]):
            hold = (f, v, bounds)
        elif not passed and (fail is None or f > fail[0]):
            fail_before, fail = fail, (f, v, excesses(bounds))
        if hold is not None and (hold[0] <= MIN_DILATION or hold[1] >= -DURATION_TOL
                                 or (fail is not None and hold[0] - fail[0] <= BRACKET * hold[0])):
            break
        if hold is None and fail[0] >= max_dilation:
            break
        f_was = f
        if fail is not None and hold is not None:
            (f0, v0), (f1, v1) = fail[:2], hold[:2]
            f = f0 + (f1 - f0) * (v0 - target) / (v0 - v1) if v0 > v1 else 0.5 * (f0 + f1)
            f = min(max(f, f0 + 0.02 * (f1 - f0)), f1 - 0.02 * (f1 - f0))
        elif hold is None and fail_before is not None and _falls(fail_before, fail):
            f = min(extrapolate(fail_before, fail, target), max_dilation)
        else:
            f = min(max(_guess(transition, f, res), MIN_DILATION), max_dilation)
            if hold is not None and f >= hold[0]:
                f = hold[0] * (1.0 - DURATION_TOL)
            if fail is not None and f <= fail[0]:
                f = min(fail[0] * (1.0 + 2.0 * DURATION_TOL), max_dilation)
        if hold is not None and abs(f - f_was) <= 0.25 * DURATION_TOL * f_was:
            break  # the guess stands still: the binding bound is not one the guess models
    return (None, None, n) if hold is None else (duration * hold[0], hold[2], n)


@dataclass(frozen=True)
class AtlasPlan:
    """The atlas path of :func:`plan_online`, the part the exported C computes too (its twin).

    Attributes
    ----------
    status : PlanStatus — OK, or why the atlas gives no plan (NOT_COVERED, CORNER_REFUSED,
        NO_DURATION, NOT_MONOTONE)
    reason : str — the status in words, with the numbers ("" when OK)
    blend : Blend or None — the blended time-scaling (None where the atlas has none)
    duration : float or None — t_f [s] of the plan (OK only)
    bounds : dict or None — the check's bounds at that duration (OK only)
    evaluations : int — checks made by the duration search (0 where it did not run)
    """

    status: PlanStatus
    reason: str
    blend: Blend | None
    duration: float | None = None
    bounds: dict | None = None
    evaluations: int = 0


def plan_from_atlas(transition: Transition, time_budget: float | None = None, atlas: AtlasSpec = DEFAULT_SPEC,
                    check: str = "sampled", max_dilation: float = MAX_DILATION) -> AtlasPlan:
    """The atlas path of :func:`plan_online` alone, without the exact fallback: locate, blend, the
    duration search, the rest-to-rest check; the same decisions as the exported C's
    ``plan_move`` (same status, same number of checks). Options as :func:`plan_online`."""
    return _from_atlas(transition, *_options(transition, time_budget, atlas, check, max_dilation))


def _options(transition, time_budget, atlas, check, max_dilation):
    """(atlas, check, max_dilation) of valid options, or the typed error naming the bad one."""
    require_instance("transition", transition, Transition)
    budget = DEFAULT_TIME_BUDGET if time_budget is None else checked_budget(time_budget)
    if check not in _CHECKS:
        raise InvalidParameterError(f"check = {check!r} is unknown; valid: {', '.join(_CHECKS)}")
    if type(max_dilation) is not float or not 1.0 <= max_dilation <= 2.0:  # the usual case without the calls
        max_dilation = require_number("max_dilation", max_dilation, 1.0)
        if max_dilation > 2.0:
            raise InvalidParameterError(f"max_dilation = {max_dilation} must be in [1, 2]")
    return get_atlas(transition.params, transition.limits, budget, atlas), check, max_dilation


def _from_atlas(transition: Transition, at, check: str, max_dilation: float) -> AtlasPlan:
    blend = at.blend(transition)
    if blend is None:
        if at.locate(transition) is None:
            return AtlasPlan(PlanStatus.NOT_COVERED, "stroke outside the atlas", None)
        return AtlasPlan(PlanStatus.CORNER_REFUSED, "a corner of its cell was refused", None)
    judge = _sampled_judge(transition, blend) if check == "sampled" else _dense_judge(transition, blend)
    found = _shortest_duration(transition, judge, blend.duration, max_dilation)
    if found[0] is None:
        return AtlasPlan(PlanStatus.NO_DURATION, f"no duration up to max_dilation = {max_dilation:g} x the "
                         f"blended one passes the {check} check", blend, evaluations=found[2])
    duration, bounds, evaluations = found
    # the check judges the limits only: rest at both ends and monotone motion are checked here, not
    # taken from how the nodes were made
    shape = rest_to_rest_problems(blend.coeffs, transition.delta, duration)
    if shape:
        return AtlasPlan(PlanStatus.NOT_MONOTONE, f"the blend is not a monotone rest-to-rest move "
                         f"({'; '.join(shape)})", blend, evaluations=evaluations)
    return AtlasPlan(PlanStatus.OK, "", blend, duration, bounds, evaluations)


def plan_online(transition: Transition, time_budget: float | None = None, atlas: AtlasSpec = DEFAULT_SPEC,
                check: str = "sampled", max_dilation: float = MAX_DILATION) -> Trajectory:
    """Plan a smooth rest-to-rest move from the prepared atlas of its device.

    Parameters
    ----------
    transition : Transition
    time_budget : float, optional — b in (0, 10] of the ``ocp-jerk`` plans the atlas holds (the
        smoothest plan with t_f ≤ (1 + b) t_f*); default 0.05. One atlas per budget.
    atlas : AtlasSpec — the atlas resolution (default :data:`~tsa_topp.online.atlas.DEFAULT_SPEC`)
    check : str — ``"sampled"`` (the check of :mod:`.check`, its guarantee tested against the
        dense verify) or ``"dense"`` (:func:`~tsa_topp.verify` itself at each candidate; slower)
    max_dilation : float — in [1, 2]: the longest duration tried, as a factor of the blended one;
        beyond it the exact ``ocp-jerk`` plans the move (1.03 keeps t_f within ~3 % of the exact
        plan's everywhere, at the price of the exact plan's time on ~9 % of moves)

    Returns
    -------
    Trajectory — N cubic pieces with continuous Ẍ. ``info``: method "online"; status (the atlas's
    outcome: OK, NOT_COVERED, CORNER_REFUSED, NO_DURATION or NOT_MONOTONE), source ("atlas" or
    "ocp-jerk", the exact fallback), reason (why the fallback, else ""), rounds (the checks made,
    or the fallback's back-off rounds), margin (0, or the fallback's); ``details``: time_budget,
    dilation (t_f / the blended t_f), blend_duration_s, check, bounds (the check's per-constraint
    bounds at the returned duration), evaluations (checks made), atlas_key; after a fallback
    also the ``ocp-jerk`` details, and its ``warm_start``.

    Raises
    ------
    InvalidParameterError — malformed option (a budget outside (0, 10], an unknown check, a spec
        that is not an AtlasSpec)
    InfeasibleTransitionError, PlannerError — from the exact ``ocp-jerk`` where it plans the move
    """
    t0 = time.perf_counter()
    at, check, max_dilation = _options(transition, time_budget, atlas, check, max_dilation)
    budget = at.time_budget
    fast = _from_atlas(transition, at, check, max_dilation)
    blend, reason = fast.blend, fast.reason
    if fast.status == PlanStatus.OK:
        duration, bounds, evaluations = fast.duration, fast.bounds, fast.evaluations
        traj = blend_trajectory(transition, blend.coeffs, duration)
        traj.info = PlanInfo("online", time.perf_counter() - t0, evaluations, source="atlas", details=dict(
            time_budget=budget, dilation=duration / blend.duration, blend_duration_s=blend.duration,
            check=check, bounds=bounds, evaluations=evaluations, atlas_key=at.key))
        return traj
    from ..ocp import plan_ocp_jerk

    traj = plan_ocp_jerk(transition, atlas.intervals, time_budget=budget)
    exact = traj.info
    traj.info = PlanInfo("online", time.perf_counter() - t0, exact.rounds, exact.margin, fast.status, "ocp-jerk",
                         reason, details={**exact.details, "time_budget": budget, "dilation": 1.0, "check": "dense",
                                          "blend_duration_s": None if blend is None else blend.duration,
                                          "bounds": None, "atlas_key": at.key})
    return traj
