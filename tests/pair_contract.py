"""The pair planner contract, checked the same way by the property tests and by the pair soak
(tests/pair_soak.py); modelled on tests/contract.py, whose Outcome and TimeBound it reuses.

For a pair problem, a registered pair planner (:data:`tsa_topp.analysis.registry.PAIR_PLANNERS`)
either

* returns a :class:`~tsa_topp.pair.PairTrajectory` of the requested move (its transition equal to
  the one asked for, field by field) that :func:`~tsa_topp.pair.verify_pair` accepts when judged
  against the requested move (both motors, both strings within 1e-6 relative, at rest at both
  ends, monotone), with finite samples and a duration no shorter than the pair's time-optimal
  limit t_f* minus the pair phase plane's measured discretization error, or
* raises one of the project's typed errors, whose message (one line) names what stopped it.

Anything else is a *violation*.
"""
from __future__ import annotations

import math
import re
from dataclasses import fields

import numpy as np

from tsa_topp import InfeasibleTransitionError, InvalidParameterError, PlannerError, TSAToppError
from tsa_topp.analysis import registry
from tsa_topp.pair import PairTrajectory, PairTransition, pair_profile, verify_pair
from tsa_topp.pair.phase_plane import DEFAULT_GRIDPOINTS

from .contract import Outcome, TimeBound, transition_differences

__all__ = ["pair_time_bound", "run_pair_planner", "PAIR_PLANNER_OPTIONS", "PAIR_ORDERINGS"]

#: Options each pair planner is run with in the contract checks (defaults unless listed).
PAIR_PLANNER_OPTIONS: dict[str, dict] = {name: {} for name in registry.pair_planner_names()}

#: (faster, slower, relative slack): t_f(slower) ≥ t_f(faster)(1 − slack) on a problem both planned.
#: The min-tension policy restricts the optimum's set, so its planner is never faster than the
#: optimal phase plane beyond their discretizations; the OCP at w_x = 0 is not faster than the
#: phase plane beyond that, nor is the jerk OCP. The jerk OCP (w_x > 0) is slower than the published
#: OCP only up to the latter's discretization: on long moves at N = 100 the published OCP (rows at
#: both ends of every interval with a constant s̈) is up to 2.3 % above t_f*, more than the jerk
#: OCP's smoothing costs there (pair soak, seed 2026: ocp-jerk faster on 2 of 479 long moves, by up
#: to 0.67 %; the single device's soak never saw it).
PAIR_ORDERINGS = (
    ("phase-plane", "toppra-min-tension", 0.005),
    ("phase-plane", "ocp", 0.005),
    ("phase-plane", "ocp-jerk", 0.005),
    ("ocp", "ocp-jerk", 0.01),
)

_NAMES = {
    InfeasibleTransitionError: re.compile(r"torque|speed|tension|stall|controllable|admissible|holding"),
    PlannerError: re.compile(r"status|bound|margin|failed|error|Error|row"),
    InvalidParameterError: re.compile(r"must|unknown|outside|nothing to plan|differ"),
}


#: grid of the contract's t_f* bound: half the phase plane's default (the bound stays valid, its
#: error estimate |t(K) − t(2K)| is measured on the move; ~5e-4 relative on the reference move)
BOUND_GRIDPOINTS = DEFAULT_GRIDPOINTS // 2


def pair_time_bound(transition: PairTransition, gridpoints: int = BOUND_GRIDPOINTS) -> TimeBound:
    """t_f of the pair's discrete time-optimal profile at K and 2K (no back-off), first order in
    the grid (tests/tsa_topp/pair/test_phase_plane.py): lower bound t(2K) − 2 |t(K) − t(2K)|."""
    return TimeBound(pair_profile(transition, gridpoints).duration, pair_profile(transition, 2 * gridpoints).duration)


def _judge(name: str, traj, transition: PairTransition, bound: TimeBound | None) -> Outcome:
    if not isinstance(traj, PairTrajectory):
        return Outcome(name, "violation", problems=[f"returned {type(traj).__name__}, not a PairTrajectory"])
    problems = []
    other = transition_differences(transition, traj.transition)
    if other:
        problems.append("planned another move: " + "; ".join(other))
    rep = verify_pair(traj, transition)  # the requested move, whatever the plan says it is
    if not rep.feasible:
        problems.append("verify_pair: " + "; ".join(rep.problems))
    samples = traj.dense(2000)
    bad = [f.name for f in fields(samples) if not np.all(np.isfinite(getattr(samples, f.name)))]
    if bad:
        problems.append(f"non-finite samples of {', '.join(bad)}")
    if not (math.isfinite(traj.duration) and traj.duration > 0):
        problems.append(f"duration {traj.duration!r}")
    if bound is not None and traj.duration < bound.lower:
        problems.append(f"t_f = {traj.duration * 1e3:.6g} ms below the pair's t_f* lower bound "
                        f"{bound.lower * 1e3:.6g} ms")
    return Outcome(name, "violation" if problems else "planned", duration=traj.duration, problems=problems,
                   trajectory=traj)


def run_pair_planner(name: str, transition: PairTransition, bound: TimeBound | None, **options) -> Outcome:
    """Plan ``transition`` with the registered pair planner ``name`` and judge the result."""
    try:
        traj = registry.plan_pair(transition, name, **{**PAIR_PLANNER_OPTIONS.get(name, {}), **options})
    except TSAToppError as exc:
        msg = str(exc)
        kind = next((t for t in _NAMES if isinstance(exc, t)), None)
        if kind is None or "\n" in msg or not _NAMES[kind].search(msg):
            return Outcome(name, "violation", type(exc).__name__, msg,
                           problems=[f"{type(exc).__name__} message names nothing: {msg!r}"])
        return Outcome(name, "refused", type(exc).__name__, msg)
    except Exception as exc:  # noqa: BLE001 — exactly what the contract forbids
        return Outcome(name, "violation", type(exc).__name__, str(exc), problems=[f"raw {type(exc).__name__}: {exc}"])
    return _judge(name, traj, transition, bound)
