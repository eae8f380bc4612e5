"""The planner contract, written once for every device and checked the same way by the property
tests (tests/analysis/test_planner_contract.py) and by the soak (tests/support/soak.py).

For a problem of a device (:data:`tsa_topp.analysis.registry.DEVICES`; the spring-return joint is
planned as its equivalent single TSA), a planner registered for it either

* returns a plan *of the requested move* — the device's plan type (:class:`~tsa_topp.Trajectory`,
  :class:`~tsa_topp.pair.PairTrajectory`), its transition equal to the one asked for (start, goal,
  device parameters and limits exactly) — that the device's verifier (:func:`~tsa_topp.verify`,
  :func:`~tsa_topp.pair.verify_pair`) accepts when judged against the requested move (every bound
  within 1e-6 relative, at rest at both ends, monotone), with finite samples and a duration no
  shorter than the time-optimal limit t_f* minus the device's phase plane's measured
  discretization error and no longer than what the planner promises (:data:`UPPER_BOUNDS`, a
  sanity factor for a planner that promises nothing), or
* raises one of the project's typed errors, whose one-line message names what stopped it.

Anything else — a raw exception, ``None``, a plan of another move or for another device, a plan the
verifier rejects, NaN, a plan faster than physics allows or slower than its planner promises — is a
*violation*. What differs between devices is data: :data:`CONTRACTS`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields

import numpy as np

from typing import Any, Callable

from tsa_topp.analysis import registry
from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, PlannerError, Trajectory,
                      Transition, TSAToppError, model, phase_plane_profile, verify)
from tsa_topp.pair import PairTrajectory, PairTransition, pair_profile, verify_pair
from tsa_topp.pair.phase_plane import DEFAULT_GRIDPOINTS as PAIR_GRIDPOINTS
from tsa_topp.phase_plane import DEFAULT_GRIDPOINTS

__all__ = ["Outcome", "TimeBound", "time_bound", "run_planner", "DeviceContract", "CONTRACTS", "contract_of",
           "ORDERINGS", "PAIR_ORDERINGS", "UpperBound", "UPPER_BOUNDS", "SANITY_FACTOR", "upper_bound",
           "names_its_cause", "transition_differences", "bounds_without_a_planner"]

#: t_f orderings on a problem every planner planned, as (faster, slower, relative slack):
#: t_f(slower) ≥ t_f(faster) (1 − slack). toppra is not faster than the phase plane beyond 0.5 %
#: (its rows are inside the exact set); the OCP at w_x = 0 is not faster than either beyond that;
#: the jerk OCP (w_x > 0) is slower than the OCP. How much *slower* toppra may be is its upper
#: bound in :data:`UPPER_BOUNDS` (its grid's discretization error, measured on the move), not a
#: fixed slack: on long strokes from near zero twist that error alone is ~0.8 %.
#: (Every planner is also held between the t_f* bounds by the contract itself.)
ORDERINGS = (
    ("phase-plane", "toppra", 0.005),
    ("phase-plane", "ocp", 0.005),
    ("toppra", "ocp", 0.005),
    ("ocp", "ocp-jerk", 0.0),
)

#: (faster, slower, relative slack) of the pair: t_f(slower) ≥ t_f(faster)(1 − slack) on a problem
#: both planned. The min-tension policy restricts the optimum's set, so its planner is never faster
#: than the optimal phase plane beyond their discretizations; the OCP at w_x = 0 is not faster than
#: the phase plane beyond that, nor is the jerk OCP. The jerk OCP (w_x > 0) is slower than the
#: published OCP only up to the latter's discretization: on long moves at N = 100 the published OCP
#: (rows at both ends of every interval with a constant s̈) is up to 2.3 % above t_f*, more than the
#: jerk OCP's smoothing costs there (pair soak, seed 2026: ocp-jerk faster on 2 of 479 long moves,
#: by up to 0.67 %; the single device's soak never saw it).
PAIR_ORDERINGS = (
    ("phase-plane", "toppra-min-tension", 0.005),
    ("phase-plane", "ocp", 0.005),
    ("phase-plane", "ocp-jerk", 0.005),
    ("ocp", "ocp-jerk", 0.01),
)

#: What a refusal must name: a limit, a quantity of the move, or the solver and its status.
_NAMES = {
    InfeasibleTransitionError: re.compile(r"torque|speed|tension|jerk|stall|controllable|admissible|holding"),
    PlannerError: re.compile(r"status|bound|margin|failed|error|Error|row"),
    InvalidParameterError: re.compile(r"must|unknown|outside|nothing to plan|differ"),
}


@dataclass(frozen=True)
class TimeBound:
    """The discrete time-optimal t_f at K and 2K gridpoints and the lower bound they give.

    The profiles are the phase plane's at the transition's own limits, without the back-off of
    :func:`~tsa_topp.plan_phase_plane` (its margin lengthens t_f by a relative ~1e-5, more than
    the discretization error on short strokes, so it would make a bound that feasible plans beat).
    They converge at first order (tests/tsa_topp/test_phase_plane.py), so the error at 2K is about
    |t(K) − t(2K)|; the bound allows twice that: ``lower = t(2K) − 2 |t(K) − t(2K)|``.
    """

    t_k: float
    t_2k: float

    @property
    def error(self) -> float:
        return abs(self.t_k - self.t_2k)

    @property
    def lower(self) -> float:
        return self.t_2k - 2.0 * self.error

    @property
    def upper(self) -> float:
        """The same bound from above: t_f* ≤ t(2K) + 2 |t(K) − t(2K)| [s]."""
        return self.t_2k + 2.0 * self.error


def time_bound(transition, gridpoints: int | None = None) -> TimeBound:
    """:class:`TimeBound` of a feasible move of any device, at its contract's grid unless
    ``gridpoints`` is given (raises the phase plane's typed errors)."""
    c = contract_of(transition)
    k = c.gridpoints if gridpoints is None else gridpoints
    return TimeBound(c.profile(transition, k).duration, c.profile(transition, 2 * k).duration)


@dataclass(frozen=True)
class UpperBound:
    """What a planner promises about its t_f, as an upper bound on a problem.

    ``t_f ≤ (1 + floor) · t_f*⁺ + (K / N) · 2 |t(K) − t(2K)|  ·[grid]``  and/or
    ``t_f ≤ factor · (1 + b) · t(K)``, where t_f*⁺ = :attr:`TimeBound.upper`, K the bound's grid and
    N the planner's (its ``gridpoints`` option, else ``gridpoints``): a grid planner's discretization
    error is first order, so at N intervals it is K/N times the phase plane's at K, which is
    2 |t(K) − t(2K)| measured on the move (tests/tsa_topp/test_phase_plane.py). ``b`` is the
    planner's time budget (its ``budget_option``, else ``budget``); a budget-based planner run with a
    weight instead promises nothing and gets :data:`SANITY_FACTOR`.

    Attributes
    ----------
    why : str — where the promise comes from (printed with a violation)
    factor : float — multiplies t_f*⁺ (or (1 + b) t(K) for a budget-based planner)
    floor : float — relative allowance of a grid planner (stopping tolerances, back-off margins)
    gridpoints : int or None — the planner's default grid N (None: not a grid planner)
    budget_option : str or None — the option naming its time budget b
    budget : float — b when that option is not given
    """

    why: str
    factor: float = 1.0
    floor: float = 0.0
    gridpoints: int | None = None
    budget_option: str | None = None
    budget: float = 0.0

    def limit(self, bound: TimeBound, options: dict, grid: int = DEFAULT_GRIDPOINTS) -> tuple[float, str]:
        """The bound on t_f [s] for a problem and the options the planner was run with, and why."""
        if self.budget_option is not None:
            if "smoothing_weight" in options and options.get(self.budget_option) is None:
                return SANITY_FACTOR * bound.upper, f"a weight, no time budget: sanity factor {SANITY_FACTOR:g}"
            b = options.get(self.budget_option, self.budget)
            return self.factor * (1.0 + b) * bound.t_k, f"{self.why} (b = {b:g})"
        if self.gridpoints is not None:
            n = options.get("gridpoints", self.gridpoints)
            return ((1.0 + self.floor) * self.factor * bound.upper + grid / n * 2.0 * bound.error,
                    f"{self.why} (N = {n})")
        return self.factor * bound.upper, self.why


#: Upper bound on t_f of any planner not in :data:`UPPER_BOUNDS`, as a multiple of t_f*⁺: no
#: planner of the project but ruckig on µm strokes comes near it (docs/model.md §3).
SANITY_FACTOR = 10.0

#: What each planner promises about t_f (measured numbers: docs/model.md §3 and the commands there).
UPPER_BOUNDS: dict[str, UpperBound] = {
    # the profile at K with the limits backed off by a margin ε ≥ 3e-5: t_f / t_f*⁺ ≤ 1 + 2.6e-4 on
    # 265 random problems (seed 2026), but 1 + 1.8e-3 on a 0.3 mm move ending where the holding
    # torque is 0.9994 τ_n (soak seed 99, #123): there ε is 5 % of the torque left to brake with.
    # The floor 0.5 % is that measured price of the back-off with headroom, not a derived bound:
    # a goal still closer to the holding limit can cost more (the soak is where it would show)
    "phase-plane": UpperBound("phase plane: its grid's first-order error plus 0.5 % for the back-off",
                              floor=5e-3, gridpoints=DEFAULT_GRIDPOINTS),
    # N = 400 intervals: up to 0.59 % above t_f*⁺ on long strokes from near zero twist, 0.53 of the
    # grid term beyond a 0.1 % floor (265 random problems, seed 2026; soak seed 99: at most 0.69 %
    # above the t_f* lower bound over 529 problems); the floor: its 0.1 % re-linearization stopping
    # tolerance plus the back-off's price near the holding limit, as for the phase plane
    "toppra": UpperBound("toppra: its grid's first-order error plus 0.5 % (re-linearization tolerance, back-off)",
                         floor=5e-3, gridpoints=400),
    # the weight-based published OCP at N = 100: 1.0002 … 1.063 t_f* over 1,788 soak problems
    "ocp": UpperBound("ocp (w_x = 0, N = 100): 1.10 t_f* (measured at most 1.063)", factor=1.10),
    # the smoothest plan with t_f ≤ (1 + b) t(K): the budget is a bound of the NLP (IPOPT's bound tolerance)
    "ocp-jerk": UpperBound("ocp-jerk: its time budget, t_f ≤ (1 + b) t_f*(K)", factor=1.0 + 1e-6,
                           budget_option="time_budget", budget=0.05),
    # the blend of ocp-jerk nodes (each within the budget of its own move) dilated by at most
    # max_dilation = 1.1: measured up to 1.067 × ocp-jerk over 200 moves and 1.125 t_f* over 36 soak
    # problems (docs/model.md §7). Stated: (1 + b) × 1.1 × 1.03 of t_f*(K), the budget, the dilation
    # cap and the blend's measured excess over its nodes
    "online": UpperBound("online: (1 + b) × max_dilation 1.1 × 1.03 t_f*(K)", factor=1.1 * 1.03,
                         budget_option="time_budget", budget=0.05),
    # constant limits over the stroke: median 1.22, up to 67 on µm strokes from near zero twist (1,788 soak problems)
    "ruckig": UpperBound("ruckig: 100 t_f* (measured at most 67, on µm strokes near zero twist)", factor=100.0),
}


def upper_bound(name: str, bound: TimeBound, options: dict | None = None,
                upper_bounds: dict[str, UpperBound] = UPPER_BOUNDS) -> tuple[float, str]:
    """Upper bound on t_f [s] of planner ``name`` run with ``options`` on the problem of ``bound``
    (``upper_bounds``: its device's promises, the single device's by default)."""
    spec = upper_bounds.get(name, UpperBound(f"no promise: sanity factor {SANITY_FACTOR:g}", factor=SANITY_FACTOR))
    return spec.limit(bound, options or {})


def transition_differences(requested, got) -> list[str]:
    """What differs between the requested move and a plan's own (empty when they are equal): a
    :class:`~tsa_topp.Transition` or a pair's, field by field (start, goal, params, limits).

    Exact equality: a planner plans the move it was given, so a rounded end or a changed limit is
    another move, however small the change.
    """
    if type(got) is not type(requested):
        return [f"its transition is a {type(got).__name__}, not a {type(requested).__name__}"]
    return [f"{f.name} {getattr(got, f.name)!r} instead of {getattr(requested, f.name)!r}"
            for f in fields(requested) if getattr(got, f.name) != getattr(requested, f.name)]


def names_its_cause(exc: TSAToppError) -> bool:
    """A refusal's message is one line and names a limit, a quantity of the move or the solver."""
    msg = str(exc)
    kind = next((t for t in _NAMES if isinstance(exc, t)), None)
    return kind is not None and "\n" not in msg and bool(_NAMES[kind].search(msg))


def bounds_without_a_planner(transition: Transition, resolution: float = 1e-3) -> tuple[float, float]:
    """Bounds on t_f* [s] computed without any planner of the project.

    Below: the motor must turn θ(X_f) − θ(X_i) (E2) at no more than θ̇_n. Above: the shortest
    rest-to-rest quintic (:func:`tests.support.problems.min_jerk_trajectory`) that :func:`verify` accepts,
    by bisection to ``resolution`` [s] (a feasible plan, so t_f* is at most its duration).
    """
    from .problems import min_jerk_trajectory

    p, lim = transition.params, transition.limits
    lower = abs(float(model.theta_of_x(p, transition.goal) - model.theta_of_x(p, transition.start))) / lim.max_speed
    lo, hi = lower, max(1.0, 4.0 * lower)
    while not verify(min_jerk_trajectory(transition, hi)).feasible:
        lo, hi = hi, 2.0 * hi
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if verify(min_jerk_trajectory(transition, mid)).feasible else (mid, hi)
    return lower, hi


@dataclass
class Outcome:
    """What one planner did with one problem.

    kind : "planned", "refused" or "violation"
    error : name of the typed error of a refusal (or of the raw exception of a violation)
    message : its message
    duration : t_f [s] of a plan
    problems : why it is a violation (empty otherwise)
    """

    planner: str
    kind: str
    error: str = ""
    message: str = ""
    duration: float = math.nan
    problems: list[str] = field(default_factory=list)
    trajectory: Any = None


@dataclass(frozen=True)
class DeviceContract:
    """What the contract reads of a device: everything else is written once.

    Attributes
    ----------
    device : str — the registry's device whose planners plan it (``"single"`` or ``"pair"``)
    transition, trajectory : type — its moves and its plans
    judge : callable ``(plan, transition) -> report`` — its verifier; judge_name its name in a violation
    profile : callable ``(transition, K) -> profile`` — its phase plane (the t_f* bound)
    gridpoints : int — the bound's grid K
    orderings : tuple — (faster, slower, slack) of its planners
    upper_bounds : dict — its planners' promises (a planner not listed: :data:`SANITY_FACTOR`)
    """

    device: str
    transition: type
    trajectory: type
    judge: Callable
    judge_name: str
    profile: Callable
    gridpoints: int
    orderings: tuple
    upper_bounds: dict

    def plan(self, transition, name: str, **options):
        """Plan with the registered planner ``name`` of this device (options it refuses are refused)."""
        return registry.plan(transition, name, **options)


#: The contract of each device the registry plans; the spring-return joint is planned, and judged,
#: as its equivalent single TSA. The pair's t_f* bound is taken at half its phase plane's default
#: grid (the bound stays valid, its error |t(K) − t(2K)| is measured on the move; ~5e-4 relative on
#: the reference move); its planners promise nothing beyond the sanity factor.
CONTRACTS: dict[str, DeviceContract] = {
    "single": DeviceContract("single", Transition, Trajectory, verify, "verify", phase_plane_profile,
                             DEFAULT_GRIDPOINTS, ORDERINGS, UPPER_BOUNDS),
    "pair": DeviceContract("pair", PairTransition, PairTrajectory, verify_pair, "verify_pair", pair_profile,
                           PAIR_GRIDPOINTS // 2, PAIR_ORDERINGS, {}),
}


def contract_of(transition) -> DeviceContract:
    """The contract of the device ``transition`` moves (by its type)."""
    for c in CONTRACTS.values():
        if isinstance(transition, c.transition):
            return c
    raise TypeError(f"no contract for a {type(transition).__name__}")


def _judge_plan(c: DeviceContract, name: str, traj, transition, bound: TimeBound | None, options: dict) -> Outcome:
    if not isinstance(traj, c.trajectory):
        return Outcome(name, "violation", problems=[f"returned {type(traj).__name__}, not a {c.trajectory.__name__}"])
    problems = []
    other = transition_differences(transition, traj.transition)
    if other:
        problems.append("planned another move: " + "; ".join(other))
    rep = c.judge(traj, transition)  # the requested move, whatever the plan says it is
    if not rep.feasible:
        problems.append(f"{c.judge_name}: " + "; ".join(rep.problems))
    samples = traj.dense(2000)
    bad = [f.name for f in fields(samples) if not np.all(np.isfinite(getattr(samples, f.name)))]
    if bad:
        problems.append(f"non-finite samples of {', '.join(bad)}")
    if not (math.isfinite(traj.duration) and traj.duration > 0):
        problems.append(f"duration {traj.duration!r}")
    if bound is not None and traj.duration < bound.lower:
        problems.append(f"t_f = {traj.duration * 1e3:.6g} ms below t_f* lower bound {bound.lower * 1e3:.6g} ms")
    if bound is not None:
        limit, why = upper_bound(name, bound, options, c.upper_bounds)
        if not traj.duration <= limit:
            problems.append(f"t_f = {traj.duration * 1e3:.6g} ms above its upper bound {limit * 1e3:.6g} ms "
                            f"(t_f*⁺ = {bound.upper * 1e3:.6g} ms; {why})")
    kind = "violation" if problems else "planned"
    return Outcome(name, kind, duration=traj.duration, problems=problems, trajectory=traj)


def run_planner(name: str, transition, bound: TimeBound | None, **options) -> Outcome:
    """Plan ``transition`` (of any device) with its device's registered planner ``name`` and judge the result."""
    c = contract_of(transition)
    try:
        traj = c.plan(transition, name, **options)
    except TSAToppError as exc:
        msg = str(exc)
        if not names_its_cause(exc):
            return Outcome(name, "violation", type(exc).__name__, msg,
                           problems=[f"{type(exc).__name__} message names nothing: {msg!r}"])
        return Outcome(name, "refused", type(exc).__name__, msg)
    except Exception as exc:  # noqa: BLE001 — exactly what the contract forbids
        return Outcome(name, "violation", type(exc).__name__, str(exc),
                       problems=[f"raw {type(exc).__name__}: {exc}"])
    return _judge_plan(c, name, traj, transition, bound, options)
