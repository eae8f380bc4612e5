"""Physical parameters of a TSA and the limits a motion must respect.

Both are frozen dataclasses in SI units, validated on construction. ``TSAParams()`` is the
reference testbed of docs/model.md §1.3, ``Limits()`` its reference limits
(|τ| ≤ 35 mN·m, |θ̇| ≤ 1000 rad/s, T ≥ 5 N).

Parameter files are TOML with the unit in every key name, so a file can be read without this
code at hand::

    [tsa]
    length_m = 0.169
    ...
    [limits]            # optional
    max_torque_Nm = 0.035
    ...
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

from . import plausibility as pl
from .errors import InvalidParameterError
from .plausibility import beyond_plausible, check_plausible

__all__ = ["TSAParams", "Limits", "load_toml", "save_toml", "read_toml", "table_values", "GRAVITY", "LIMIT_RANGES", "PLAUSIBLE",
           "LIMITS_PLAUSIBLE", "beyond_plausible", "did_you_mean", "in_key_words", "check_field", "check_tables",
           "build", "read_table", "write_toml", "toml_keys", "STRING_FIELDS", "STRING_KEYS", "JOINT_KEYS",
           "JOINT_PLAUSIBLE"]

GRAVITY = 9.81  # m/s², the value docs/model.md uses

# field name -> (TOML key, must be strictly positive)
TSA_KEYS = {
    "length": ("length_m", True),
    "radius": ("radius_m", True),
    "mass": ("mass_kg", True),
    "inertia": ("inertia_kg_m2", True),
    "motor_coulomb": ("motor_coulomb_Nm", False),
    "motor_viscous": ("motor_viscous_Nms_per_rad", False),
    "payload_coulomb": ("payload_coulomb_N", False),
    "payload_viscous": ("payload_viscous_Ns_per_m", False),
    "k_radial": ("k_radial_N", True),
    "k_axial": ("k_axial_N", True),
    "gravity": ("gravity_m_s2", False),
}
#: Optional [tsa] keys (field -> (TOML key, default)): a linear spring on the load, absent from a
#: payload's file (and not written by :func:`save_toml` while it is zero).
TSA_OPTIONAL_KEYS = {
    "load_stiffness": ("load_stiffness_N_per_m", 0.0),
    "load_free_contraction": ("load_free_contraction_m", 0.0),
}
LIMIT_KEYS = {
    "max_torque": ("max_torque_Nm", True),
    "max_speed": ("max_speed_rad_s", True),
    "min_tension": ("min_tension_N", True),
}
#: field -> (lowest, highest, unit, why): the closed range each limit must lie in [SI]. Far beyond
#: any TSA motor the planners' arithmetic breaks down (1e308 overflows their squares: NaN, raw
#: warnings, solver failures; ruckig's constant limits lose their meaning from 1e9 rad/s); every
#: planner plans the reference moves at 1e3 N·m, and all but toppra at 1e6 rad/s (measured). The
#: tension floor is what the verifier can judge: it holds T ≥ T_min to 1e-6 relative, 1e-12 N at
#: the floor, about 100 times the float64 rounding of a tension of tens of newtons after the
#: model's arithmetic (the phase plane's plans, on T_min along their descents, fail that judgement
#: from T_min = 1e-12 N on).
LIMIT_RANGES = {
    "max_torque": (0.0, 1e3, "N·m", "no TSA motor comes near it"),
    "max_speed": (0.0, 1e6, "rad/s", "no motor comes near it (9.5 million rpm)"),
    "min_tension": (1e-6, math.inf, "N", "below it the verifier cannot judge T >= T_min in float64"),
}

#: field -> the plausible range of each TSAParams field (docs/model.md §1.4; :mod:`tsa_topp.plausibility`)
PLAUSIBLE = {
    "length": pl.LENGTH, "radius": pl.RADIUS, "mass": pl.MASS, "inertia": pl.INERTIA,
    "motor_coulomb": pl.MOTOR_COULOMB, "motor_viscous": pl.MOTOR_VISCOUS, "payload_coulomb": pl.PAYLOAD_COULOMB,
    "payload_viscous": pl.PAYLOAD_VISCOUS, "k_radial": pl.STIFFNESS, "k_axial": pl.STIFFNESS, "gravity": pl.GRAVITY,
    "load_stiffness": pl.LOAD_STIFFNESS, "load_free_contraction": pl.LOAD_FREE,
}
#: field -> the plausible range of each Limits field (inside its hard :data:`LIMIT_RANGES`)
LIMITS_PLAUSIBLE = {"max_torque": pl.MAX_TORQUE, "max_speed": pl.MAX_SPEED, "min_tension": pl.MIN_TENSION}

#: The TSAParams fields of the string and its motor (L, r, I, τ_c, b_θ, K_r*, K_L*): what a device
#: whose load is a joint on a pulley (the pair, the spring-return joint) takes of a TSA; its
#: payload is the joint's. field -> TOML key (the single device's)
STRING_FIELDS = ("length", "radius", "inertia", "motor_coulomb", "motor_viscous", "k_radial", "k_axial")
STRING_KEYS = {f: TSA_KEYS[f][0] for f in STRING_FIELDS}
#: The fields of a joint on a pulley that the pair and the spring-return joint share: field ->
#: (TOML key, must be strictly positive), and their plausible ranges (docs/model.md §1.4).
JOINT_KEYS = {
    "pulley_radius": ("pulley_radius_m", True),
    "joint_inertia": ("joint_inertia_kg_m2", True),
    "joint_viscous": ("joint_viscous_Nms_per_rad", False),
    "joint_coulomb": ("joint_coulomb_Nm", False),
}
JOINT_PLAUSIBLE = {"pulley_radius": pl.PULLEY, "joint_inertia": pl.JOINT_INERTIA, "joint_viscous": pl.JOINT_VISCOUS,
                   "joint_coulomb": pl.JOINT_COULOMB}


def check_field(owner: str, name: str, value: Any, positive: bool | None) -> None:
    """``owner.name`` must be a finite number, > 0 (``positive``), ≥ 0 (False) or any (None); else
    InvalidParameterError naming it and its value. Every device's parameters are checked by it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidParameterError(
            f"{owner}.{name} must be a number, got {value!r} ({type(value).__name__})"
        )
    if not math.isfinite(value):
        raise InvalidParameterError(f"{owner}.{name} = {value} is not finite")
    if positive and value <= 0:
        raise InvalidParameterError(f"{owner}.{name} = {value} must be > 0")
    if positive is False and value < 0:
        raise InvalidParameterError(f"{owner}.{name} = {value} must be >= 0")


@dataclass(frozen=True)
class TSAParams:
    """Identified parameters of a twisted string actuator (docs/model.md §1.3), SI units.

    Parameters
    ----------
    length : float — string length L [m]
    radius : float — string radius r [m]
    mass : float — payload mass m [kg]
    inertia : float — motor rotor inertia I [kg·m²]
    motor_coulomb : float — motor Coulomb friction τ_c [N·m]
    motor_viscous : float — motor viscous friction b_θ [N·m·s/rad]
    payload_coulomb : float — payload Coulomb friction F_c [N]
    payload_viscous : float — payload viscous friction b_X [N·s/m]
    k_radial : float — normalized radial stiffness K_r* [N] (acts as a force in E9–E10)
    k_axial : float — normalized axial stiffness K_L* [N]
    gravity : float — gravitational acceleration g [m/s²], ≥ 0 (0: a horizontal load, held
        only by a load spring)
    load_stiffness : float — stiffness k_L of a linear spring on the load [N/m], ≥ 0 (0: none)
    load_free_contraction : float — contraction X_L where that spring's force is zero [m] (any
        finite value; may lie outside the operating range: a preloaded spring)

    Each field lies in its :data:`PLAUSIBLE` range (docs/model.md §1.4: ``TSAParams(length=169)``
    is refused as 169 m, naming 169 mm); outside a range a real string can have (its stiffness, the
    load spring's free contraction) a :class:`~tsa_topp.errors.PlausibilityWarning` says so instead.

    The load the string holds at rest is :func:`tsa_topp.model.load_force`,
    m g + k_L (X − X_L); with k_L = 0 (the default) it is the payload's weight m g.
    """

    length: float = 0.169
    radius: float = 0.78e-3
    mass: float = 2.05
    inertia: float = 15.68e-7
    motor_coulomb: float = 1.97e-3
    motor_viscous: float = 2.31e-6
    payload_coulomb: float = 2.11
    payload_viscous: float = 7.31
    k_radial: float = 11.67e3
    k_axial: float = 10.02e3
    gravity: float = GRAVITY
    load_stiffness: float = 0.0
    load_free_contraction: float = 0.0

    def __post_init__(self) -> None:
        for name, (_, positive) in TSA_KEYS.items():
            check_field("TSAParams", name, getattr(self, name), positive)
        check_field("TSAParams", "load_stiffness", self.load_stiffness, False)
        x_l = self.load_free_contraction
        if isinstance(x_l, bool) or not isinstance(x_l, (int, float)) or not math.isfinite(x_l):
            raise InvalidParameterError(f"TSAParams.load_free_contraction = {x_l!r} must be a finite number [m]")
        for name, spec in PLAUSIBLE.items():  # before the relations: a unit slip is the likelier cause
            check_plausible(f"TSAParams.{name}", getattr(self, name), spec)
        if self.mass * self.gravity == 0.0 and self.load_stiffness == 0.0:
            raise InvalidParameterError(
                f"TSAParams.gravity = {self.gravity} m/s² with load_stiffness = 0 N/m: nothing loads the string "
                f"(a horizontal load needs a load spring, load_stiffness > 0)")
        if self.radius >= self.length:
            raise InvalidParameterError(
                f"TSAParams.radius = {self.radius} m must be below the string length {self.length} m"
            )

    @property
    def max_contraction(self) -> float:
        """Upper end of the operating range, 0.3 L [m]."""
        return 0.3 * self.length

    @property
    def has_load_spring(self) -> bool:
        """True when a spring loads the string (k_L > 0): the load then depends on X."""
        return self.load_stiffness != 0.0


@dataclass(frozen=True)
class Limits:
    """Bounds every motion must keep (docs/model.md E13–E15), SI units.

    Parameters
    ----------
    max_torque : float — motor torque bound τ_n, |τ| ≤ τ_n [N·m]
    max_speed : float — motor speed bound θ̇_n, |θ̇| ≤ θ̇_n [rad/s]
    min_tension : float — minimum string tension T_min > 0, T ≥ T_min [N]

    Each lies in its :data:`LIMIT_RANGES` (τ_n ≤ 1e3 N·m, θ̇_n ≤ 1e6 rad/s, T_min ≥ 1e-6 N: the
    arithmetic's) and in its :data:`LIMITS_PLAUSIBLE` range (τ_n in [0.1 mN·m, 10 N·m], θ̇_n in
    [1, 1e5] rad/s, T_min ≤ 1e3 N: a real motor's), else InvalidParameterError; ``Limits(max_torque=35)``
    is refused as 35 N·m, naming 35 mN·m (docs/model.md §1.4).
    """

    max_torque: float = 35e-3
    max_speed: float = 1000.0
    min_tension: float = 5.0

    def __post_init__(self) -> None:
        for name, (_, positive) in LIMIT_KEYS.items():
            value = getattr(self, name)
            check_field("Limits", name, value, positive)
            lo, hi, unit, why = LIMIT_RANGES[name]
            if not lo <= value <= hi:
                raise InvalidParameterError(
                    f"Limits.{name} = {value:.4g} {unit} is {'below' if value < lo else 'beyond'} "
                    f"{lo if value < lo else hi:g} {unit}: {why}")
            check_plausible(f"Limits.{name}", value, LIMITS_PLAUSIBLE[name])

    def replaced(self, **changes: float) -> "Limits":
        """These limits with the fields ``changes`` replaced (a limit flag; as for the pair's
        :meth:`~tsa_topp.pair.PairLimits.replaced`, which sets both sides)."""
        return dataclasses.replace(self, **changes)

    def tightened(self, margin: float) -> "Limits":
        """The same limits backed off by the relative ``margin`` (torque, speed down; tension up)."""
        with beyond_plausible():  # a back-off of limits already accepted is no unit slip
            return Limits(
                max_torque=self.max_torque * (1.0 - margin),
                max_speed=self.max_speed * (1.0 - margin),
                min_tension=self.min_tension * (1.0 + margin),
            )


def did_you_mean(word: str, valid) -> str:
    """" (did you mean 'x'?)" for the closest of ``valid`` to a mistyped ``word`` ("" when none is close)."""
    close = difflib.get_close_matches(str(word), list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def in_key_words(message: str, cls: type, keys: dict[str, str], section: str) -> str:
    """A ``cls`` validation message with each field named by the TOML key the user wrote
    (``TSAParams.length = 250 m …`` → ``[tsa] length_m = 250 m …``)."""
    for f, key in keys.items():
        message = re.sub(rf"\b{cls.__name__}\.{f}\b", f"[{section}] {key}", message)
    return message


def table_values(table: Any, keys: dict[str, str], section: str, source: str, optional=(),
                 hint: str = "") -> dict[str, Any]:
    """field -> value of the TOML table ``[section]`` of ``source``, whose keys are ``keys``
    (field -> TOML key), every key required but the fields in ``optional``; a table that is not one,
    an unknown key (with "did you mean") or a missing key is an InvalidParameterError naming the
    file, the table and the key. Every device's parameter file is read through this."""
    if not isinstance(table, dict):
        raise InvalidParameterError(f"{source}: [{section}] must be a table")
    to_field = {k: f for f, k in keys.items()}
    unknown = sorted(set(table) - set(to_field))
    if unknown:
        raise InvalidParameterError(f"{source}: unknown key(s) in [{section}]: "
                                    f"{', '.join(k + did_you_mean(k, to_field) for k in unknown)}; "
                                    f"valid: {', '.join(to_field)}{hint}")
    missing = [k for k, f in to_field.items() if k not in table and f not in optional]
    if missing:
        raise InvalidParameterError(f"{source}: missing key(s) in [{section}]: {', '.join(missing)}")
    return {to_field[k]: v for k, v in table.items()}


def check_tables(data: dict[str, Any], valid: Sequence[str], required: Sequence[str], source: str,
                 why: dict[str, str] | None = None) -> None:
    """A parameter file's tables are among ``valid`` (an unknown one with "did you mean") and hold
    every one of ``required``; else InvalidParameterError naming the file and the table (``why``:
    table -> the words a missing one gets, in parentheses)."""
    extra = sorted(set(data) - set(valid))
    if extra:
        raise InvalidParameterError(f"{source}: unknown table(s) {', '.join(t + did_you_mean(t, valid) for t in extra)}; "
                                    f"valid: {', '.join(valid)}")
    for t in required:
        if t not in data:
            raise InvalidParameterError(f"{source}: missing table [{t}]" + (f" ({why[t]})" if why and t in why else ""))


def build(cls: type, values: dict[str, Any], sections: dict[str, dict[str, str]], source: str = ""):
    """``cls(**values)``, its validation error with each field named by the TOML key that set it
    (``sections``: table -> field -> key; :func:`in_key_words`) and, with ``source``, the file first."""
    try:
        return cls(**values)
    except InvalidParameterError as exc:
        words = str(exc)
        for section, keys in sections.items():
            words = in_key_words(words, cls, keys, section)
        raise InvalidParameterError(f"{source}: {words}" if source else words) from None


def read_table(table: Any, cls: type, keys: dict[str, str], section: str, source: str, optional=(),
               hint: str = ""):
    """The ``cls`` of the TOML table ``[section]`` (:func:`table_values`, then :func:`build`)."""
    return build(cls, table_values(table, keys, section, source, optional, hint), {section: keys}, source)


def write_toml(path: str | Path, tables: dict[str, dict[str, float]]) -> None:
    """Write ``tables`` (section -> TOML key -> value [SI]) in the format the readers here read,
    every value a float written exactly, a blank line between tables."""
    text = "\n\n".join("\n".join([f"[{name}]"] + [f"{key} = {float(v)!r}" for key, v in table.items()])
                        for name, table in tables.items())
    Path(path).write_text(text + "\n")


def toml_keys(keys: dict[str, tuple]) -> dict[str, str]:
    """field -> TOML key of a table of field -> (TOML key, …)."""
    return {f: k for f, (k, *_) in keys.items()}


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The tables of a TOML file; an unreadable file or a syntax error is an InvalidParameterError.

    Parameters
    ----------
    path : str or Path
    what : str — what the file is, for the message ("parameter file", "sequence file")
    """
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise InvalidParameterError(f"{path}: cannot read {what} ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidParameterError(f"{path}: not valid TOML ({exc})") from None


def load_toml(path: str | Path) -> tuple[TSAParams, Limits | None]:
    """Read a parameter file.

    Parameters
    ----------
    path : str or Path — TOML file with a ``[tsa]`` table (all keys required but the two of a load
        spring, :data:`TSA_OPTIONAL_KEYS`, default 0) and an optional
        ``[limits]`` table (all keys required when present).

    Returns
    -------
    params : TSAParams
    limits : Limits or None — None when the file has no ``[limits]`` table.

    Raises
    ------
    InvalidParameterError
        Unreadable file, TOML syntax error, missing or unknown key, non-numeric or out-of-range value.
    """
    source = str(path)
    data = read_toml(path, "parameter file")
    check_tables(data, ("tsa", "limits"), ("tsa",), source)
    keys = toml_keys(TSA_KEYS) | toml_keys(TSA_OPTIONAL_KEYS)
    params = read_table(data["tsa"], TSAParams, keys, "tsa", source, tuple(TSA_OPTIONAL_KEYS))
    limits = None
    if "limits" in data:
        limits = read_table(data["limits"], Limits, toml_keys(LIMIT_KEYS), "limits", source)
    return params, limits


def save_toml(path: str | Path, params: TSAParams, limits: Limits | None = None) -> None:
    """Write ``params`` (and ``limits`` if given) in the format :func:`load_toml` reads."""
    values = asdict(params)
    tsa = {key: values[f] for f, (key, _) in TSA_KEYS.items()}
    tsa |= {key: values[f] for f, (key, default) in TSA_OPTIONAL_KEYS.items() if values[f] != default}
    tables = {"tsa": tsa}
    if limits is not None:
        tables["limits"] = {key: getattr(limits, f) for f, (key, _) in LIMIT_KEYS.items()}
    write_toml(path, tables)
