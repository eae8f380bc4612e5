"""The one registry of planners by name.

Every planner takes a :class:`~tsa_topp.Transition` plus keyword options and returns a
:class:`~tsa_topp.Trajectory`; the CLI, the report, the notebooks and the tests look planners up
here and nowhere else. An entry names the options it accepts, so a caller gets a typed error for an
option that does not apply instead of having it silently ignored.

One registry, keyed by (device, name) (:data:`REGISTRY`, :data:`DEVICES`): the single TSA lifting a
payload (``"single"``), the antagonistic pair (``"pair"``: a pair planner takes a
:class:`~tsa_topp.pair.PairTransition` and returns a :class:`~tsa_topp.pair.PairTrajectory`) and the
spring-return joint (``"spring-return"``: the single device's planners on its move's
``.transition``, :mod:`tsa_topp.devices.spring_return`). :func:`planner_names` and
:func:`get_planner` take the device; a method of another device is refused naming the device it
plans. :data:`PLANNERS` and :data:`PAIR_PLANNERS` are the single device's and the pair's entries
(views of the one registry), :func:`plan` and :func:`plan_pair` plan on each.
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Mapping
from typing import Any, Callable

from tsa_topp.baselines.ruckig_planner import plan_ruckig
from tsa_topp.baselines.toppra_pair import plan_toppra_pair
from tsa_topp.baselines.toppra_planner import plan_toppra
from tsa_topp import InvalidParameterError, Trajectory, Transition, plan_phase_plane
from tsa_topp.ocp import plan_ocp, plan_ocp_jerk
from tsa_topp.online import plan_online
from tsa_topp.pair import PairTrajectory, PairTransition, plan_pair_phase_plane
from tsa_topp.pair.ocp import plan_pair_ocp, plan_pair_ocp_jerk

__all__ = ["PlannerSpec", "REGISTRY", "DEVICES", "PLANNERS", "planner_names", "get_planner", "plan",
           "PAIR_PLANNERS", "pair_planner_names", "get_pair_planner", "plan_pair"]

#: The devices a planner plans; the spring-return joint is planned by the single device's planners.
DEVICES = ("single", "pair", "spring-return")
_PLANNED_AS = {"single": "single", "pair": "pair", "spring-return": "single"}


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


#: The single device's planners and the pair's (the tables :data:`REGISTRY` reads).
PLANNERS: dict[str, PlannerSpec] = {}
PAIR_PLANNERS: dict[str, PlannerSpec] = {}
_TABLES = {"single": PLANNERS, "pair": PAIR_PLANNERS}


class _Registry(Mapping):
    """Every planner by (device, name), read from the tables (so a test's stand-in in a table is in it)."""

    def __getitem__(self, key: tuple[str, str]) -> PlannerSpec:
        device, name = key
        return _TABLES[device][name]

    def __iter__(self):
        return ((d, n) for d, table in _TABLES.items() for n in table)

    def __len__(self) -> int:
        return sum(len(t) for t in _TABLES.values())


#: Every planner by (device, name); the spring-return joint is planned by the "single" entries.
REGISTRY: Mapping[tuple[str, str], PlannerSpec] = _Registry()


def _register(spec: PlannerSpec, table: dict[str, PlannerSpec] = PLANNERS) -> None:
    table[spec.name] = spec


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
_register(PlannerSpec(
    "online", plan_online, ("time_budget", "atlas", "check", "max_dilation"),
    "ocp-jerk plans of the device prepared once (an atlas, cached on disk), blended for the move and run at the "
    "shortest duration a sampled check passes; the exact ocp-jerk where the atlas does not cover the move",
    smooth=True,
))


_register(PlannerSpec(
    "phase-plane", plan_pair_phase_plane, ("gridpoints",),
    "exact time-optimal bang-bang of the pair, co-contraction chosen by the exact projection (the pair's t_f*)",
), PAIR_PLANNERS)
_register(PlannerSpec(
    "toppra-min-tension", plan_toppra_pair, ("gridpoints", "solver"),
    "baseline: bang-bang by toppra with the lower tension held at T_min (proved conservative linear rows)",
), PAIR_PLANNERS)
_register(PlannerSpec(
    "ocp", plan_pair_ocp, ("intervals", "smoothing_weight", "cocontraction_weight", "solver", "max_iter"),
    "the published smooth OCP for the pair: double integrator on s̈, T₂ free at both ends of every interval",
), PAIR_PLANNERS)
_register(PlannerSpec(
    "ocp-jerk", plan_pair_ocp_jerk,
    ("intervals", "smoothing_weight", "tension_rate_weight", "cocontraction_weight", "solver", "max_iter"),
    "jerk OCP for the pair: triple integrator on s⃛, T₂ a state with its rate penalized, both torques continuous",
    smooth=True,
), PAIR_PLANNERS)


def _device(device: str) -> str:
    if device not in _PLANNED_AS:
        raise InvalidParameterError(f"device {device!r} unknown; valid: {', '.join(DEVICES)}")
    return _PLANNED_AS[device]


def planner_names(device: str = "single") -> list[str]:
    """The names of the planners of ``device`` (one of :data:`DEVICES`), in registry order."""
    return list(_TABLES[_device(device)])


def pair_planner_names() -> list[str]:
    """The pair's planners: :func:`planner_names` ("pair")."""
    return planner_names("pair")


def get_planner(name: str, device: str = "single") -> PlannerSpec:
    """The planner called ``name`` of ``device``; an InvalidParameterError lists the valid names
    and, for a method of another device, names the device it plans."""
    d = _device(device)
    spec = _TABLES[d].get(name) if isinstance(name, str) else None
    if spec is not None:
        return spec
    valid = ", ".join(planner_names(device))
    elsewhere = [dev for dev in DEVICES if _PLANNED_AS[dev] != d and name in _TABLES[_PLANNED_AS[dev]]]
    if elsewhere:
        raise InvalidParameterError(f"method {name!r} does not plan the {device} device (it plans: "
                                    f"{', '.join(elsewhere)}); valid for {device}: {valid}")
    what = "pair planner" if d == "pair" else "planner"
    raise InvalidParameterError(f"unknown {what} {name!r}; valid: {valid}")


def get_pair_planner(name: str) -> PlannerSpec:
    """The pair planner called ``name``: :func:`get_planner` (name, "pair")."""
    return get_planner(name, "pair")


def _call(spec: PlannerSpec, transition: Any, options: dict[str, Any]):
    extra = sorted(set(options) - set(spec.options))
    if extra:
        raise InvalidParameterError(
            f"option(s) {', '.join(extra)} do not apply to method {spec.name!r} "
            f"(accepted: {', '.join(spec.options) or 'none'})"
        )
    return spec.function(transition, **options)


def plan(transition: Transition, method: str, **options: Any) -> Trajectory:
    """Plan ``transition`` with the planner ``method``; options it does not accept are refused."""
    return _call(get_planner(method), transition, options)


def plan_pair(transition: PairTransition, method: str, **options: Any) -> PairTrajectory:
    """Plan a pair move with the pair planner ``method``; options it does not accept are refused."""
    return _call(get_pair_planner(method), transition, options)
