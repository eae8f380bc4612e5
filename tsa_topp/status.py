"""The one status enum of a plan, shared by every planner, the online planner and its C export.

Python planners raise on failure (:mod:`tsa_topp.errors`); a returned plan carries the status of
the path that produced it. For the exact planners that is always :attr:`PlanStatus.OK`. The online
planner's fast path (the atlas) either gives a plan (``OK``) or stops with one of the other codes,
and then the plan comes from the exact fallback with that code kept as the reason. The exported C
returns the same integers (its header's enum is written from this class), so a firmware log and a
host log of the same move read alike.
"""
from __future__ import annotations

from enum import IntEnum

__all__ = ["PlanStatus"]


class PlanStatus(IntEnum):
    """Outcome of a plan's fast path; the values are the C export's return codes."""

    #: a plan; every sampled bound kept
    OK = 0
    #: NULL plan, non-finite ends, or start == goal (C only: Python raises InvalidParameterError)
    BAD_INPUT = 1
    #: an end outside the atlas's range, or a stroke below its smallest twist
    NOT_COVERED = 2
    #: a corner of the move's atlas cell has no ocp-jerk plan
    CORNER_REFUSED = 3
    #: no duration up to the dilation cap passes the check
    NO_DURATION = 4
    #: the blend of the corners is not a monotone rest-to-rest move
    NOT_MONOTONE = 5

    @property
    def text(self) -> str:
        """One line for a log or a message, the same words the C's ``status_text`` returns."""
        return _TEXT[self]


_TEXT = {
    PlanStatus.OK: "a plan; every sampled bound kept",
    PlanStatus.BAD_INPUT: "bad input: a NULL plan, non-finite ends, or start == goal",
    PlanStatus.NOT_COVERED: "an end outside the atlas's range or a stroke below its smallest twist",
    PlanStatus.CORNER_REFUSED: "a corner of the move's atlas cell has no ocp-jerk plan",
    PlanStatus.NO_DURATION: "no duration up to the dilation cap passes the check",
    PlanStatus.NOT_MONOTONE: "the blend is not a monotone rest-to-rest move",
}
