"""``tsa-topp params --template``: a commented example parameter file of each device.

Every key with its unit (in the key and in words), the reference device's value and the
plausible range (docs/model.md §1.4): what a user edits into their own device's file. The files in
``examples/`` are these templates (tests/analysis/cli/test_params_template.py keeps them equal).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from tsa_topp import Limits, TSAParams, TSAToppError
from tsa_topp.devices.spring_return import (SPRING_JOINT_KEYS, SPRING_PLAUSIBLE, SPRING_STRING_KEYS,
                                            SpringReturnParams)
from tsa_topp.pair.params import MAX_TENSION_KEY, PAIR_KEYS, PAIR_PLAUSIBLE, PairParams
from tsa_topp.params import LIMIT_KEYS, LIMITS_PLAUSIBLE, PLAUSIBLE, STRING_FIELDS, TSA_KEYS, TSA_OPTIONAL_KEYS
from tsa_topp.plausibility import MAX_TENSION, Plausible

__all__ = ["add_params_arguments", "run_params", "template", "DEVICES"]

DEVICES = ("single", "pair", "spring-return")

_HEAD = {
    "single": ("one TSA lifting a payload (tsa-topp plan --params FILE)", "the reference rig of docs/model.md §1.3"),
    "pair": ("the antagonistic pair (tsa-topp plan --device pair --params FILE)",
             "the reference pair of docs/model.md §6.3; [tsa] holds both strings, or give [tsa_1] and [tsa_2]"),
    "spring-return": ("a TSA on a spring-return joint (tsa-topp plan --device spring-return --params FILE)",
                      "the reference device of tsa_topp.devices.spring_return"),
}


def _range(spec: Plausible) -> str:
    rng = f"|value| <= {spec.high:g}" if spec.signed else f"{spec.low:g} to {spec.high:g}"
    return f"plausible {rng} {spec.unit}" + (" (outside: a warning)" if spec.warn else "")


def _number(value: float) -> str:
    text = f"{float(value):.10g}"
    if float(text) != float(value):  # the reference pair's reflected payload: written exactly
        text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"  # a TOML float, not an integer


def _line(key: str, value: float, spec: Plausible | None, unit: str = "") -> str:
    text = f"{key} = {_number(value)}"
    note = (f"{spec.what} [{spec.unit}]; {_range(spec)}" if spec else
            f"the joint's gravity torque G0 of G0 sin q [{unit}]; any value (judged at the move's ends)")
    return f"{text:<40} # {note}"


def _limits(table: str, limits: Limits, pair: bool) -> list[str]:
    out = ["", f"[{table}]{' ' * (33 - len(table))}# optional; without it the reference limits "
                f"(35 mN·m, 1000 rad/s, 5 N)"]
    out += [_line(key, getattr(limits, f), LIMITS_PLAUSIBLE[f]) for f, (key, _) in LIMIT_KEYS.items()]
    if pair:
        out.append(f"# {MAX_TENSION_KEY} = 60.0{' ' * 22}# optional: the string's safe load T_max [N]; {_range(MAX_TENSION)}")
    return out


def template(device: str = "single") -> str:
    """The commented example file of ``device`` (one of :data:`DEVICES`): the reference values."""
    if device not in DEVICES:
        raise TSAToppError(f"--device {device!r} unknown; valid: {', '.join(DEVICES)}")
    what, values = _HEAD[device]
    lines = [f"# tsa-topp parameter file: {what}.",
             "# SI units, the unit in every key; the values are " + values + ".",
             "# Each comment: the quantity, its unit and its plausible range (docs/model.md §1.4): a value",
             "# outside it is refused naming the unit it would be plausible in (did you mean 0.169 m, i.e. 169 mm?).",
             ""]
    if device == "single":
        p = TSAParams()
        lines += ["[tsa]                             # every key required but the load spring's two"]
        lines += [_line(key, getattr(p, f), PLAUSIBLE[f]) for f, (key, _) in TSA_KEYS.items()]
        lines += [f"# {_line(key, default, PLAUSIBLE[f])}  (optional)" for f, (key, default) in TSA_OPTIONAL_KEYS.items()]
        lines += _limits("limits", Limits(), pair=False)
    elif device == "pair":
        pp = PairParams()
        lines += ["[pair]                            # every key required"]
        lines += [_line(key, getattr(pp, f), PAIR_PLAUSIBLE.get(f), "N·m") for f, key in PAIR_KEYS.items()]
        lines += ["", "[tsa]                             # both strings (the string and motor only; every key required)"]
        lines += [_line(TSA_KEYS[f][0], getattr(pp.tsa_1, f), PLAUSIBLE[f]) for f in STRING_FIELDS]
        lines += _limits("limits", Limits(), pair=True)
    else:
        sp = SpringReturnParams()
        lines += ["[tsa]                             # the string and motor; every key required"]
        lines += [_line(key, getattr(sp, f), SPRING_PLAUSIBLE[f]) for f, key in SPRING_STRING_KEYS.items()]
        lines += ["", "[joint]                           # the joint and its return spring; every key required"]
        lines += [_line(key, getattr(sp, f), SPRING_PLAUSIBLE[f]) for f, key in SPRING_JOINT_KEYS.items()]
        lines += _limits("limits", Limits(), pair=False)
    return "\n".join(lines) + "\n"


def add_params_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``tsa-topp params``."""
    p.add_argument("--template", action="store_true", required=True,
                   help="write a commented example parameter file: every key with its unit, the reference value "
                        "and the plausible range")
    p.add_argument("--device", choices=DEVICES, default="single", help="which device's file (default single)")
    p.add_argument("--out", metavar="FILE.toml", help="write it there (default: print it)")


def run_params(args: argparse.Namespace) -> int:
    text = template(args.device)
    if args.out is None:
        print(text, end="")
        return 0
    try:
        Path(args.out).write_text(text)
    except OSError as exc:
        raise TSAToppError(f"cannot write {args.out}: {exc.strerror}") from None
    print(f"wrote {args.out}: edit the values to your device's, then tsa-topp plan "
          f"{'' if args.device == 'single' else f'--device {args.device} '}--params {args.out}")
    return 0

