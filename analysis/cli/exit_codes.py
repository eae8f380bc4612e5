"""The exit status of every ``tsa-topp`` command: the one table (``tsa-topp --help`` prints it, the
README copies it).

A command exits 0 only when what it produced is valid for what was asked: ``plan`` and ``track``
when :func:`~tsa_topp.verify` of the plan *against the requested move* passes, ``export-c`` when
both files are written. Every other outcome the user can cause is one line on stderr and its own
code; an internal error (a bug) is Python's traceback and 1. A sweep (``calibrate``) that ran every
task while some raised exits 4 after naming each one with its inputs.
"""
from __future__ import annotations

import enum
import signal

from tsa_topp import InfeasibleTransitionError, PlannerError, TSAToppError
from tsa_topp.errors import IncompleteSweepError

__all__ = ["ExitCode", "exit_code_of", "table"]


class ExitCode(enum.IntEnum):
    """The exit codes of ``tsa-topp``; :data:`MEANINGS` says what each one means."""

    OK = 0
    INTERNAL = 1
    BAD_INPUT = 2
    INFEASIBLE = 3
    INCOMPLETE = 4
    #: 128 + SIGPIPE: what the shell reports for a tool the reader's closed pipe ended
    CLOSED_PIPE = 128 + int(signal.SIGPIPE)


#: what each code means, in the words of ``--help``
MEANINGS = {
    ExitCode.OK: "ok: the output is valid for the move requested (plan, track: verify of it passes)",
    ExitCode.INTERNAL: "internal error (a bug: Python's traceback is printed)",
    ExitCode.BAD_INPUT: "bad input, a missing extra, or an output that cannot be written (one line on stderr)",
    ExitCode.INFEASIBLE: "infeasible or refused: no motion keeps the limits, a planner refused the move, or its "
                         "plan fails verify (one line on stderr); facts: the configuration is not admissible",
    ExitCode.INCOMPLETE: "a sweep ran every task but some raised (each named with its inputs on stderr; the "
                         "finished ones are in the journal: --resume re-runs only the failed ones)",
    ExitCode.CLOSED_PIPE: "the reader closed stdout (tsa-topp ... | head): ended quietly, as a tool SIGPIPE ends",
}


def exit_code_of(exc: TSAToppError) -> ExitCode:
    """The code of a typed error: the move cannot be planned (3), a sweep is incomplete (4), or the
    input is bad (2)."""
    if isinstance(exc, IncompleteSweepError):
        return ExitCode.INCOMPLETE
    return ExitCode.INFEASIBLE if isinstance(exc, (InfeasibleTransitionError, PlannerError)) else ExitCode.BAD_INPUT


def table() -> str:
    """The codes and their meanings as lines of text (the ``--help`` epilog)."""
    return "exit status:\n" + "\n".join(f"  {int(c):>3}  {MEANINGS[c]}" for c in ExitCode)
