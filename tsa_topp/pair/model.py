"""The pair's planning model (docs/model.md E20–E22), written once on top of :mod:`tsa_topp.model`.

Each string is a TSA of §1: its motor angle, speed and acceleration follow its contraction rigidly
(E2, E6) and its motor obeys E7 with the string's own tension (E21) — both computed by
:func:`tsa_topp.model.motor_kinematics` and :func:`tsa_topp.model.torque_from_motor`, never a
second copy of E2–E10. What the pair adds is the geometry E20 and the joint equation E22.

Every function is plain arithmetic on its arguments, so it evaluates on floats, numpy arrays and
CasADi symbols alike (the verifier, the phase plane, the baseline and the OCP call these same
functions).

Notation: q joint angle [rad], T₂ the free tension (string 2) [N], T₁ = T₂ + ΔT with ΔT the
tension difference E22 fixes. ``direction`` d = sgn(q_f − q_i): friction signs sgn(q̇) = d,
sgn(θ̇₁) = d, sgn(θ̇₂) = −d during a move (§6.1).
"""
from __future__ import annotations

from typing import Any

from .. import model
from ..params import TSAParams
from .params import PairParams

__all__ = ["SIDES", "string_motion", "tension_difference", "string_torque", "motor_torques"]

Scalar = Any  # float, ndarray or casadi SX/MX

#: e_i of E20: X_i = X⁰ + e_i ρ q (string 1 contracts as q grows, string 2 releases)
SIDES = (1.0, -1.0)


def string_motion(pp: PairParams, i: int, q: Scalar, qd: Scalar, qdd: Scalar) -> tuple[Scalar, Scalar, Scalar]:
    """X_i, Ẋ_i, Ẍ_i of string ``i`` (1 or 2) for a joint motion (E20: X₁ = X⁰ + ρ q, X₂ = X⁰ − ρ q)
    [m, m/s, m/s²]."""
    e = SIDES[i - 1]
    return pp.rest_contraction + e * pp.pulley_radius * q, e * pp.pulley_radius * qd, e * pp.pulley_radius * qdd


def tension_difference(pp: PairParams, q: Scalar, qd: Scalar, qdd: Scalar, direction: float) -> Scalar:
    """T₁ − T₂ = (I_q q̈ + b_q q̇ + G₀ sin q + τ_cq sgn(q̇)) / ρ (E22) [N]."""
    return (pp.joint_inertia * qdd + pp.joint_viscous * qd + pp.gravity_torque * model.backend(q).sin(q)
            + pp.joint_coulomb * direction) / pp.pulley_radius


def string_torque(p: TSAParams, X: Scalar, Xd: Scalar, Xdd: Scalar, T: Scalar, sign: float) -> Scalar:
    """Motor torque E21 of one string at contraction state (X, Ẋ, Ẍ) and tension T [N·m].

    τ = I θ̈ + b_θ θ̇ + (J + ½ ∂C/∂θ T) T + τ_c sgn(θ̇), θ, θ̇, θ̈ from E2, E6; ``sign`` = sgn(θ̇).
    """
    return model.torque_from_motor(p, *model.motor_kinematics(p, X, Xd, Xdd), T, sign)


def motor_torques(pp: PairParams, q: Scalar, qd: Scalar, qdd: Scalar, T2: Scalar,
                  direction: float) -> tuple[Scalar, Scalar, Scalar]:
    """τ₁, τ₂ [N·m] and T₁ [N] of a joint motion with the free tension T₂ (E20–E22)."""
    T1 = T2 + tension_difference(pp, q, qd, qdd, direction)
    out = []
    for i, (p, T) in enumerate(zip(pp.strings, (T1, T2)), 1):
        out.append(string_torque(p, *string_motion(pp, i, q, qd, qdd), T, SIDES[i - 1] * direction))
    return out[0], out[1], T1
