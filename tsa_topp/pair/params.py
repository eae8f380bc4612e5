"""Parameters and limits of the antagonistic pair (docs/model.md §6), and their TOML files.

:class:`PairParams` holds two strings (each a :class:`~tsa_topp.TSAParams`, of which the pair uses
the string and motor part: L, r, I, τ_c, b_θ, K_r*, K_L*; the payload part is replaced by the
joint's), the pulley radius ρ, the contraction X⁰ of both strings at q = 0, the joint's inertia,
friction and gravity torque, and the joint range. ``PairParams()`` is the reference pair of §6.3:
two strings of the single testbed, ρ = 12.5 mm, X⁰ = 20 mm and the single testbed's payload
reflected through the pulley (I_q = m ρ², b_q = b_X ρ², τ_cq = F_c ρ, G₀ = m g ρ), q ∈ [−1, 1] rad.

:class:`PairLimits` holds the limits of each side (motor i and string i: a
:class:`~tsa_topp.Limits`) and the optional string safe load T_max (off by default).

Parameter files are TOML with the unit in every key, the key names of the single device where the
quantity is the same::

    [pair]                 # all keys required
    pulley_radius_m = 0.0125
    rest_contraction_m = 0.02
    ...
    [tsa]                  # both strings; or [tsa_1] and [tsa_2]; all keys required
    length_m = 0.169
    ...
    [limits]               # optional, both sides; or [limits_1] and [limits_2]
    max_torque_Nm = 0.035
    max_speed_rad_s = 1000.0
    min_tension_N = 5.0
    max_tension_N = 60.0   # optional: T_max (off when absent)
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..checks import require_instance
from ..errors import InvalidParameterError
from .. import plausibility as pl
from ..params import (JOINT_KEYS, JOINT_PLAUSIBLE, LIMIT_KEYS, STRING_KEYS, GRAVITY, Limits, TSAParams, build,
                      check_field, check_tables, read_table, read_toml, table_values, toml_keys, write_toml)
from ..plausibility import beyond_plausible, check_plausible
from ..transition import MIN_CONTRACTION

__all__ = ["PairParams", "PairLimits", "load_pair_toml", "save_pair_toml", "PAIR_PLAUSIBLE",
           "PAIR_KEYS", "MAX_TENSION_KEY"]

_REF = TSAParams()
_RHO = 12.5e-3

# field -> (TOML key, must be strictly positive; None: any finite number), the joint's as the spring-return's
_PAIR_KEYS = {"pulley_radius": JOINT_KEYS["pulley_radius"], "rest_contraction": ("rest_contraction_m", True),
              **{f: JOINT_KEYS[f] for f in ("joint_inertia", "joint_viscous", "joint_coulomb")},
              "gravity_torque": ("gravity_torque_Nm", None), "min_angle": ("min_angle_rad", None),
              "max_angle": ("max_angle_rad", None)}
#: field -> TOML key of the ``[pair]`` table, and the optional key of T_max in a limits table
PAIR_KEYS = toml_keys(_PAIR_KEYS)
MAX_TENSION_KEY = "max_tension_N"
#: field -> the plausible range of each PairParams field (docs/model.md §1.4); the gravity torque
#: has none: any value is a statement the holding-torque check at the move's ends judges.
PAIR_PLAUSIBLE = {**JOINT_PLAUSIBLE, "rest_contraction": pl.CONTRACTION, "min_angle": pl.ANGLE, "max_angle": pl.ANGLE}


@dataclass(frozen=True)
class PairParams:
    """Two TSAs on a pulley at a revolute joint (docs/model.md E20–E22), SI units.

    Parameters
    ----------
    tsa_1, tsa_2 : TSAParams — string 1 (contracts as q grows) and string 2; only their string and
        motor fields (:data:`tsa_topp.params.STRING_FIELDS`) are used
    pulley_radius : float — ρ [m]
    rest_contraction : float — X⁰, the contraction of both strings at q = 0 [m]
    joint_inertia : float — I_q [kg·m²]
    joint_viscous : float — b_q [N·m·s/rad]
    joint_coulomb : float — τ_cq [N·m]
    gravity_torque : float — G₀ of the gravity torque G₀ sin q [N·m] (0: no gravity; any sign)
    min_angle, max_angle : float — joint range [rad]; the planners also keep both strings in their
        operating range [MIN_CONTRACTION, 0.3 L] (:attr:`angle_range`)
    """

    tsa_1: TSAParams = field(default_factory=TSAParams)
    tsa_2: TSAParams = field(default_factory=TSAParams)
    pulley_radius: float = _RHO
    rest_contraction: float = 20e-3
    joint_inertia: float = _REF.mass * _RHO**2
    joint_viscous: float = _REF.payload_viscous * _RHO**2
    joint_coulomb: float = _REF.payload_coulomb * _RHO
    gravity_torque: float = _REF.mass * GRAVITY * _RHO
    min_angle: float = -1.0
    max_angle: float = 1.0

    def __post_init__(self) -> None:
        require_instance("PairParams.tsa_1", self.tsa_1, TSAParams)
        require_instance("PairParams.tsa_2", self.tsa_2, TSAParams)
        for name, (_, positive) in _PAIR_KEYS.items():
            check_field("PairParams", name, getattr(self, name), positive)
        for name, spec in PAIR_PLAUSIBLE.items():
            check_plausible(f"PairParams.{name}", getattr(self, name), spec)
        if self.min_angle >= self.max_angle:
            raise InvalidParameterError(
                f"PairParams.min_angle = {self.min_angle} rad must be below max_angle = {self.max_angle} rad")
        for i, p in enumerate(self.strings, 1):
            if not MIN_CONTRACTION < self.rest_contraction < p.max_contraction:
                raise InvalidParameterError(
                    f"PairParams.rest_contraction = {self.rest_contraction * 1e3:.4g} mm must be inside the "
                    f"operating range ({MIN_CONTRACTION * 1e3:.4g} mm, {p.max_contraction * 1e3:.4g} mm) "
                    f"(0.3 L) of string {i}")
        lo, hi = self.angle_range
        if lo >= hi:
            raise InvalidParameterError(
                f"PairParams: the joint range [{self.min_angle:.4g}, {self.max_angle:.4g}] rad leaves no angle "
                f"where both strings are in their operating range")

    @property
    def strings(self) -> tuple[TSAParams, TSAParams]:
        return self.tsa_1, self.tsa_2

    def string_limits(self, i: int) -> tuple[float, float, str, str]:
        """(q_lo, q_hi, what sets q_lo, what sets q_hi) from string ``i``'s operating range alone (E20)."""
        p, x0, rho = self.strings[i - 1], self.rest_contraction, self.pulley_radius
        released, contracted = (MIN_CONTRACTION - x0) / rho, (p.max_contraction - x0) / rho
        lo_s = f"string {i} would be released below {MIN_CONTRACTION * 1e3:.4g} mm"
        hi_s = f"string {i} would be contracted beyond 0.3 L = {p.max_contraction * 1e3:.4g} mm"
        if i == 1:  # X₁ = X⁰ + ρ q
            return released, contracted, lo_s, hi_s
        return -contracted, -released, hi_s, lo_s  # X₂ = X⁰ − ρ q

    @property
    def angle_range(self) -> tuple[float, float]:
        """Admissible joint angles [rad]: the joint range and both strings' operating ranges."""
        lo1, hi1, _, _ = self.string_limits(1)
        lo2, hi2, _, _ = self.string_limits(2)
        return max(self.min_angle, lo1, lo2), min(self.max_angle, hi1, hi2)


@dataclass(frozen=True)
class PairLimits:
    """Limits of both sides of the pair (docs/model.md §6.2), SI units.

    Parameters
    ----------
    side_1, side_2 : Limits — motor i (|τ_i| ≤ τ_n, |θ̇_i| ≤ θ̇_n) and string i (T_i ≥ T_min)
    max_tension_1, max_tension_2 : float — optional safe load T_i ≤ T_max [N]; ``inf`` (default): off
    """

    side_1: Limits = field(default_factory=Limits)
    side_2: Limits = field(default_factory=Limits)
    max_tension_1: float = math.inf
    max_tension_2: float = math.inf

    def __post_init__(self) -> None:
        require_instance("PairLimits.side_1", self.side_1, Limits)
        require_instance("PairLimits.side_2", self.side_2, Limits)
        for i, side in enumerate(self.sides, 1):
            t_max = getattr(self, f"max_tension_{i}")
            if isinstance(t_max, bool) or not isinstance(t_max, (int, float)) or math.isnan(t_max):
                raise InvalidParameterError(f"PairLimits.max_tension_{i} must be a number [N], got {t_max!r}")
            if not t_max > side.min_tension:
                raise InvalidParameterError(
                    f"PairLimits.max_tension_{i} = {t_max:g} N must be above min_tension = {side.min_tension:g} N")
            if math.isfinite(t_max):
                check_plausible(f"PairLimits.max_tension_{i}", t_max, pl.MAX_TENSION)

    @classmethod
    def both(cls, limits: Limits = Limits(), max_tension: float = math.inf) -> "PairLimits":
        """The same limits on both sides."""
        return cls(limits, limits, max_tension, max_tension)

    def replaced(self, **changes: float) -> "PairLimits":
        """Both sides with the :class:`~tsa_topp.Limits` fields ``changes`` replaced (a limit flag)."""
        return dataclasses.replace(self, side_1=self.side_1.replaced(**changes), side_2=self.side_2.replaced(**changes))

    @property
    def sides(self) -> tuple[Limits, Limits]:
        return self.side_1, self.side_2

    @property
    def max_tensions(self) -> tuple[float, float]:
        return self.max_tension_1, self.max_tension_2

    def tightened(self, margin: float) -> "PairLimits":
        """Both sides backed off by the relative ``margin`` (torque, speed, T_max down; T_min up)."""
        with beyond_plausible():  # a back-off of limits already accepted is no unit slip
            return PairLimits(self.side_1.tightened(margin), self.side_2.tightened(margin),
                              self.max_tension_1 * (1.0 - margin), self.max_tension_2 * (1.0 - margin))


# --------------------------------------------------------------------------- TOML
def _one_or_two(data: dict, name: str, source: str, required: bool) -> tuple[Any, Any] | None:
    """The tables of ``[name]`` (both sides) or ``[name_1]`` and ``[name_2]``; None when absent."""
    one, two = name in data, (f"{name}_1" in data, f"{name}_2" in data)
    if one and any(two):
        raise InvalidParameterError(
            f"{source}: [{name}] (both sides) and [{name}_1]/[{name}_2] (one side each) cannot be mixed")
    if one:
        return data[name], data[name]
    if all(two):
        return data[f"{name}_1"], data[f"{name}_2"]
    if any(two):
        raise InvalidParameterError(f"{source}: missing table [{name}_{2 if two[0] else 1}] "
                                    f"(give [{name}] for both sides, or [{name}_1] and [{name}_2])")
    if required:
        raise InvalidParameterError(f"{source}: missing table [{name}] (or [{name}_1] and [{name}_2])")
    return None


def load_pair_toml(path: str | Path) -> tuple[PairParams, PairLimits | None]:
    """Read a pair parameter file (format in the module docstring).

    Returns
    -------
    params : PairParams
    limits : PairLimits or None — None when the file has no limits table

    Raises
    ------
    InvalidParameterError
        Unreadable file, TOML syntax error, a missing, unknown or mixed table or key, a non-numeric
        or out-of-range value (the message starts with the file name).
    """
    source = str(path)
    data = read_toml(path, "pair parameter file")
    check_tables(data, ("limits", "limits_1", "limits_2", "pair", "tsa", "tsa_1", "tsa_2"), ("pair",), source,
                 {"pair": "a pair file describes the joint there; a single-device file is read by --device single"})
    joint = table_values(data["pair"], PAIR_KEYS, "pair", source)
    hint = " (a pair string has no payload: the joint's inertia, friction and gravity are in [pair])"
    strings = [read_table(table, TSAParams, STRING_KEYS, "tsa" if "tsa" in data else f"tsa_{i}", source, hint=hint)
               for i, table in enumerate(_one_or_two(data, "tsa", source, required=True), 1)]
    params = build(PairParams, dict(joint, tsa_1=strings[0], tsa_2=strings[1]), {"pair": PAIR_KEYS}, source)
    tables = _one_or_two(data, "limits", source, required=False)
    if tables is None:
        return params, None
    sides, t_max, keys = [], [], {**toml_keys(LIMIT_KEYS), "max_tension": MAX_TENSION_KEY}
    for i, table in enumerate(tables, 1):
        section = "limits" if "limits" in data else f"limits_{i}"
        values = table_values(table, keys, section, source, optional=("max_tension",))
        t_max.append(values.pop("max_tension", math.inf))
        sides.append(build(Limits, values, {section: keys}, source))
    named = ({"limits": {"max_tension_1": MAX_TENSION_KEY, "max_tension_2": MAX_TENSION_KEY}} if "limits" in data
             else {f"limits_{i}": {f"max_tension_{i}": MAX_TENSION_KEY} for i in (1, 2)})
    return params, build(PairLimits, dict(side_1=sides[0], side_2=sides[1], max_tension_1=t_max[0],
                                          max_tension_2=t_max[1]), named, source)


def save_pair_toml(path: str | Path, params: PairParams, limits: PairLimits | None = None) -> None:
    """Write ``params`` (and ``limits``) in the format :func:`load_pair_toml` reads; one table for
    both sides where the two sides are equal."""
    require_instance("params", params, PairParams)
    tables = {"pair": {key: getattr(params, f) for f, key in PAIR_KEYS.items()}}
    s1, s2 = ({key: getattr(p, f) for f, key in STRING_KEYS.items()} for p in params.strings)
    tables |= {"tsa": s1} if s1 == s2 else {"tsa_1": s1, "tsa_2": s2}
    if limits is not None:
        require_instance("limits", limits, PairLimits)
        s1, s2 = ({key: getattr(side, f) for f, (key, _) in LIMIT_KEYS.items()}
                  | ({MAX_TENSION_KEY: t_max} if math.isfinite(t_max) else {})
                  for side, t_max in zip(limits.sides, limits.max_tensions))
        tables |= {"limits": s1} if s1 == s2 else {"limits_1": s1, "limits_2": s2}
    write_toml(path, tables)
