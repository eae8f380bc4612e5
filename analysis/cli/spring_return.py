"""``tsa-topp plan --device spring-return``: plan one move of the spring-return joint and verify it.

Joint angles in degrees at this edge only (``--from-deg``, ``--to-deg``, converted once); without
them the device's documented reference move (0° → 90°). The device is ``--params`` (a spring-return
file: ``[tsa]``, ``[joint]``, optional ``[limits]``; :func:`~tsa_topp.devices.spring_return.load_spring_return_toml`)
or the reference one of :mod:`tsa_topp.devices.spring_return`; the limit flags apply.
The plan is the single TSA's: the same keys and margins, plus ``device``, ``from_deg``, ``to_deg``.
"""
from __future__ import annotations

import argparse
import math
from typing import Any, Callable

from tsa_topp import verify
from tsa_topp.devices.spring_return import (REFERENCE_MOVE_DEG, SpringReturnParams, SpringReturnTransition,
                                            load_spring_return_toml)

from .output import print_summary, run_plan
from .words import joint_move

__all__ = ["spring_return_transition_from_args", "run_spring_return_plan", "DEVICE", "LOADER"]

DEVICE = "spring-return"
#: how ``--params`` is read for this device, and its default device
LOADER = (load_spring_return_toml, SpringReturnParams)


def _flags(message: str) -> str:
    """A SpringReturnTransition message with the ends named by their flags."""
    return (message.replace("SpringReturnTransition.start", "--from-deg")
            .replace("SpringReturnTransition.goal", "--to-deg")
            .replace("SpringReturnTransition stroke |goal - start|", "stroke |--to-deg - --from-deg|"))


def spring_return_transition_from_args(args: argparse.Namespace, device_of: Callable) -> SpringReturnTransition:
    """The move of the command line (:func:`~.words.joint_move`); ``device_of(args)`` gives the
    device and the limits."""
    return joint_move(SpringReturnTransition, args, DEVICE, device_of, _flags, REFERENCE_MOVE_DEG)


def run_spring_return_plan(args: argparse.Namespace, options: dict[str, Any], device_of: Callable,
                           plan_record: Callable) -> int:
    """Plan, verify against the move requested, print (or ``--json``) and export; the exit status."""
    move = spring_return_transition_from_args(args, device_of)
    ends = {"device": DEVICE, "from_deg": math.degrees(move.start), "to_deg": math.degrees(move.goal)}
    return run_plan(args, move.transition, options, verify, lambda traj, report: {**ends, **plan_record(traj, report)},
                    move.params, lambda traj, report, rec: print_summary(
                        f"{rec['method']} (spring-return): {rec['from_deg']:g}° -> {rec['to_deg']:g}°  "
                        f"(string {rec['from_mm']:.4g} mm -> {rec['to_mm']:.4g} mm)", traj, report, rec, args.export))
