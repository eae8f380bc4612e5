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
- :class:`MissingDependencyError` — a part behind an optional extra was asked for without it
  (the toppra baseline, the testbed, the report); the message names the extra to install.

Every message names the quantity, its value and the bound it breaks.
"""
from __future__ import annotations

__all__ = [
    "TSAToppError",
    "InvalidParameterError",
    "InfeasibleTransitionError",
    "PlannerError",
    "MissingDependencyError",
]


class TSAToppError(Exception):
    """Base class of every error raised by tsa-topp."""


class InvalidParameterError(TSAToppError, ValueError):
    """A parameter, limit or option is malformed or outside its admissible range."""


class InfeasibleTransitionError(TSAToppError):
    """The transition is well formed but cannot be executed within the limits."""


class PlannerError(TSAToppError):
    """A planner or its numerical solver failed to return a trajectory."""


class MissingDependencyError(TSAToppError, ImportError):
    """An optional dependency is not installed; the message names the extra that provides it."""


def require_extra(module: str | tuple[str, ...], extra: str, what: str) -> None:
    """Raise :class:`MissingDependencyError` unless ``module`` (each of them) can be imported.

    Parameters
    ----------
    module : str or tuple of str — top-level module names (``"toppra"``, ``"control"``, ``"matplotlib"``)
    extra : str — the tsa-topp extra that installs it
    what : str — the part that needs it, for the message
    """
    import importlib.util

    for name in (module,) if isinstance(module, str) else module:
        if importlib.util.find_spec(name) is None:
            raise MissingDependencyError(
                f"{what} needs the {name} package, which is not installed: pip install 'tsa-topp[{extra}]'"
            )
