"""The range a real device's value lies in, per quantity, so that a unit mistake cannot pass silently.

Every parameter and limit is in SI and every TOML key names its unit, yet ``length_m = 250`` (mm
typed into a metre key) or ``max_torque_Nm = 35`` (mN·m typed as N·m) are valid numbers that plan.
Each quantity here has a plausible range, wide enough for every real TSA (tens of times around the
reference rig, docs/model.md §1.4) and far narrower than the 1000× of a unit slip. A value outside
it is refused with an :class:`~tsa_topp.errors.InvalidParameterError` that names the quantity, the
value, the range and the unit the value would be plausible in ("did you mean 0.25 m, i.e. 250
mm?"). Where a real device can be that far off (a string's stiffness spans elastic cords to steel
cable; a spring preloaded by turns), :attr:`Plausible.warn` makes it a
:class:`~tsa_topp.errors.PlausibilityWarning` instead.

A caller that means such a value (a test of the planners' arithmetic at 1e3 N·m) builds it inside
``with beyond_plausible():``; the hard ranges of :data:`tsa_topp.params.LIMIT_RANGES` still apply.
"""
from __future__ import annotations

import contextlib
import contextvars
import math
import warnings
from dataclasses import dataclass
from typing import Iterator

from .errors import InvalidParameterError, PlausibilityWarning

__all__ = ["Plausible", "check_plausible", "beyond_plausible", "suggestion", "MM", "DEG"]

MM = ("mm", 1e-3)
DEG = ("°", math.pi / 180.0)
_CM = ("cm", 1e-2)
_UM = ("µm", 1e-6)
_G = ("g", 1e-3)
_MNM = ("mN·m", 1e-3)
_NMM = ("N·mm", 1e-3)
_GCM2 = ("g·cm²", 1e-7)
_KGCM2 = ("kg·cm²", 1e-4)
_KN = ("kN", 1e3)
_MN = ("mN", 1e-3)

_SKIP = contextvars.ContextVar("tsa_topp_beyond_plausible", default=False)


@dataclass(frozen=True)
class Plausible:
    """The plausible range of one quantity.

    Attributes
    ----------
    low, high : float — the range [``unit``]; ``low`` applies to ``|value|`` when ``signed``
    unit : str — the SI unit the value is in
    what : str — the quantity in words, for the message
    units : tuple of (name, SI per unit) — units people write this quantity in: a value outside
        the range that would lie inside it read in one of them is the suggestion
    warn : bool — a real device can lie outside: a PlausibilityWarning instead of an error
    signed : bool — any sign: the range bounds ``|value|`` (``low`` 0 there)
    """

    low: float
    high: float
    unit: str
    what: str
    units: tuple[tuple[str, float], ...] = ()
    warn: bool = False
    signed: bool = False

    def contains(self, value: float) -> bool:
        v = abs(value) if self.signed else value
        # 0 is its own statement (no friction, no spring), never a unit slip
        return v == 0.0 or self.low <= v <= self.high


def suggestion(value: float, spec: Plausible) -> str:
    """": did you mean …?" for a value outside ``spec`` ("" when no common unit brings it inside):
    first the value read in one of :attr:`Plausible.units`, then the value converted twice."""
    def written(v: float, name: str) -> str:
        return f"{v:g}{'' if name == '°' else ' '}{name}"

    for name, si in spec.units:
        if spec.contains(value * si):
            return f": did you mean {value * si:.4g} {spec.unit}, i.e. {written(value, name)}?"
    for name, si in spec.units:
        if spec.contains(value / si):
            return (f": did you mean {value / si:.4g} {spec.unit}, i.e. {written(value / si / si, name)}? "
                    f"({value:g} {spec.unit} looks converted twice)")
    return ""


def _range(spec: Plausible) -> str:
    if spec.signed:
        return f"|value| <= {spec.high:g} {spec.unit}"
    return f"[{spec.low:g}, {spec.high:g}] {spec.unit}"


def check_plausible(name: str, value: float, spec: Plausible) -> None:
    """Refuse (or warn about, :attr:`Plausible.warn`) a finite ``value`` outside ``spec``.

    Parameters
    ----------
    name : str — the quantity as the caller knows it (``TSAParams.length``, a TOML key, a flag)
    value : float — already checked to be a finite number [SI]
    spec : Plausible
    """
    if _SKIP.get() or spec.contains(value):
        return
    hint = suggestion(value, spec)
    if spec.warn:
        warnings.warn(f"{name} = {value:g} {spec.unit} is outside the usual range {_range(spec)} of {spec.what} "
                      f"(a real device can be; check its unit{hint.replace(': did', ', did') if hint else ''})",
                      PlausibilityWarning, stacklevel=4)
        return
    raise InvalidParameterError(f"{name} = {value:g} {spec.unit} is outside the plausible range {_range(spec)} of "
                                f"{spec.what}{hint or ': no real device has it'}")


@contextlib.contextmanager
def beyond_plausible() -> Iterator[None]:
    """Inside this block parameters and limits are not held to their plausible ranges (only to what
    the arithmetic needs): for a value meant to lie far outside them, such as a test at the edge."""
    token = _SKIP.set(True)
    try:
        yield
    finally:
        _SKIP.reset(token)


#: The units of the single device's quantities (:mod:`tsa_topp.params`), reused by the devices on it.
LENGTH = Plausible(5e-3, 5.0, "m", "a TSA string's length", (MM, _CM))
RADIUS = Plausible(1e-5, 1e-2, "m", "a TSA string's radius", (MM, _UM))
MASS = Plausible(1e-4, 1e3, "kg", "a TSA's payload mass", (_G,))
INERTIA = Plausible(1e-10, 1e-2, "kg·m²", "a motor's rotor inertia", (_GCM2, _KGCM2))
MOTOR_COULOMB = Plausible(1e-7, 1.0, "N·m", "a motor's Coulomb friction", (_MNM, _NMM))
MOTOR_VISCOUS = Plausible(1e-12, 1e-2, "N·m·s/rad", "a motor's viscous friction", (("mN·m·s/rad", 1e-3),
                                                                                        ("µN·m·s/rad", 1e-6)))
PAYLOAD_COULOMB = Plausible(1e-4, 1e4, "N", "a payload's Coulomb friction", (_MN,))
PAYLOAD_VISCOUS = Plausible(1e-6, 1e5, "N·s/m", "a payload's viscous friction", (("N·s/mm", 1e3),))
STIFFNESS = Plausible(100.0, 1e7, "N", "a string's normalized stiffness (elastic cord to steel cable)", (_KN,),
                      warn=True)
GRAVITY = Plausible(0.1, 100.0, "m/s²", "gravity", (("mm/s²", 1e-3),))
LOAD_STIFFNESS = Plausible(1e-3, 1e7, "N/m", "a load spring's stiffness", (("N/mm", 1e3),))
LOAD_FREE = Plausible(0.0, 1.0, "m", "a load spring's free contraction", (MM,), warn=True, signed=True)
MAX_TORQUE = Plausible(1e-4, 10.0, "N·m", "a TSA motor's torque bound", (_MNM, _NMM))
MAX_SPEED = Plausible(1.0, 1e5, "rad/s", "a motor's speed bound", (("krad/s", 1e3),))
MIN_TENSION = Plausible(1e-6, 1e3, "N", "a string's minimum tension", (_MN,))
#: The pair's and the spring-return joint's own quantities (:mod:`tsa_topp.pair.params`,
#: :mod:`tsa_topp.devices.spring_return`).
PULLEY = Plausible(1e-3, 0.5, "m", "a pulley's radius", (MM, _CM))
CONTRACTION = Plausible(0.0, 1.5, "m", "a string's contraction (0.3 L of the longest string)", (MM,), signed=True)
JOINT_INERTIA = Plausible(1e-7, 10.0, "kg·m²", "a joint's inertia", (_GCM2, _KGCM2))
JOINT_VISCOUS = Plausible(1e-9, 10.0, "N·m·s/rad", "a joint's viscous friction", (("mN·m·s/rad", 1e-3),))
JOINT_COULOMB = Plausible(1e-6, 100.0, "N·m", "a joint's Coulomb friction", (_MNM, _NMM))
ANGLE = Plausible(0.0, 2 * math.pi, "rad", "a joint angle", (DEG,), signed=True)
SPRING_RATE = Plausible(1e-5, 1e3, "N·m/rad", "a return spring's rate", (("N·mm/rad", 1e-3),))
SPRING_ANGLE = Plausible(0.0, 4 * math.pi, "rad", "a spring's free angle (two turns)", (DEG,), warn=True, signed=True)
MAX_TENSION = Plausible(1e-3, 1e4, "N", "a string's safe load", (_MN,))
