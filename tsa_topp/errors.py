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
- :class:`PlausibilityWarning` — a value a real device can have but that lies far outside the usual
  range of its quantity (most likely another unit): a warning, not an error (docs/model.md §1.4).
- :class:`IncompleteSweepError` — a sweep (``tsa_topp.analysis.sweep``) ran every task, but some
  raised: it carries their inputs and errors and every result that was computed.

Every message names the quantity, its value and the bound it breaks.
"""
from __future__ import annotations

__all__ = [
    "TSAToppError",
    "InvalidParameterError",
    "InfeasibleTransitionError",
    "PlannerError",
    "MissingDependencyError",
    "IncompleteSweepError",
    "PlausibilityWarning",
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


class PlausibilityWarning(UserWarning):
    """A value outside the usual range of its quantity that a real device can still have (a very soft
    string, a spring preloaded by several turns): the message names it, its range and the unit it
    would be in range in. Values no device has are an :class:`InvalidParameterError` instead."""


class IncompleteSweepError(TSAToppError):
    """Some tasks of a sweep raised; every other task finished.

    Attributes
    ----------
    results : list — one entry per task in task order, None where the task failed
    failures : list — the failed tasks (``tsa_topp.analysis.sweep.TaskFailure``: index, inputs, error)
    """

    def __init__(self, message: str, results: list | None = None, failures: list | None = None):
        super().__init__(message)
        self.results = list(results or [])
        self.failures = list(failures or [])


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
