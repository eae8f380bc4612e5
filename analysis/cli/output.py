"""What ``plan`` writes for either device — the planner's scalar report in the JSON record, the CSV,
the exit code of the plan's verdict — and the limit flags both devices read."""
from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import Any

from tsa_topp import InvalidParameterError, TSAToppError
from tsa_topp.params import LIMIT_RANGES

from .exit_codes import ExitCode

__all__ = ["add_info", "write_export", "print_single_summary", "verdict", "limit_flag"]


def add_info(rec: dict[str, Any], info: Mapping[str, Any]) -> dict[str, Any]:
    """``rec`` with the planner's scalar entries (``PlanInfo.to_json()``) it does not have yet
    (after its stable keys)."""
    for k, v in info.items():
        if k not in rec and (v is None or isinstance(v, (int, float, str, bool))):
            rec[k] = v
    return rec


def write_export(traj, path: str, rec: dict[str, Any]) -> None:
    """Write the 1 kHz CSV of ``traj`` to ``path``; the row count and the path go into ``rec``."""
    try:
        rec["export_rows"] = traj.to_csv(path)
    except OSError as exc:
        raise TSAToppError(f"cannot write {path}: {exc.strerror}") from None
    rec["export"] = path


def verdict(report) -> ExitCode:
    """The exit code of a plan from its verify report against the *requested* move: OK when it
    passes, else INFEASIBLE with one line on stderr naming the first problem (the summary or the
    JSON on stdout says the rest)."""
    if report.feasible:
        return ExitCode.OK
    more = f" (and {len(report.problems) - 1} more)" if len(report.problems) > 1 else ""
    print(f"tsa-topp: error: the plan fails verify for the move requested: {report.problems[0]}{more}", file=sys.stderr)
    return ExitCode.INFEASIBLE


def limit_flag(flag: str, value: float, field: str, unit: str, si: float) -> float:
    """A limit flag's value in SI (``si`` per ``unit``), refused in the flag's own unit when it is not
    finite and > 0 or outside the limit's :data:`~tsa_topp.params.LIMIT_RANGES`."""
    if not (math.isfinite(value) and value > 0):
        raise InvalidParameterError(f"{flag} = {value:g} {unit} must be finite and > 0")
    lo, hi, _, why = LIMIT_RANGES[field]
    if not lo <= value * si <= hi:
        low = value * si < lo
        raise InvalidParameterError(f"{flag} = {value:g} {unit} is {'below' if low else 'beyond'} "
                                    f"{(lo if low else hi) / si:g} {unit}: {why}")
    return value * si


def print_single_summary(header: str, traj, report, rec: dict[str, Any], export: str | None) -> None:
    """The text summary of a single-TSA plan (the payload device and the spring-return joint alike):
    ``header``, then t_f, the verdict, the margins, the problems and the export."""
    m = report.margins
    print(header)
    print(f"  t_f        = {traj.duration * 1e3:.3f} ms   (planned in {rec['plan_time_s'] * 1e3:.1f} ms)")
    print(f"  feasible   = {report.feasible}")
    print(f"  max |tau|  = {m['torque']:.4f} of limit   max |theta_dot| = {m['speed']:.4f} of limit")
    print(f"  min T      = {m['tension']:.4f} of T_min")
    for p in report.problems:
        print(f"  problem: {p}")
    if export:
        print(f"  wrote {rec['export_rows']} samples at 1 kHz to {export}")
