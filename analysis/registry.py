"""The one registry of planners by name.

Every planner takes a :class:`~tsa_topp.Transition` plus keyword options and returns a
:class:`~tsa_topp.Trajectory`; the CLI, the report, the notebooks and the tests look planners up
here and nowhere else. An entry names the options it accepts, so a caller gets a typed error for an
option that does not apply instead of having it silently ignored.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from tsa_topp.baselines.ruckig_planner import plan_ruckig
from tsa_topp.baselines.toppra_planner import plan_toppra
from tsa_topp import InvalidParameterError, Trajectory, Transition, plan_phase_plane
from tsa_topp.ocp import plan_ocp, plan_ocp_jerk

__all__ = ["PlannerSpec", "PLANNERS", "planner_names", "get_planner", "plan"]


@dataclass(frozen=True)
class PlannerSpec:
    """A planner known by name.

    Attributes
    ----------
    name : str — the ``--method`` value
    function : callable ``(transition, **options) -> Trajectory``
    options : tuple[str, ...] — keyword options it accepts
    description : str — one line for ``--help``
    smooth : bool — continuous acceleration (torque) from rest to rest
    """

    name: str
    function: Callable[..., Trajectory]
    options: tuple[str, ...]
    description: str
    smooth: bool = False


PLANNERS: dict[str, PlannerSpec] = {}


def _register(spec: PlannerSpec) -> None:
    PLANNERS[spec.name] = spec


_register(PlannerSpec(
    "phase-plane", plan_phase_plane, ("gridpoints",),
    "exact time-optimal bang-bang by phase-plane integration (the reference t_f*)",
))
_register(PlannerSpec(
    "toppra", plan_toppra, ("gridpoints", "solver", "parametrizer"),
    "bang-bang by toppra (TOPP-RA) with torque/tension as proved conservative linear rows, re-linearized",
))
_register(PlannerSpec(
    "ruckig", plan_ruckig, ("max_jerk",),
    "ruckig jerk-limited profile under constant limits made safe for the TSA, expanded to the verify boundary",
    smooth=True,
))
_register(PlannerSpec(
    "ocp", plan_ocp, ("intervals", "smoothing_weight", "time_budget", "solver", "max_iter"),
    "the published smooth OCP: double integrator on s̈, cost t_f + w_x ∫Ẍ² ds (CasADi, IPOPT/fatrop)",
))
_register(PlannerSpec(
    "ocp-jerk", plan_ocp_jerk, ("intervals", "time_budget", "smoothing_weight", "solver", "max_jerk", "max_iter"),
    "jerk OCP: triple integrator on s⃛, s̈ = 0 at both ends: the smoothest plan (∫X⃛² dt) within a time "
    "budget of t_f* (default 5 %), or cost t_f + w_x ∫X⃛² dt",
    smooth=True,
))


def planner_names() -> list[str]:
    return list(PLANNERS)


def get_planner(name: str) -> PlannerSpec:
    """The planner called ``name``; raises InvalidParameterError listing the valid names."""
    try:
        return PLANNERS[name]
    except KeyError:
        raise InvalidParameterError(
            f"unknown planner {name!r}; valid: {', '.join(PLANNERS)}"
        ) from None


def plan(transition: Transition, method: str, **options: Any) -> Trajectory:
    """Plan ``transition`` with the planner ``method``; options it does not accept are refused."""
    spec = get_planner(method)
    extra = sorted(set(options) - set(spec.options))
    if extra:
        raise InvalidParameterError(
            f"option(s) {', '.join(extra)} do not apply to method {method!r} "
            f"(accepted: {', '.join(spec.options) or 'none'})"
        )
    return spec.function(transition, **options)
