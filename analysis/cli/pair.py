"""``tsa-topp plan --device pair``: plan one move of the antagonistic pair and verify it.

Units at this edge only: joint angles in degrees (``--from-deg``, ``--to-deg``), torque in mN·m,
speed in rad/s (motor), tensions in N; converted once on the way in. ``--torque``, ``--speed``,
``--tension-min`` and ``--tension-max`` set both sides (a parameter file sets each side).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import re
from typing import Any, Callable

from tsa_topp import InvalidParameterError
from tsa_topp.pair import PairLimits, PairParams, PairTransition, load_pair_toml, verify_pair

from .output import add_info, plan_keys, print_summary, run_plan
from .words import joint_move

__all__ = ["add_pair_arguments", "pair_transition_from_args", "pair_plan_record", "run_pair_plan", "LOADER"]

#: how ``--params`` is read for the pair, its default device and its default limits
LOADER = (load_pair_toml, PairParams, PairLimits)


def add_pair_arguments(p: argparse.ArgumentParser) -> None:
    """The flags only the pair takes (``plan --device pair``)."""
    p.add_argument("--from-deg", dest="start_deg", type=float, metavar="DEG",
                   help="pair: start joint angle q_i [deg]")
    p.add_argument("--to-deg", dest="goal_deg", type=float, metavar="DEG", help="pair: goal joint angle q_f [deg]")
    p.add_argument("--tension-max", dest="tension_max", type=float, metavar="N",
                   help="pair: string safe load T_max on both strings [N] (default off)")


def _flags(message: str) -> str:
    """A PairTransition message with the ends and the minimum stroke named by their flags, in degrees."""
    for name, flag in (("start", "--from-deg"), ("goal", "--to-deg")):
        message = re.sub(rf"PairTransition\.{name} = \S+ rad \(([^)]*)°\)", rf"{flag} = \1°", message)
    pattern = r"PairTransition stroke \|goal - start\| = \S+ rad \(([^)]*)°\) must exceed (.*?) = \S+ rad \(([^)]*)°\)"
    return re.sub(pattern, r"stroke |--to-deg - --from-deg| = \1° must exceed \3° (\2)", message)


def pair_transition_from_args(args: argparse.Namespace, device_of: Callable) -> PairTransition:
    """The PairTransition of the command line (:func:`~.words.joint_move`); ``device_of(args)`` gives
    the pair and its limits with the limit flags on both sides, ``--tension-max`` is set here."""
    def with_tension_max(limits: PairLimits) -> PairLimits:
        if args.tension_max is None:
            return limits
        if not (math.isfinite(args.tension_max) and args.tension_max > 0):
            raise InvalidParameterError(f"--tension-max = {args.tension_max:g} N must be finite and > 0")
        return dataclasses.replace(limits, max_tension_1=args.tension_max, max_tension_2=args.tension_max)

    return joint_move(PairTransition, args, "pair", device_of, _flags, limits_of=with_tension_max)


def pair_plan_record(traj, report) -> dict[str, Any]:
    """The JSON object of ``plan --device pair``: the keys of every device's plan (jerk and the
    acceleration jump at the strings), the jumps of the torques and of T₂, then the planner's report."""
    ends = {"from_deg": math.degrees(traj.transition.start), "to_deg": math.degrees(traj.transition.goal)}
    rec = {"device": "pair", **plan_keys(traj, report, ends), "torque_jump_max_Nm": report.torque_jump_max,
           "tension_jump_max_N": report.tension_jump_max}
    return add_info(rec, traj.info.to_json())


def run_pair_plan(args: argparse.Namespace, options: dict[str, Any], device_of: Callable, provenance: Callable) -> int:
    """Plan, verify against the move requested, print (or ``--json``) and export; the exit status
    (``device_of(args)``: the pair and its limits; ``provenance(limits)``: the device file, limits
    and method keys of the record)."""
    tr = pair_transition_from_args(args, device_of)
    return run_plan(args, tr, options, verify_pair, lambda traj, report: {**pair_plan_record(traj, report),
                                                                          **provenance(tr.limits)},
                    tr.params, lambda traj, report, rec: print_summary(
                        f"{rec['method']} (pair): {rec['from_deg']:g}° -> {rec['to_deg']:g}°", traj, report, rec,
                        args.export))
