"""What ``plan`` writes for either device — the planner's scalar report in the JSON record, the CSV,
the exit code of the plan's verdict — and the limit flags both devices read."""
from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable

from tsa_topp import TSAToppError

from .exit_codes import ExitCode

__all__ = ["add_info", "write_export", "print_summary", "verdict", "limits_record", "limits_text",
           "print_provenance", "plan_keys", "run_plan"]


def add_info(rec: dict[str, Any], info: Mapping[str, Any]) -> dict[str, Any]:
    """``rec`` with the planner's scalar entries (``PlanInfo.to_json()``) it does not have yet
    (after its stable keys)."""
    for k, v in info.items():
        if k not in rec and (v is None or isinstance(v, (int, float, str, bool))):
            rec[k] = v
    return rec


def write_export(traj, path: str, rec: dict[str, Any], params=None) -> None:
    """Write the 1 kHz CSV of ``traj`` to ``path`` and its provenance beside it, ``path + ".json"``:
    the version, the device file, its parameters [SI], the limits, the method and its options and
    the plan's record (a sidecar, not a commented header: the firmware's and ``tsa-topp track
    --plan``'s CSV readers take the header row first). The row count and both paths go into ``rec``."""
    import tsa_topp

    try:
        rec["export_rows"] = traj.to_csv(path)
        rec["export"] = path
        rec["export_provenance"] = side = f"{path}.json"
        record = {"tsa_topp": tsa_topp.__version__, "csv": Path(path).name, "rate_hz": 1000, **rec}
        if params is not None:
            record["params_SI"] = dataclasses.asdict(params)
        Path(side).write_text(json.dumps(record, indent=2, default=str) + "\n")
    except OSError as exc:
        raise TSAToppError(f"cannot write {exc.filename or path}: {exc.strerror}") from None


def limits_record(limits) -> dict[str, Any]:
    """The limits of a plan in the TOML keys' units (a single device's Limits, or a pair's per side)."""
    from tsa_topp.params import LIMIT_KEYS

    if hasattr(limits, "sides"):
        return {f"side_{i}": {**limits_record(side), "max_tension_N": t if math.isfinite(t) else None}
                for i, (side, t) in enumerate(zip(limits.sides, limits.max_tensions), 1)}
    return {key: getattr(limits, f) for f, (key, _) in LIMIT_KEYS.items()}


def limits_text(rec: dict[str, Any]) -> str:
    """One line of a limits record in the flags' units."""
    return (f"|tau| <= {rec['max_torque_Nm'] * 1e3:g} mN·m (--torque), |theta_dot| <= {rec['max_speed_rad_s']:g} "
            f"rad/s (--speed), T >= {rec['min_tension_N']:g} N (--tension-min)"
            + (f", T <= {rec['max_tension_N']:g} N (--tension-max)" if rec.get("max_tension_N") else ""))


def print_provenance(rec: dict[str, Any]) -> None:
    """The device file, the limits and the method of a plan's record, one line each."""
    reference = {"single": "the reference rig, docs/model.md §1.3", "pair": "the reference pair, docs/model.md §6.3",
                 "spring-return": "the reference device of tsa_topp.devices.spring_return"}
    print(f"  device     = {rec['params_file']}" + (f" ({reference.get(rec.get('device'), 'the reference')})"
                                                    if rec["params_file"] == "default" else ""))
    limits = rec["limits"]
    sides = [("", limits)] if "side_1" not in limits else [(f" {k[-1]}", v) for k, v in limits.items()]
    for label, side in sides:
        print(f"  limits{label:<5}= {limits_text(side)}")
    print(f"               from {rec['limits_from']}")
    opts = " ".join(f"{k} {v}" for k, v in rec.get("method_options", {}).items())
    print(f"  method     = {rec['method']}" + (f" ({opts})" if opts else ""))


def verdict(report) -> ExitCode:
    """The exit code of a plan from its verify report against the *requested* move: OK when it
    passes, else INFEASIBLE with one line on stderr naming the first problem (the summary or the
    JSON on stdout says the rest)."""
    if report.feasible:
        return ExitCode.OK
    more = f" (and {len(report.problems) - 1} more)" if len(report.problems) > 1 else ""
    print(f"tsa-topp: error: the plan fails verify for the move requested: {report.problems[0]}{more}", file=sys.stderr)
    return ExitCode.INFEASIBLE


def print_summary(header: str, traj, report, rec: dict[str, Any], export: str | None) -> None:
    """The text summary of any device's plan (the payload device, the spring-return joint, the pair
    per side): ``header``, then t_f, the verdict, the margins, the problems and the export."""
    m = report.margins
    print(header)
    print_provenance(rec)
    print(f"  t_f        = {traj.duration * 1e3:.3f} ms   (planned in {rec['plan_time_s'] * 1e3:.1f} ms)")
    print(f"  feasible   = {report.feasible}")
    if "torque" in m:
        print(f"  max |tau|  = {m['torque']:.4f} of limit   max |theta_dot| = {m['speed']:.4f} of limit")
        print(f"  min T      = {m['tension']:.4f} of T_min")
    for i in () if "torque" in m else (1, 2):
        print(f"  side {i}: max |tau| = {m[f'torque_{i}']:.4f} of limit   max |theta_dot| = "
              f"{m[f'speed_{i}']:.4f} of limit   min T = {m[f'tension_{i}']:.4f} of T_min")
    for p in report.problems:
        print(f"  problem: {p}")
    if export:
        print(f"  wrote {rec['export_rows']} samples at 1 kHz to {export} (provenance: {rec['export_provenance']})")


def plan_keys(traj, report, ends: dict[str, float]) -> dict[str, Any]:
    """The JSON object of a plan of any device: its method, the move's ``ends`` (in the edge's units),
    then the keys every device's record has (payload or string units: every verifier's)."""
    return {"method": traj.info.method, **ends, "duration_s": traj.duration, "plan_time_s": traj.info.plan_time_s,
            "feasible": report.feasible, "margins": report.margins, "jerk_peak_m_s3": report.jerk_peak,
            "accel_jump_max_m_s2": report.accel_jump_max}


def run_plan(args, tr, options: dict[str, Any], judge: Callable, record: Callable, params,
             summary: Callable) -> ExitCode:
    """``plan`` for any device: plan ``tr`` by ``args.method``, judge it as the move requested
    (``judge(traj, tr)``, not as the plan says it is), then its ``record(traj, report)`` as JSON or
    ``summary(traj, report, rec)``, the export (with ``params``) and the exit status."""
    from .. import registry

    traj = registry.plan(tr, args.method, **options)
    report = judge(traj, tr)
    rec = record(traj, report)
    if args.export:
        write_export(traj, args.export, rec, params)
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        summary(traj, report, rec)
    return verdict(report)
