"""What a planner reports about the plan it returned: :class:`PlanInfo`, the same type for every
planner and every device.

The fields every planner fills have one meaning everywhere (method, the time it took, the back-off
rounds and margin, the status of its fast path, where the plan came from and why); what only one
planner knows (an OCP's iterations and costs, toppra's grid, ruckig's limit scales, the online
planner's dilation) is in :attr:`PlanInfo.details`, a read-only mapping whose keys each planner's
docstring lists. The OCP's primal-dual solution, which a later solve can start from, is not part
of it: it is the trajectory's own ``warm_start``.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

from .errors import InvalidParameterError
from .status import PlanStatus

__all__ = ["PlanInfo"]

_SCALARS = (int, float, str, bool)
_ATOMS = frozenset((int, float, str, bool, type(None)))


def _frozen(value: Any) -> Any:
    """``value`` with its lists made tuples and its mappings read-only, all the way down."""
    if type(value) in _ATOMS:
        return value
    if type(value) is dict or isinstance(value, Mapping):
        out = {}
        for k, v in value.items():  # an atom (most values: the online planner's every call) without a call
            out[k if type(k) is str else str(k)] = v if type(v) in _ATOMS else _frozen(v)
        return MappingProxyType(out)
    if isinstance(value, (list, tuple)):
        return tuple(_frozen(v) for v in value)
    return value


@dataclass(frozen=True)
class PlanInfo:
    """The report of one plan.

    Attributes
    ----------
    method : str — the registry name of the planner that was asked (``"ocp-jerk"``, ``"online"``, …)
    plan_time_s : float or None — wall time of the planner call [s]; None for a trajectory that was
        not planned (e.g. :meth:`~tsa_topp.Trajectory.min_jerk`)
    rounds : int — candidate plans judged before the returned one was accepted: the back-off
        rounds (1 when the first plan kept every bound), ruckig's full verifications, the online
        planner's checks
    margin : float — the relative back-off of the limits the plan was made with (0: none)
    status : PlanStatus — the outcome of the planner's fast path: :attr:`PlanStatus.OK` for the
        exact planners; for the online planner the atlas's, and the plan then came from ``source``
    source : str — the planner that produced the plan (``method`` itself, or the online planner's
        exact fallback ``"ocp-jerk"``, or ``"atlas"``); default: ``method``
    reason : str — why the fallback planned the move ("" when it did not)
    details : Mapping[str, Any] — read-only, what only this planner reports (keys in its docstring);
        lists become tuples and mappings read-only
    """

    method: str
    plan_time_s: float | None = None
    rounds: int = 1
    margin: float = 0.0
    status: PlanStatus = PlanStatus.OK
    source: str = ""
    reason: str = ""
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.method, str) or not self.method:
            raise InvalidParameterError(f"PlanInfo.method must be a non-empty str, got {self.method!r}")
        t = self.plan_time_s
        if t is not None and not (math.isfinite(t) and t >= 0.0):
            raise InvalidParameterError(f"PlanInfo.plan_time_s = {t!r} s must be >= 0 or None")
        if isinstance(self.rounds, bool) or not isinstance(self.rounds, int) or self.rounds < 0:
            raise InvalidParameterError(f"PlanInfo.rounds = {self.rounds!r} must be an int >= 0")
        if not (math.isfinite(self.margin) and self.margin >= 0.0):
            raise InvalidParameterError(f"PlanInfo.margin = {self.margin!r} must be >= 0")
        status = self.status
        if type(status) is not PlanStatus:
            try:
                status = PlanStatus(status)
            except ValueError:
                raise InvalidParameterError(f"PlanInfo.status = {status!r} is not a PlanStatus; valid: "
                                            f"{', '.join(s.name for s in PlanStatus)}") from None
        details = self.details
        if type(details) is not dict and not isinstance(details, Mapping):  # a dict without the ABC's check
            raise InvalidParameterError(f"PlanInfo.details must be a mapping, got {type(details).__name__}")
        if not _FIELDS.isdisjoint(details):
            clash = sorted(set(details) & _FIELDS)
            raise InvalidParameterError(f"PlanInfo.details repeats the field(s) {', '.join(clash)}")
        # the normalized fields in one write (a frozen dataclass's own __setattr__ refuses them;
        # object.__setattr__ per field costs a call each)
        self.__dict__.update(
            status=status, plan_time_s=t if t is None or type(t) is float else float(t),
            margin=self.margin if type(self.margin) is float else float(self.margin),
            source=str(self.source or self.method), reason=str(self.reason), details=_frozen(details))

    def replace(self, **changes: Any) -> "PlanInfo":
        """A copy with ``changes`` (field names; ``details`` replaces the whole mapping)."""
        return replace(self, **changes)

    def with_details(self, **more: Any) -> "PlanInfo":
        """A copy whose details have ``more`` added (a key already there takes the new value)."""
        return replace(self, details={**self.details, **more})

    def to_json(self) -> dict[str, Any]:
        """The fields and the scalar details as one flat JSON object (``status`` by its name, e.g.
        ``"OK"``): the planner's part of ``tsa-topp plan --json``. A detail that is not a number, a
        str, a bool or None (a tuple of durations, a mapping of bounds) is left out."""
        out: dict[str, Any] = {
            "method": self.method, "plan_time_s": self.plan_time_s, "rounds": self.rounds, "margin": self.margin,
            "status": self.status.name, "source": self.source, "reason": self.reason,
        }
        for k, v in self.details.items():
            if v is None or isinstance(v, _SCALARS):
                out[k] = v
        return out


_FIELDS = frozenset(f.name for f in fields(PlanInfo))
