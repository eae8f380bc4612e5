"""The project's one exception hierarchy.

Input errors and planner outcomes are kept apart (as ruckig keeps input validation apart from its
result codes):

- :class:`InvalidParameterError` — a parameter, limit or option is malformed or out of range
  (NaN mass, a goal at 35 % contraction, a negative smoothing weight). Subclasses ``ValueError``.
- :class:`InfeasibleTransitionError` — the input is well formed but no motion can satisfy the
  constraints (the torque bound cannot hold the payload at the goal, ``T_min`` above the resting
  tension, an empty controllable set).
- :class:`PlannerError` — a planner or its solver failed on a problem that may be feasible
  (IPOPT did not converge, toppra returned no trajectory, a ruckig error code).

Every message names the quantity, its value and the bound it breaks.
"""
from __future__ import annotations

__all__ = [
    "TSAToppError",
    "InvalidParameterError",
    "InfeasibleTransitionError",
    "PlannerError",
]


class TSAToppError(Exception):
    """Base class of every error raised by tsa-topp."""


class InvalidParameterError(TSAToppError, ValueError):
    """A parameter, limit or option is malformed or outside its admissible range."""


class InfeasibleTransitionError(TSAToppError):
    """The transition is well formed but cannot be executed within the limits."""


class PlannerError(TSAToppError):
    """A planner or its numerical solver failed to return a trajectory."""
