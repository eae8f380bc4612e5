"""``tsa-topp plan --device pair``: plan one move of the antagonistic pair and verify it.

Units at this edge only: joint angles in degrees (``--from-deg``, ``--to-deg``), torque in mN·m,
speed in rad/s (motor), tensions in N; converted once on the way in. ``--torque``, ``--speed``,
``--tension-min`` and ``--tension-max`` set both sides (a parameter file sets each side).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
from typing import Any, Callable

from tsa_topp import InfeasibleTransitionError, InvalidParameterError
from tsa_topp.pair import PairLimits, PairParams, PairTransition, load_pair_toml, verify_pair

from .. import registry
from .output import add_info, print_provenance, verdict, write_export
from .words import limit_flag

__all__ = ["add_pair_arguments", "pair_transition_from_args", "pair_plan_record", "run_pair_plan", "limit_words"]

MNM = 1e-3  # N·m per mN·m


def add_pair_arguments(p: argparse.ArgumentParser) -> None:
    """The flags only the pair takes (``plan --device pair``)."""
    p.add_argument("--from-deg", dest="start_deg", type=float, metavar="DEG",
                   help="pair: start joint angle q_i [deg]")
    p.add_argument("--to-deg", dest="goal_deg", type=float, metavar="DEG", help="pair: goal joint angle q_f [deg]")
    p.add_argument("--tension-max", dest="tension_max", type=float, metavar="N",
                   help="pair: string safe load T_max on both strings [N] (default off)")


def _angle_flag(message: str, name: str, flag: str) -> str:
    """A PairTransition message with the end named by its flag, in degrees."""
    return re.sub(rf"PairTransition\.{name} = \S+ rad \(([^)]*)°\)", rf"{flag} = \1°", message)


def _stroke_flag(message: str) -> str:
    """A PairTransition minimum-stroke message in the flags' degrees."""
    pattern = r"PairTransition stroke \|goal - start\| = \S+ rad \(([^)]*)°\) must exceed (.*?) = \S+ rad \(([^)]*)°\)"
    return re.sub(pattern, r"stroke |--to-deg - --from-deg| = \1° must exceed \3° (\2)", message)


def pair_transition_from_args(args: argparse.Namespace) -> PairTransition:
    """The PairTransition of the command line (deg, mN·m → SI here, once)."""
    for name, flag in (("start_deg", "--from-deg"), ("goal_deg", "--to-deg")):
        value = getattr(args, name)
        if value is None:
            raise InvalidParameterError(f"--device pair needs {flag} [deg]")
        if not math.isfinite(value):
            raise InvalidParameterError(f"{flag} = {value:g}° must be a finite number")
    params, limits = PairParams(), None
    if args.params:
        params, limits = load_pair_toml(args.params)
    limits = limits or PairLimits()
    side = {}
    for flag, field, unit, si in (("torque", "max_torque", "mN·m", MNM), ("speed", "max_speed", "rad/s", 1.0),
                                  ("tension_min", "min_tension", "N", 1.0), ("tension_max", None, "N", 1.0)):
        value = getattr(args, flag)
        if value is None:
            continue
        if field is not None:
            side[field] = limit_flag(f"--{flag.replace('_', '-')}", value, field, unit, si)
        elif not (math.isfinite(value) and value > 0):
            raise InvalidParameterError(f"--tension-max = {value:g} {unit} must be finite and > 0")
        else:
            limits = dataclasses.replace(limits, max_tension_1=value, max_tension_2=value)
    if side:
        limits = dataclasses.replace(limits, side_1=dataclasses.replace(limits.side_1, **side),
                                     side_2=dataclasses.replace(limits.side_2, **side))
    try:
        return PairTransition(math.radians(args.start_deg), math.radians(args.goal_deg), params, limits)
    except InvalidParameterError as exc:
        msg = _stroke_flag(_angle_flag(_angle_flag(str(exc), "start", "--from-deg"), "goal", "--to-deg"))
        raise InvalidParameterError(msg) from None
    except InfeasibleTransitionError as exc:
        raise InfeasibleTransitionError(limit_words(str(exc), args)) from None


def limit_words(message: str, args: argparse.Namespace) -> str:
    """A rest check's message with a limit the user set by a flag named by that flag, in its unit."""
    for flag, pattern in (("torque", r"max_torque(_\d)? = "), ("tension_max", r"max_tension(_\d)? = "),
                          ("tension_min", r"(min_tension(_\d)?|T_min) = ")):
        if getattr(args, flag, None) is not None:
            message = re.sub(pattern, f"--{flag.replace('_', '-')} = ", message)
    return message


def pair_plan_record(traj, report) -> dict[str, Any]:
    """The JSON object of ``plan --device pair``: stable keys first, then the planner's report."""
    tr = traj.transition
    rec: dict[str, Any] = {
        "device": "pair",
        "method": traj.info.method,
        "from_deg": math.degrees(tr.start),
        "to_deg": math.degrees(tr.goal),
        "duration_s": traj.duration,
        "plan_time_s": traj.info.plan_time_s,
        "feasible": report.feasible,
        "margins": report.margins,
        "jerk_peak_rad_s3": report.jerk_peak,
        "accel_jump_max_rad_s2": report.accel_jump_max,
        "torque_jump_max_Nm": report.torque_jump_max,
        "tension_jump_max_N": report.tension_jump_max,
    }
    return add_info(rec, traj.info.to_json())


def run_pair_plan(args: argparse.Namespace, options: dict[str, Any], provenance: Callable | None = None) -> int:
    """Plan, verify against the move requested, print (or ``--json``) and export; the exit status
    (``provenance(limits)``: the device file, limits and method keys of the record)."""
    tr = pair_transition_from_args(args)
    traj = registry.plan(tr, args.method, **options)
    report = verify_pair(traj, tr)  # judged as the move requested, not as the plan says it is
    rec = {**pair_plan_record(traj, report), **(provenance(tr.limits) if provenance else {})}
    if args.export:
        write_export(traj, args.export, rec, tr.params)
    if args.json:
        print(json.dumps(rec, indent=2))
        return verdict(report)
    m = report.margins
    print(f"{rec['method']} (pair): {rec['from_deg']:g}° -> {rec['to_deg']:g}°")
    if provenance:
        print_provenance(rec)
    print(f"  t_f        = {traj.duration * 1e3:.3f} ms   (planned in {rec['plan_time_s'] * 1e3:.1f} ms)")
    print(f"  feasible   = {report.feasible}")
    for i in (1, 2):
        print(f"  side {i}: max |tau| = {m[f'torque_{i}']:.4f} of limit   max |theta_dot| = "
              f"{m[f'speed_{i}']:.4f} of limit   min T = {m[f'tension_{i}']:.4f} of T_min")
    for p in report.problems:
        print(f"  problem: {p}")
    if args.export:
        print(f"  wrote {rec['export_rows']} samples at 1 kHz to {args.export} (provenance: {rec['export_provenance']})")
    return verdict(report)
