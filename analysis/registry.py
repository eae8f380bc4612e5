"""The planner registry as the CLI, the report, the notebooks and the tests read it.

There is one registry, :mod:`tsa_topp.planners`, keyed by (device, name): the core registers its
planners there and the baselines theirs (through the ``tsa_topp.planners`` entry point, which a
library user's ``tsa_topp.plan`` reads; this module also registers them directly, so the analysis
layer has them even where the package metadata is out of date). This module names that
registry's parts for its callers: :data:`REGISTRY`, :data:`DEVICES`, :func:`planner_names`,
:func:`get_planner` and :func:`plan` (the device taken from the transition's type). Every planner
takes a transition plus keyword options; an option it does not accept is refused with a typed error
instead of being silently ignored. :data:`PLANNERS` and :data:`PAIR_PLANNERS` are the live tables
of the single device's and the pair's planners (the spring-return joint is planned by the single
device's). One verb per concept, for every device: ``plan(pair_move, name)``,
``planner_names("pair")``, ``get_planner(name, "pair")``.
"""
from __future__ import annotations

from tsa_topp.baselines.planners import PLANNERS as BASELINES
from tsa_topp.planners import (REGISTRY, DeviceSpec, PlannerSpec, devices, get_planner, plan, planner_names,
                               planner_table, register)

__all__ = ["PlannerSpec", "DeviceSpec", "REGISTRY", "DEVICES", "PLANNERS", "planner_names", "get_planner", "plan",
           "PAIR_PLANNERS"]

register(BASELINES)  # the same specs as the entry point's: registering them twice is a no-op

#: The registered devices (at import: a device registered later is in :func:`tsa_topp.planners.devices`).
DEVICES: tuple[str, ...] = devices()
#: The single device's and the pair's planners by name (live tables of the one registry).
PLANNERS: dict[str, PlannerSpec] = planner_table("single")
PAIR_PLANNERS: dict[str, PlannerSpec] = planner_table("pair")
