"""The planner contract, checked the same way by the property tests and by the soak (tests/soak.py).

For a problem, a registered planner either

* returns a :class:`~tsa_topp.Trajectory` that :func:`~tsa_topp.verify` accepts (every bound within
  1e-6 relative, at rest at both ends, monotone), with finite samples and a duration no shorter
  than the time-optimal limit t_f* minus the phase plane's measured discretization error, or
* raises one of the project's typed errors, whose message names what stopped it.

Anything else — a raw exception, ``None``, a plan the verifier rejects, NaN, a plan faster than
physics allows — is a *violation*.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields

import numpy as np

from tsa_topp.analysis import registry
from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, PlannerError, Trajectory,
                      Transition, TSAToppError, phase_plane_profile, verify)
from tsa_topp.phase_plane import DEFAULT_GRIDPOINTS

__all__ = ["Outcome", "TimeBound", "time_bound", "run_planner", "PLANNER_OPTIONS", "ORDERINGS"]

#: Options each planner is run with in the contract checks (defaults unless listed).
PLANNER_OPTIONS: dict[str, dict] = {name: {} for name in registry.planner_names()}

#: t_f orderings on a problem every planner planned, as (faster, slower, relative slack):
#: t_f(slower) ≥ t_f(faster) (1 − slack). Phase plane and toppra agree within 0.5 %; the OCP at
#: w_x = 0 is not faster than either beyond that; the jerk OCP (w_x > 0) is slower than the OCP.
#: (Every planner is also held above the t_f* lower bound by the contract itself.)
ORDERINGS = (
    ("phase-plane", "toppra", 0.005),
    ("toppra", "phase-plane", 0.005),
    ("phase-plane", "ocp", 0.005),
    ("toppra", "ocp", 0.005),
    ("ocp", "ocp-jerk", 0.0),
)

#: What a refusal must name: a limit, a quantity of the move, or the solver and its status.
_NAMES = {
    InfeasibleTransitionError: re.compile(r"torque|speed|tension|jerk|stall|controllable|admissible"),
    PlannerError: re.compile(r"status|bound|margin|failed|error|Error"),
    InvalidParameterError: re.compile(r"must|unknown|outside|nothing to plan"),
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


def time_bound(transition: Transition, gridpoints: int = DEFAULT_GRIDPOINTS) -> TimeBound:
    """:class:`TimeBound` of a feasible transition (raises the phase plane's typed errors)."""
    return TimeBound(phase_plane_profile(transition, gridpoints).duration,
                     phase_plane_profile(transition, 2 * gridpoints).duration)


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
    trajectory: Trajectory | None = None


def _judge_plan(name: str, traj, bound: TimeBound | None) -> Outcome:
    if not isinstance(traj, Trajectory):
        return Outcome(name, "violation", problems=[f"returned {type(traj).__name__}, not a Trajectory"])
    problems = []
    rep = verify(traj)
    if not rep.feasible:
        problems.append("verify: " + "; ".join(rep.problems))
    samples = traj.dense(2000)
    bad = [f.name for f in fields(samples) if not np.all(np.isfinite(getattr(samples, f.name)))]
    if bad:
        problems.append(f"non-finite samples of {', '.join(bad)}")
    if not (math.isfinite(traj.duration) and traj.duration > 0):
        problems.append(f"duration {traj.duration!r}")
    if bound is not None and traj.duration < bound.lower:
        problems.append(f"t_f = {traj.duration * 1e3:.6g} ms below t_f* lower bound {bound.lower * 1e3:.6g} ms")
    kind = "violation" if problems else "planned"
    return Outcome(name, kind, duration=traj.duration, problems=problems, trajectory=traj)


def run_planner(name: str, transition: Transition, bound: TimeBound | None, **options) -> Outcome:
    """Plan ``transition`` with the registered planner ``name`` and judge the result."""
    try:
        traj = registry.plan(transition, name, **{**PLANNER_OPTIONS.get(name, {}), **options})
    except TSAToppError as exc:
        msg = str(exc)
        kind = next((t for t in _NAMES if isinstance(exc, t)), None)
        if kind is None or "\n" in msg or not _NAMES[kind].search(msg):
            return Outcome(name, "violation", type(exc).__name__, msg,
                           problems=[f"{type(exc).__name__} message names nothing: {msg!r}"])
        return Outcome(name, "refused", type(exc).__name__, msg)
    except Exception as exc:  # noqa: BLE001 — exactly what the contract forbids
        return Outcome(name, "violation", type(exc).__name__, str(exc),
                       problems=[f"raw {type(exc).__name__}: {exc}"])
    return _judge_plan(name, traj, bound)
