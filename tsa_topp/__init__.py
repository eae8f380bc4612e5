"""tsa-topp: smooth time-optimal point-to-point planning for twisted string actuators.

The core layer: the TSA model, its constraints in time-scaling form, the one :class:`Trajectory`
type with its :class:`PlanInfo`, the exact :func:`verify`, the phase-plane time-optimal limit, the
smooth OCP planner, and :func:`plan`: any move of any device by method name (:func:`planner_names`;
the registry is :mod:`tsa_topp.planners`, which the baselines join through an entry point).
The baselines (:mod:`tsa_topp.baselines`) and the analysis layer (:mod:`tsa_topp.analysis`:
registry, testbed, report, CLI) live in the same namespace and import this core; it never imports
them.

Equation numbers in docstrings (E1–E19) are those of ``docs/model.md``; the simulated testbed is
described in ``docs/testbed.md``.
"""
from __future__ import annotations

from .errors import (InfeasibleTransitionError, InvalidParameterError, MissingDependencyError, PlannerError,
                     TSAToppError)
from .params import Limits, TSAParams, load_toml, save_toml
from .phase_plane import plan_phase_plane, phase_plane_profile
from .plan_info import PlanInfo
from .planners import plan, planner_names
from .status import PlanStatus
from .trajectory import Trajectory, TrajectorySamples
from .transition import MIN_CONTRACTION, MIN_STROKE, Transition
from .verify import VerificationReport, verify

__all__ = [
    "TSAToppError", "InvalidParameterError", "InfeasibleTransitionError", "PlannerError",
    "MissingDependencyError",
    "TSAParams", "Limits", "load_toml", "save_toml",
    "Transition", "MIN_CONTRACTION", "MIN_STROKE",
    "Trajectory", "TrajectorySamples",
    "verify", "VerificationReport",
    "plan_phase_plane", "phase_plane_profile",
    "PlanStatus", "PlanInfo",
    "plan", "planner_names",
]

__version__ = "0.1.0"
