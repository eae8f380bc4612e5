"""The baselines' entries in the planner registry (:mod:`tsa_topp.planners`).

The core never imports this package: ``pyproject.toml`` declares :data:`PLANNERS` in the
entry-point group ``tsa_topp.planners``, which the registry reads on first use. The planner
functions are named, not imported, so reading the registry does not load toppra (which imports
matplotlib); toppra's entries name the extra that installs it.
"""
from __future__ import annotations

from tsa_topp.planners import PlannerSpec

__all__ = ["PLANNERS"]

_TOPPRA = ("toppra", "toppra")  # the module and the tsa-topp extra that installs it

#: every baseline planner, single device and pair
PLANNERS: tuple[PlannerSpec, ...] = (
    PlannerSpec(
        "toppra", "tsa_topp.baselines.toppra_planner:plan_toppra", ("gridpoints", "solver", "parametrizer"),
        "bang-bang by toppra (TOPP-RA) with torque/tension as proved conservative linear rows, re-linearized",
        requires=_TOPPRA, rank=10,
    ),
    PlannerSpec(
        "ruckig", "tsa_topp.baselines.ruckig_planner:plan_ruckig", ("max_jerk",),
        "ruckig jerk-limited profile under constant limits made safe for the TSA, expanded to the verify boundary",
        smooth=True, rank=20,
    ),
    PlannerSpec(
        "toppra-min-tension", "tsa_topp.baselines.toppra_pair:plan_toppra_pair", ("gridpoints", "solver"),
        "baseline: bang-bang by toppra with the lower tension held at T_min (proved conservative linear rows)",
        device="pair", requires=_TOPPRA, rank=10,
    ),
)
