"""The TSA planning model (docs/model.md E1–E10), written once.

Every function is plain arithmetic on its arguments, so it evaluates on floats, numpy arrays
(elementwise, any shape) and CasADi symbols (``SX``/``MX``) alike: the verifier, the phase-plane
planner, the baselines and the OCP transcription all call these same functions.

Notation: X contraction [m], θ motor angle [rad], J = dX/dθ [m/rad], T string tension [N],
τ motor torque [N·m]. ``direction`` is the friction sign sgn(X_f − X_i) of a point-to-point move
(+1 contracting, −1 releasing): docs/model.md §1.2 evaluates the Coulomb terms with the sign of the move,
which also keeps the model smooth for the OCP.

J → 0 as X → 0, so functions that need 1/J (θ̇, θ̈, τ) are only valid for X > 0; the planners keep
X ≥ :data:`tsa_topp.transition.MIN_CONTRACTION`.
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .params import TSAParams

__all__ = [
    "backend",
    "theta_of_x",
    "x_of_theta",
    "x_of_theta_of",
    "jacobian",
    "jacobian_of",
    "jacobian_theta",
    "jacobian_theta_of",
    "jacobian_dx",
    "compliance",
    "compliance_dtheta",
    "compliance_of",
    "compliance_dtheta_of",
    "compliance_dtheta_on",
    "helix_on",
    "helix_on_floats",
    "jacobian_on",
    "jacobian_dx_on",
    "sqrt",
    "motor_kinematics",
    "load_force",
    "tension",
    "torque_from_motor",
    "motor_torque",
    "motor_power",
    "MotorState",
    "motor_state",
    "PathTerms",
    "path_terms",
    "motor_state_from",
    "motor_rates_of",
    "tension_of",
    "torque_of",
]

Scalar = Any  # float, ndarray or casadi SX/MX


def backend(x: Scalar):
    """The module whose elementwise functions (sqrt, sin, …) apply to ``x``: casadi for its
    symbols, numpy otherwise — what lets every device write its model once for both."""
    if type(x).__module__.startswith("casadi"):
        import casadi

        return casadi
    return np


def sqrt(x: Scalar) -> Scalar:
    """√x of any scalar the model takes (:func:`backend`'s sqrt).

    The ``*_of`` functions call it by this name, so a compiler can be told what it is on floats
    (the simulated testbed maps it to ``math.sqrt`` for numba)."""
    return backend(x).sqrt(x)


def _helix(p: TSAParams, X: Scalar) -> tuple[Scalar, Scalar]:
    """The legs of the unrolled helix (E1): θ r = sqrt(X (2L − X)) and L − X [m].

    θ, J and dJ/dX are all written in them; functions that need several of those compute the legs
    once (:func:`motor_state`) instead of once per quantity.
    """
    return helix_on(p.length, 2.0 * p.length, X)


def helix_on(L: Scalar, two_L: Scalar, X: Scalar) -> tuple[Scalar, Scalar]:
    """E1's legs on the string's numbers, L and 2L [m] given (each computed once by the caller, as
    the compiled kernels take them): sqrt(X (2L − X)) and L − X [m]."""
    return sqrt(X * (two_L - X)), L - X


def helix_on_floats(L: float, two_L: float, X: float) -> tuple[float, float]:
    """:func:`helix_on` on Python floats, 0 ≤ X ≤ 2L, as Python floats: math.sqrt is the same
    correctly rounded square root as numpy's, whose numpy scalar would make every later operation
    of a scalar caller (the online planner's queries) a numpy one, several times the cost."""
    return math.sqrt(X * (two_L - X)), L - X


def theta_of_x(p: TSAParams, X: Scalar) -> Scalar:
    """Motor angle for a contraction, θ = sqrt(X (2L − X)) / r (E2) [rad]."""
    return _helix(p, X)[0] / p.radius


def x_of_theta_of(L: Scalar, r: Scalar, theta: Scalar) -> Scalar:
    """E2 inverted on the string's numbers (L, r [m]): X = L − sqrt(L² − θ² r²) [m]. Plain
    arithmetic and :func:`sqrt`, so the simulated testbed's compiled plant runs this same expression."""
    return L - sqrt(L**2 - (theta * r) ** 2)


def jacobian_theta_of(L: Scalar, r: Scalar, theta: Scalar) -> Scalar:
    """E3 in the motor angle on the string's numbers: J = dX/dθ = θ r² / sqrt(L² − r² θ²) [m/rad]
    (the rigid kinematics' J_k(θ) the testbed's string is built on, in its order of operations)."""
    r2 = r * r   # products, not powers: a compiler then shares them with X_k(θ)'s
    return theta * r2 / sqrt(L * L - r2 * theta * theta)


def jacobian_of(L: Scalar, r: Scalar, X: Scalar) -> Scalar:
    """E3 on the string's numbers: J = r sqrt(X (2L − X)) / (L − X) [m/rad] (the E17 gains' J(X̂)
    in the testbed's compiled loop)."""
    return r * sqrt(X * (2.0 * L - X)) / (L - X)


def x_of_theta(p: TSAParams, theta: Scalar) -> Scalar:
    """Contraction for a motor angle, X = L − sqrt(L² − θ² r²) (E2) [m]."""
    return x_of_theta_of(p.length, p.radius, theta)


def _jacobian(p: TSAParams, twist: Scalar, axial: Scalar) -> Scalar:
    """E3 from the helix legs θ r and L − X."""
    return jacobian_on(p.radius, twist, axial)


def jacobian_on(r: Scalar, twist: Scalar, axial: Scalar) -> Scalar:
    """E3 from the helix legs θ r and L − X [m] and r [m]: J = r (θ r) / (L − X) [m/rad]."""
    return r * twist / axial


def _jacobian_dx(p: TSAParams, twist: Scalar, axial: Scalar) -> Scalar:
    """E5 from the helix legs θ r and L − X."""
    return jacobian_dx_on(p.radius * p.length**2, twist, axial)


def jacobian_dx_on(rL2: Scalar, twist: Scalar, axial: Scalar) -> Scalar:
    """E5 from the helix legs [m] and r L² [m³] given: dJ/dX = r L² / ((θ r) (L − X)²) [1/rad]."""
    return rL2 / (twist * axial**2)


def jacobian(p: TSAParams, X: Scalar) -> Scalar:
    """String Jacobian J = dX/dθ = r sqrt(X (2L − X)) / (L − X) (E3) [m/rad]."""
    return jacobian_of(p.length, p.radius, X)


def jacobian_theta(p: TSAParams, theta: Scalar) -> Scalar:
    """String Jacobian in the motor angle, J = θ r² / sqrt(L² − θ² r²) (E3 at X(θ)) [m/rad]."""
    return jacobian_theta_of(p.length, p.radius, theta)


def jacobian_dx(p: TSAParams, X: Scalar) -> Scalar:
    """dJ/dX = r L² / (u (L − X)²), u = sqrt(X (2L − X)) (E5) [1/rad]; singular at X = 0."""
    return _jacobian_dx(p, *_helix(p, X))


def compliance_of(L: Scalar, r: Scalar, k_radial: Scalar, k_axial: Scalar, theta: Scalar) -> Scalar:
    """E10 on the string's numbers (L, r [m], K_r*, K_L* [N]) instead of a TSAParams: plain
    arithmetic, so the simulated testbed's compiled plant runs this same expression."""
    return (L**3 / k_axial + r**3 * theta**4 / k_radial) / (L**2 - r**2 * theta**2)


def compliance_dtheta_of(L: Scalar, r: Scalar, k_radial: Scalar, k_axial: Scalar, theta: Scalar) -> Scalar:
    """E9 on the string's numbers, as :func:`compliance_of`."""
    return compliance_dtheta_on(L**2, r**2, 2.0 * L**2, L**3, r, k_radial, k_axial, theta)


def compliance_dtheta_on(L2: Scalar, r2: Scalar, two_L2: Scalar, L3: Scalar, r: Scalar, k_radial: Scalar,
                         k_axial: Scalar, theta: Scalar) -> Scalar:
    """E9 with the string's powers given (L², r², 2L², L³, each computed once by the caller: a
    compiler's L**3 is two multiplications, Python's a call of libm's pow, and they can differ in
    the last bit) [m/(N·rad)]."""
    # θ³ as θ²·θ: numpy's power calls libm's pow per element (a fifth of the verifier's time);
    # numba's θ**3 is this same product, so the compiled testbed's values do not change
    return (
        2.0
        * (r / (L2 - theta**2 * r2)) ** 2
        * ((two_L2 - r2 * theta**2) * r * (theta**2 * theta) / k_radial + L3 * theta / k_axial)
    )


def compliance(p: TSAParams, theta: Scalar) -> Scalar:
    """String compliance C(θ) = (L³/K_L* + r³ θ⁴/K_r*) / (L² − r² θ²) (E10) [m/N]."""
    return compliance_of(p.length, p.radius, p.k_radial, p.k_axial, theta)


def compliance_dtheta(p: TSAParams, theta: Scalar) -> Scalar:
    """∂C/∂θ = 2 (r/(L² − θ² r²))² ((2L² − r² θ²) r θ³/K_r* + L³ θ/K_L*) (E9) [m/(N·rad)]."""
    return compliance_dtheta_of(p.length, p.radius, p.k_radial, p.k_axial, theta)


def motor_rates_of(J: Scalar, dJ_dX: Scalar, Xd: Scalar, Xdd: Scalar) -> tuple[Scalar, Scalar]:
    """E6 on J [m/rad] and dJ/dX [1/rad]: θ̇ = Ẋ/J [rad/s] and θ̈ = Ẍ/J − (dJ/dX) Ẋ²/J² [rad/s²]
    (plain arithmetic: a compiled check runs this same expression)."""
    return Xd / J, Xdd / J - dJ_dX * Xd**2 / J**2


def motor_kinematics(p: TSAParams, X: Scalar, Xd: Scalar, Xdd: Scalar) -> tuple:
    """Motor angle, speed and acceleration for a payload state (E2, E6).

    Parameters
    ----------
    X, Xd, Xdd : contraction [m], its rate [m/s] and acceleration [m/s²]; X > 0.

    Returns
    -------
    theta [rad], theta_dot = Ẋ/J [rad/s], theta_ddot = Ẍ/J − (dJ/dX) Ẋ²/J² [rad/s²]
    """
    twist, axial = _helix(p, X)
    theta_dot, theta_ddot = motor_rates_of(_jacobian(p, twist, axial), _jacobian_dx(p, twist, axial), Xd, Xdd)
    return twist / p.radius, theta_dot, theta_ddot


def load_force(p: TSAParams, X: Scalar) -> Scalar:
    """The load the string holds at rest, F_L(X) = m g + k_L (X − X_L) [N] (weight and load spring).

    With no load spring (k_L = 0, the payload of docs/model.md) it is the constant m g, returned as
    a float whatever X is, so a payload's numbers stay exactly those of E8.
    """
    if p.load_stiffness == 0.0:
        return p.mass * p.gravity
    return p.mass * p.gravity + p.load_stiffness * (X - p.load_free_contraction)


def tension(p: TSAParams, X: Scalar, Xd: Scalar, Xdd: Scalar, direction: float) -> Scalar:
    """String tension T = m Ẍ + b_X Ẋ + F_L(X) + F_c sgn (E8) [N], F_L = :func:`load_force`
    (m g for a payload: X then enters only through the caller)."""
    return tension_of(p.mass, p.payload_viscous, p.payload_coulomb, load_force(p, X), Xd, Xdd, direction)


def tension_of(mass: Scalar, viscous: Scalar, coulomb: Scalar, load: Scalar, Xd: Scalar, Xdd: Scalar,
               direction: float) -> Scalar:
    """E8 on the payload's numbers (m [kg], b_X [N·s/m], F_c [N]) and the load F_L(X) [N] already
    evaluated: T = m Ẍ + b_X Ẋ + F_L + F_c sgn [N] (plain arithmetic, as :func:`motor_rates_of`)."""
    return mass * Xdd + viscous * Xd + load + coulomb * direction


def _torque(p: TSAParams, theta: Scalar, theta_dot: Scalar, theta_ddot: Scalar, J: Scalar, T: Scalar,
            direction: float) -> Scalar:
    """E7: τ = I θ̈ + b_θ θ̇ + (J + ½ ∂C/∂θ · T) T + τ_c sgn [N·m]."""
    return torque_of(p.inertia, p.motor_viscous, p.motor_coulomb, theta_dot, theta_ddot, J,
                     compliance_dtheta(p, theta), T, direction)


def torque_of(inertia: Scalar, viscous: Scalar, coulomb: Scalar, theta_dot: Scalar, theta_ddot: Scalar,
              J: Scalar, dC_dtheta: Scalar, T: Scalar, direction: float) -> Scalar:
    """E7 on the motor's numbers (I [kg·m²], b_θ [N·m·s/rad], τ_c [N·m]) and ∂C/∂θ [m/(N·rad)]
    already evaluated [N·m] (plain arithmetic, as :func:`motor_rates_of`)."""
    return (
        inertia * theta_ddot
        + viscous * theta_dot
        + (J + 0.5 * dC_dtheta * T) * T
        + coulomb * direction
    )


def torque_from_motor(
    p: TSAParams, theta: Scalar, theta_dot: Scalar, theta_ddot: Scalar, T: Scalar, direction: float
) -> Scalar:
    """Motor torque of E7 in motor variables [N·m], with J evaluated at X(θ)."""
    return _torque(p, theta, theta_dot, theta_ddot, jacobian(p, x_of_theta(p, theta)), T, direction)


class MotorState(NamedTuple):
    """Motor-side quantities of a payload state: θ [rad], θ̇ [rad/s], θ̈ [rad/s²], T [N], τ [N·m]."""

    theta: Scalar
    theta_dot: Scalar
    theta_ddot: Scalar
    tension: Scalar
    torque: Scalar


class PathTerms(NamedTuple):
    """What the model needs of the contraction X alone: θ [rad], J [m/rad], dJ/dX [1/rad],
    ∂C/∂θ [m/(N·rad)], F_L(X) [N] (:func:`path_terms`)."""

    theta: Scalar
    J: Scalar
    dJ_dX: Scalar
    dC_dtheta: Scalar
    load: Scalar


def path_terms(p: TSAParams, X: Scalar) -> PathTerms:
    """The X-only part of :func:`motor_state` (its square root and most of its divisions).

    A path run at another speed keeps X(s) and scales only Ẋ and Ẍ, so a planner that judges one
    path at several durations evaluates these once (:class:`tsa_topp.online.SampledCheck`).
    """
    twist, axial = _helix(p, X)
    theta = twist / p.radius
    return PathTerms(theta, _jacobian(p, twist, axial), _jacobian_dx(p, twist, axial),
                     compliance_dtheta(p, theta), load_force(p, X))


def motor_state_from(p: TSAParams, terms: PathTerms, Xd: Scalar, Xdd: Scalar, direction: float) -> MotorState:
    """:func:`motor_state` on its :func:`path_terms`: the same operations in the same order, so the
    values are bit for bit those of ``motor_state(p, X, Xd, Xdd, direction)``."""
    theta_dot, theta_ddot = motor_rates_of(terms.J, terms.dJ_dX, Xd, Xdd)
    T = tension_of(p.mass, p.payload_viscous, p.payload_coulomb, terms.load, Xd, Xdd, direction)
    tau = torque_of(p.inertia, p.motor_viscous, p.motor_coulomb, theta_dot, theta_ddot, terms.J, terms.dC_dtheta,
                    T, direction)
    return MotorState(terms.theta, theta_dot, theta_ddot, T, tau)


def motor_state(p: TSAParams, X: Scalar, Xd: Scalar, Xdd: Scalar, direction: float) -> MotorState:
    """θ, θ̇, θ̈ (E2, E6), T (E8) and τ (E7) of a payload state, sharing J, dJ/dX and θ.

    The same values as :func:`motor_kinematics`, :func:`tension` and :func:`motor_torque`; one
    call instead of three when all are needed (the verifier, trajectory samples).
    """
    return motor_state_from(p, path_terms(p, X), Xd, Xdd, direction)


def motor_torque(p: TSAParams, X: Scalar, Xd: Scalar, Xdd: Scalar, direction: float) -> Scalar:
    """Inverse dynamics τ(X, Ẋ, Ẍ): E7 with θ, θ̇, θ̈ from E2/E6 and T from E8 [N·m].

    Quadratic in Ẍ (through ½ ∂C/∂θ T²) and with terms linear in Ẋ (viscous friction): the
    constraint code relies on τ being a quadratic polynomial in (Ẋ, Ẍ) at fixed X.
    """
    return motor_state(p, X, Xd, Xdd, direction).torque


def motor_power(p: TSAParams, X: Scalar, Xd: Scalar, Xdd: Scalar, direction: float) -> Scalar:
    """Mechanical motor power τ θ̇ [W]."""
    state = motor_state(p, X, Xd, Xdd, direction)
    return state.torque * state.theta_dot
