r"""A single TSA pulling a rotary joint against a return spring (docs/model.md "Adding a device").

The string winds on a pulley of radius ρ on the joint, so its contraction is X = X⁰ + ρ q, and
the joint obeys

    I_q q̈ + b_q q̇ + τ_cq sgn q̇ + k_s (q − q₀) = ρ T.

Divided by ρ, with q = (X − X⁰)/ρ, this is the payload equation E8 of a single TSA,

    T = m_eff Ẍ + b_eff Ẋ + k_L (X − X_L) + F_c,eff sgn Ẋ,

with m_eff = I_q/ρ², b_eff = b_q/ρ², F_c,eff = τ_cq/ρ, no weight (g = 0) and the spring as the
core's load spring, k_L = k_s/ρ², X_L = X⁰ + ρ q₀. :meth:`SpringReturnParams.tsa` is that mapping;
:class:`SpringReturnTransition` checks a move in the joint's words (degrees at its messages, SI
inside) and holds the core :class:`~tsa_topp.Transition` in X, which every single-TSA planner and
:func:`~tsa_topp.verify` take unchanged.

At rest the string must stay taut: ρ T_min ≤ k_s (q − q₀) + τ_cq sgn(q_f − q_i) at both ends (the
friction sign of the move, as the core's E15 at rest). Since the load is linear in q, its least
value over a move is at an end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .. import model
from ..checks import require_instance, require_number
from ..errors import InfeasibleTransitionError, InvalidParameterError
from .. import plausibility as pl
from ..params import (JOINT_KEYS, JOINT_PLAUSIBLE, LIMIT_KEYS, PLAUSIBLE as STRING_PLAUSIBLE, STRING_FIELDS,
                      STRING_KEYS, Limits, TSAParams, build, check_tables, read_table, read_toml, table_values,
                      toml_keys, write_toml)
from ..plausibility import beyond_plausible, check_plausible
from ..transition import MIN_CONTRACTION, MIN_STROKE, Move, Transition

__all__ = ["SpringReturnParams", "SpringReturnTransition", "REFERENCE_MOVE_DEG", "reference_transitions",
           "SPRING_PLAUSIBLE", "SPRING_STRING_KEYS", "SPRING_JOINT_KEYS", "load_spring_return_toml",
           "save_spring_return_toml"]

_STRING = TSAParams()  # the reference string and motor of docs/model.md §1.3

#: field -> the plausible range of each SpringReturnParams field (docs/model.md §1.4): the string's
#: and motor's as in TSAParams, the joint's as the pair's.
SPRING_PLAUSIBLE = {**{f: STRING_PLAUSIBLE[f] for f in STRING_FIELDS}, **JOINT_PLAUSIBLE, "spring_rate": pl.SPRING_RATE,
                    "spring_free_angle": pl.SPRING_ANGLE, "contraction_at_zero": pl.CONTRACTION}

#: field -> TOML key of the string and motor (``[tsa]``, the single device's keys) and of the joint
#: (``[joint]``); a spring-return file is these two tables and an optional ``[limits]``.
SPRING_STRING_KEYS = STRING_KEYS
SPRING_JOINT_KEYS = {**toml_keys(JOINT_KEYS), "spring_rate": "spring_rate_Nm_per_rad",
                     "spring_free_angle": "spring_free_angle_rad", "contraction_at_zero": "contraction_at_zero_m"}

#: The documented reference move of the reference device [deg]: 0° → 90° (and back).
REFERENCE_MOVE_DEG = (0.0, 90.0)


@dataclass(frozen=True)
class SpringReturnParams:
    """A TSA on a spring-return rotary joint, SI units (defaults: the reference device).

    Parameters
    ----------
    length, radius, inertia, motor_coulomb, motor_viscous, k_radial, k_axial : float
        The string and motor, as in :class:`~tsa_topp.TSAParams` (L [m], r [m], I [kg·m²],
        τ_c [N·m], b_θ [N·m·s/rad], K_r* [N], K_L* [N]); defaults: the reference string.
    pulley_radius : float — ρ [m], > 0 (12.5 mm)
    joint_inertia : float — I_q [kg·m²], > 0 (3e-4: m_eff = I_q/ρ² = 1.92 kg)
    joint_viscous : float — b_q [N·m·s/rad], ≥ 0 (1e-3)
    joint_coulomb : float — τ_cq [N·m], ≥ 0 (0.02)
    spring_rate : float — k_s [N·m/rad], > 0 (0.1)
    spring_free_angle : float — q₀, the angle where the spring torque is zero [rad] (−1: a
        preload k_s (0 − q₀) = 0.1 N·m at q = 0)
    contraction_at_zero : float — X⁰, the string's contraction at q = 0 [m] (10 mm)

    Each field lies in its :data:`SPRING_PLAUSIBLE` range (a spring's free angle beyond two turns
    is a :class:`~tsa_topp.errors.PlausibilityWarning`), else InvalidParameterError naming the unit
    it would be plausible in (docs/model.md §1.4).

    The reference device rests at 8 N (q = 0) to 20.6 N (q = 90°) without friction; its holding
    torque at 90° (with the friction of the move) is 18.6 mN·m, within the reference 35 mN·m.
    """

    length: float = _STRING.length
    radius: float = _STRING.radius
    inertia: float = _STRING.inertia
    motor_coulomb: float = _STRING.motor_coulomb
    motor_viscous: float = _STRING.motor_viscous
    k_radial: float = _STRING.k_radial
    k_axial: float = _STRING.k_axial
    pulley_radius: float = 12.5e-3
    joint_inertia: float = 3e-4
    joint_viscous: float = 1e-3
    joint_coulomb: float = 0.02
    spring_rate: float = 0.1
    spring_free_angle: float = -1.0
    contraction_at_zero: float = 10e-3

    def __post_init__(self) -> None:
        for name, strict, unit in (("pulley_radius", True, "m"), ("joint_inertia", True, "kg·m²"),
                                   ("joint_viscous", False, "N·m·s/rad"), ("joint_coulomb", False, "N·m"),
                                   ("spring_rate", True, "N·m/rad")):
            require_number(f"SpringReturnParams.{name}", getattr(self, name), 0.0, strict=strict, unit=unit)
        for name, unit in (("spring_free_angle", "rad"), ("contraction_at_zero", "m")):
            require_number(f"SpringReturnParams.{name}", getattr(self, name), -math.inf, unit=unit)
        for name, spec in SPRING_PLAUSIBLE.items():
            check_plausible(f"SpringReturnParams.{name}", getattr(self, name), spec)
        try:
            self.tsa()
        except InvalidParameterError as exc:  # the string's own checks, in this class's name
            raise InvalidParameterError(str(exc).replace("TSAParams.", "SpringReturnParams.")) from None

    def tsa(self) -> TSAParams:
        """The equivalent single TSA: m_eff = I_q/ρ², b_eff = b_q/ρ², F_c,eff = τ_cq/ρ, g = 0,
        k_L = k_s/ρ², X_L = X⁰ + ρ q₀ (module docstring)."""
        rho = self.pulley_radius
        with beyond_plausible():  # the joint's fields are held to their ranges above; these derive from them
            return TSAParams(length=self.length, radius=self.radius, mass=self.joint_inertia / rho**2,
                             inertia=self.inertia, motor_coulomb=self.motor_coulomb,
                             motor_viscous=self.motor_viscous, payload_coulomb=self.joint_coulomb / rho,
                             payload_viscous=self.joint_viscous / rho**2, k_radial=self.k_radial, k_axial=self.k_axial,
                             gravity=0.0, load_stiffness=self.spring_rate / rho**2,
                             load_free_contraction=self.contraction_at_zero + rho * self.spring_free_angle)

    def contraction(self, q: float) -> float:
        """X = X⁰ + ρ q [m] of the joint angle q [rad]."""
        return self.contraction_at_zero + self.pulley_radius * q

    def angle(self, X: float) -> float:
        """q = (X − X⁰)/ρ [rad] of the contraction X [m]."""
        return (X - self.contraction_at_zero) / self.pulley_radius

    @property
    def angle_range(self) -> tuple[float, float]:
        """The joint angles [rad] whose X lies in the TSA's operating range [MIN_CONTRACTION, 0.3 L]."""
        return self.angle(MIN_CONTRACTION), self.angle(0.3 * self.length)

    def spring_torque(self, q: float) -> float:
        """k_s (q − q₀) [N·m]."""
        return self.spring_rate * (q - self.spring_free_angle)


def _deg(q: float) -> str:
    return f"{math.degrees(q):.4g}°"


@dataclass(frozen=True)
class SpringReturnTransition(Move):
    """Move the joint from rest at ``start`` to rest at ``goal`` [rad].

    Parameters
    ----------
    start, goal : float — joint angles q_i, q_f [rad], in :attr:`SpringReturnParams.angle_range`
    params : SpringReturnParams
    limits : Limits — of the motor and string (τ_n, θ̇_n, T_min)

    Attributes
    ----------
    transition : Transition — the same move of the equivalent single TSA, in X [m]: plan it with
        any single-TSA planner and judge it with :func:`~tsa_topp.verify`.

    Raises
    ------
    InvalidParameterError
        A non-finite angle, an angle outside the range, start == goal, a stroke ρ |q_f − q_i| of
        at most MIN_STROKE.
    InfeasibleTransitionError
        The spring cannot keep the string taut at an end (ρ T_min ≤ k_s (q − q₀) + τ_cq sgn fails)
        or the motor cannot hold an end within max_torque.
    """

    start: float
    goal: float
    params: SpringReturnParams = field(default_factory=SpringReturnParams)
    limits: Limits = field(default_factory=Limits)
    transition: Transition = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.check_move(SpringReturnParams, Limits, "rad", _deg, self._check_range)
        sp, lim = self.params, self.limits
        if not sp.pulley_radius * abs(self.goal - self.start) > MIN_STROKE:
            raise InvalidParameterError(
                f"SpringReturnTransition stroke |goal - start| = {math.degrees(abs(self.goal - self.start)):.3g}° must "
                f"exceed {math.degrees(MIN_STROKE / sp.pulley_radius):.3g}° (MIN_STROKE = {MIN_STROKE * 1e3:g} mm of "
                f"string, the verifier's end tolerance)")
        d = self.direction
        for name in ("start", "goal"):
            q = getattr(self, name)
            held = sp.spring_torque(q) + sp.joint_coulomb * d  # ρ T at rest, friction of the move
            if not held >= sp.pulley_radius * lim.min_tension:
                raise InfeasibleTransitionError(
                    f"the spring at q = {_deg(q)} (the {name}) holds only {held / sp.pulley_radius:.4g} N, below "
                    f"T_min = {lim.min_tension:.4g} N: ρ T_min ≤ k_s (q − q₀) + τ_cq sgn fails "
                    f"({sp.pulley_radius * lim.min_tension:.4g} N·m > {held:.4g} N·m): the string would go slack at rest")
        p = sp.tsa()
        try:
            tr = Transition(sp.contraction(self.start), sp.contraction(self.goal), p, lim)
        except (InvalidParameterError, InfeasibleTransitionError) as exc:
            raise type(exc)(f"spring-return move {_deg(self.start)} → {_deg(self.goal)}: {exc}") from None
        object.__setattr__(self, "transition", tr)

    def _check_range(self, name: str, q: float) -> None:
        lo, hi = self.params.angle_range
        if not lo <= q <= hi:
            raise InvalidParameterError(
                f"SpringReturnTransition.{name} = {_deg(q)} is outside the joint's range [{_deg(lo)}, {_deg(hi)}] "
                f"(the string's operating range X = X⁰ + ρ q in [{MIN_CONTRACTION * 1e3:g} mm, 0.3 L])")

    @property
    def rest_tensions(self) -> tuple[float, float]:
        """String tension at rest at the start and the goal, with the friction of the move [N]."""
        tr = self.transition
        return (float(model.tension(tr.params, tr.start, 0.0, 0.0, tr.direction)),
                float(model.tension(tr.params, tr.goal, 0.0, 0.0, tr.direction)))


def reference_transitions(limits: Limits | None = None) -> tuple[SpringReturnTransition, SpringReturnTransition]:
    """The documented reference move of the reference device and its return, 0° → 90° → 0°."""
    a, b = (math.radians(v) for v in REFERENCE_MOVE_DEG)
    lim = Limits() if limits is None else limits
    return SpringReturnTransition(a, b, limits=lim), SpringReturnTransition(b, a, limits=lim)


def load_spring_return_toml(path) -> tuple[SpringReturnParams, Limits | None]:
    """Read a spring-return parameter file: ``[tsa]`` (the string and motor, the single device's
    keys), ``[joint]`` (:data:`SPRING_JOINT_KEYS`), both with every key, and an optional
    ``[limits]``; every error names the file, the table and the key."""
    source = str(path)
    data = read_toml(path, "spring-return parameter file")
    check_tables(data, ("tsa", "joint", "limits"), ("tsa", "joint"), source)
    values = {**table_values(data["tsa"], SPRING_STRING_KEYS, "tsa", source),
              **table_values(data["joint"], SPRING_JOINT_KEYS, "joint", source)}
    params = build(SpringReturnParams, values, {"tsa": SPRING_STRING_KEYS, "joint": SPRING_JOINT_KEYS}, source)
    limits = None
    if "limits" in data:
        limits = read_table(data["limits"], Limits, toml_keys(LIMIT_KEYS), "limits", source)
    return params, limits


def save_spring_return_toml(path, params: SpringReturnParams, limits: Limits | None = None) -> None:
    """Write ``params`` (and ``limits``) in the format :func:`load_spring_return_toml` reads."""
    require_instance("params", params, SpringReturnParams)
    tables = {t: {k: getattr(params, f) for f, k in keys.items()}
              for t, keys in (("tsa", SPRING_STRING_KEYS), ("joint", SPRING_JOINT_KEYS))}
    if limits is not None:
        tables["limits"] = {k: getattr(limits, f) for f, (k, _) in LIMIT_KEYS.items()}
    write_toml(path, tables)
