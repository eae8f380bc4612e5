"""Messages in the user's words: the flag the user typed, in its unit, and "did you mean".

The library names its own fields in SI (``max_jerk``, ``max_torque = 0.035 N·m``); a user typed
``--jerk`` and ``--torque 35`` (mN·m). This module turns one into the other where the CLI refuses
or relays an input error: the options a method does not take, a limit flag outside its plausible
range (in the flag's unit, naming the unit it would be plausible in), a position that looks like
metres, the least limit that holds a move's ends, and the closest flag, method or choice to a typo.
"""
from __future__ import annotations

import difflib
import math
import re
from typing import Callable, Iterable

from tsa_topp import MIN_CONTRACTION, InfeasibleTransitionError, InvalidParameterError, Transition, model
from tsa_topp.params import LIMIT_RANGES, LIMITS_PLAUSIBLE
from tsa_topp.plausibility import MM, Plausible, check_plausible

__all__ = ["OPTION_FLAGS", "did_you_mean", "check_options", "limit_flag", "limit_words", "joint_angles",
           "joint_move", "position_hint", "holding_hint", "transition", "with_suggestions"]

#: planner option -> the flag that sets it (options without a flag are the library's only)
OPTION_FLAGS = {"gridpoints": "--gridpoints", "intervals": "--intervals", "smoothing_weight": "--smoothing",
                "time_budget": "--time-budget", "max_jerk": "--jerk", "solver": "--solver",
                "parametrizer": "--parametrizer", "max_iter": "--max-iter"}


def did_you_mean(word: str, valid: Iterable[str]) -> str:
    """" (did you mean X?)" for the closest of ``valid`` to a mistyped ``word``, or ""."""
    close = difflib.get_close_matches(word, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def check_options(method: str, device: str, accepted: Iterable[str], given: Iterable[str]) -> None:
    """Refuse the planner options ``given`` that ``method`` does not take, named by their flags
    (``--jerk does not apply to --method phase-plane``), with the flags it does take."""
    accepted = tuple(accepted)
    extra = [o for o in given if o not in accepted]
    if not extra:
        return
    takes = [OPTION_FLAGS[o] for o in accepted if o in OPTION_FLAGS]
    flags = ", ".join(OPTION_FLAGS.get(o, o) for o in extra)
    verb = "does" if len(extra) == 1 else "do"
    raise InvalidParameterError(f"{flags} {verb} not apply to --method {method} (--device {device}); it takes "
                                f"{', '.join(takes) if takes else 'no planner flag'}")


def limit_flag(flag: str, value: float, field: str, unit: str, si: float) -> float:
    """A limit flag's value in SI (``si`` per ``unit``), refused in the flag's own unit when it is not
    finite and > 0, outside the limit's :data:`~tsa_topp.params.LIMIT_RANGES`, or outside its
    plausible range (``--torque = 0.035 mN·m is outside …: did you mean 35 mN·m, i.e. 0.035 N·m?``)."""
    if not (math.isfinite(value) and value > 0):
        raise InvalidParameterError(f"{flag} = {value:g} {unit} must be finite and > 0")
    lo, hi, _, why = LIMIT_RANGES[field]
    if not lo <= value * si <= hi:
        low = value * si < lo
        raise InvalidParameterError(f"{flag} = {value:g} {unit} is {'below' if low else 'beyond'} "
                                    f"{(lo if low else hi) / si:g} {unit}: {why}")
    spec = LIMITS_PLAUSIBLE[field]
    others = ((spec.unit, 1.0 / si),) if unit != spec.unit else ()
    others += tuple((n, f / si) for n, f in spec.units if n != unit)
    check_plausible(flag, value, Plausible(spec.low / si, spec.high / si, unit, spec.what, others))
    return value * si


def _digits4(x: float, up: bool) -> float:
    """``x`` rounded up (or down) to 4 significant digits: a printed bound that still holds."""
    if not (math.isfinite(x) and x > 0):
        return x
    step = 10.0 ** (math.floor(math.log10(x)) - 3)
    return (math.ceil(x / step) if up else math.floor(x / step)) * step


def position_hint(message: str, start_mm: float, goal_mm: float, high_m: float) -> str:
    """A position error of ``--from``/``--to`` with "positions are in mm" when a value outside the
    operating range [MIN_CONTRACTION, ``high_m``] would lie inside it read as metres."""
    looks_metres = [f"--{n} {v * 1e3:g}" for n, v in (("from", start_mm), ("to", goal_mm))
                    if v * MM[1] < MIN_CONTRACTION <= v <= high_m]
    if looks_metres and "operating range" in message:
        return f"{message} (positions are in mm: did you mean {' '.join(looks_metres)}?)"
    return message


def holding_hint(exc: InfeasibleTransitionError, tr_args: tuple, flags_given: set[str]) -> InfeasibleTransitionError:
    """A rest check's error of ``Transition(*tr_args)`` with the least limit that passes it, named by its
    flag: ``--torque`` of at least the larger holding torque of the two ends, ``--tension-min`` of at
    most the smaller resting tension."""
    start, goal, p, lim = tr_args
    message = str(exc)
    d = 1.0 if goal > start else -1.0
    if "holding torque" in message:
        need = max(abs(float(model.motor_torque(p, x, 0.0, 0.0, d))) for x in (start, goal))
        message = message.replace(f"max_torque = {lim.max_torque * 1e3:.4g} mN·m",
                                  f"{'--torque' if 'torque' in flags_given else 'the torque limit'} = "
                                  f"{lim.max_torque * 1e3:.4g} mN·m")
        message += f"; the least --torque that holds both ends is {_digits4(need * 1e3, up=True):g} mN·m"
    elif "resting tension" in message:
        rest = min(float(model.tension(p, x, 0.0, 0.0, d)) for x in (start, goal))
        message = message.replace(f"min_tension = {lim.min_tension:.4g} N",
                                  f"{'--tension-min' if 'tension_min' in flags_given else 'the tension floor'} = "
                                  f"{lim.min_tension:.4g} N")
        message += f"; --tension-min must be at most {_digits4(rest, up=False):g} N for both ends"
    return InfeasibleTransitionError(message)


def joint_angles(args, device: str, reference: tuple[float, float] | None = None) -> tuple[float, float]:
    """The ends of a joint device's move, ``--from-deg`` and ``--to-deg`` [deg], each finite; both
    flags, or neither for a device with a ``reference`` move [deg]."""
    ends = (args.start_deg, args.goal_deg)
    if reference is not None and ends == (None, None):
        ends = reference
    missing = [flag for value, flag in zip(ends, ("--from-deg", "--to-deg")) if value is None]
    if missing:
        raise InvalidParameterError(f"--device {device} needs {missing[0]} [deg]" if reference is None else
                                    f"--device {device} needs both --from-deg and --to-deg [deg], or neither "
                                    f"(the reference move)")
    for value, flag in zip(ends, ("--from-deg", "--to-deg")):
        if not math.isfinite(value):
            raise InvalidParameterError(f"{flag} = {value:g}° must be a finite number")
    return ends


def joint_move(move: type, args, device: str, device_of: Callable, flags: Callable[[str], str],
               reference: tuple[float, float] | None = None, limits_of: Callable = lambda limits: limits):
    """A joint device's ``move`` (start, goal [rad], params, limits) of the command line: its ends
    in degrees (:func:`joint_angles`; → rad here, once), ``device_of(args)`` the device and its
    limits, adjusted by ``limits_of``. A refused move is re-raised in the user's words: ``flags``
    (message) names its ends by their flags, :func:`limit_words` the limits set by a flag."""
    start, goal = joint_angles(args, device, reference)
    params, limits = device_of(args)
    limits = limits_of(limits)
    try:
        return move(math.radians(start), math.radians(goal), params, limits)
    except InvalidParameterError as exc:
        raise InvalidParameterError(flags(str(exc))) from None
    except InfeasibleTransitionError as exc:
        raise InfeasibleTransitionError(limit_words(str(exc), args)) from None


def limit_words(message: str, args) -> str:
    """A rest check's message (a joint device's: the pair, the spring-return joint) with a limit the
    user set by a flag named by that flag, in its unit."""
    for flag, pattern in (("torque", r"max_torque(_\d)? = "), ("tension_max", r"max_tension(_\d)? = "),
                          ("tension_min", r"(min_tension(_\d)?|T_min) = ")):
        if getattr(args, flag, None) is not None:
            message = re.sub(pattern, f"--{flag.replace('_', '-')} = ", message)
    return message


def transition(start_mm: float, goal_mm: float, params, limits, flags_given: set[str]) -> Transition:
    """``Transition`` of the flags (mm → m here), its errors in the flags' words."""
    args = (start_mm * MM[1], goal_mm * MM[1], params, limits)
    try:
        return Transition(*args)
    except InfeasibleTransitionError as exc:
        raise holding_hint(exc, args, flags_given) from None
    except InvalidParameterError as exc:
        raise InvalidParameterError(position_hint(str(exc), start_mm, goal_mm, params.max_contraction)) from None


_CHOICE = re.compile(r"argument (?P<arg>[^:]+): invalid choice: '(?P<word>[^']*)' \(choose from (?P<valid>.*)\)$")
_UNRECOGNIZED = re.compile(r"unrecognized arguments: (?P<words>.*)$")


def with_suggestions(message: str, option_strings: Iterable[str]) -> str:
    """An argparse error with "did you mean" for an invalid choice or an unknown flag."""
    m = _CHOICE.search(message)
    if m:
        valid = [v.strip().strip("'") for v in m.group("valid").split(",")]
        return message + did_you_mean(m.group("word"), valid)
    m = _UNRECOGNIZED.search(message)
    if m:
        hints = [w + did_you_mean(w.split("=")[0], option_strings) for w in m.group("words").split()
                 if w.startswith("-")]
        if any("did you mean" in h for h in hints):
            return message + " — " + "; ".join(h for h in hints if "did you mean" in h)
    return message
