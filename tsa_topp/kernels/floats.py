"""The model on floats, compiled: its float-level functions of :mod:`tsa_topp.model` as they are
written there (registered with numba, so that every compiled caller — these kernels and the simulated
testbed's plant — runs the model's own arithmetic), on the constants of
:func:`tsa_topp.compiled.model_constants`; :data:`jit`, the one set of compiler options, and numpy's
NaN rules of maximum and minimum on scalars.
"""
from __future__ import annotations

import math

import numba
from numba.extending import overload, register_jitable

from .. import model

__all__ = ["jit", "maximum", "minimum", "constants", "path", "rates", "tension", "torque", "motor_from", "motor"]

#: numpy's semantics: x/0 is ±inf or NaN (not ZeroDivisionError); no fastmath: IEEE operations in
#: the order written, no fused multiply-add
jit = numba.njit(cache=True, nogil=True, error_model="numpy")


# The model's float-level functions, callable from compiled code as they are written in
# tsa_topp/model.py (one registration for every compiled caller: these kernels and the simulated
# testbed's plant): model.sqrt dispatches between numpy and CasADi in Python, here it is math.sqrt.
@overload(model.sqrt)
def _sqrt_on_floats(x):  # noqa: ANN001 - numba compares this signature with the model's: no annotations
    return lambda x: math.sqrt(x)


for _f in (model.helix_on, model.jacobian_on, model.jacobian_dx_on, model.compliance_dtheta_on):
    register_jitable(_f)


@jit
def maximum(a, b):
    """np.maximum(a, b): NaN if either is NaN, ``b`` on a tie (numpy's order: −0 and +0 as numpy)."""
    if a != a or b != b:
        return a + b
    return a if a > b else b


@jit
def minimum(a, b):
    """np.minimum(a, b), as :func:`maximum`."""
    if a != a or b != b:
        return a + b
    return a if a < b else b


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def constants(K):
    """The model constants (:func:`tsa_topp.compiled.model_constants`) as a tuple: values, not an
    array the compiler must reload after every store."""
    return (K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8], K[9], K[10], K[11], K[12], K[13], K[14], K[15],
            K[16], K[17], K[18])


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def path(x, k):
    """(θ, J, dJ/dX, ∂C/∂θ, F_L) of :func:`tsa_topp.model.path_terms` at one contraction, on
    :func:`constants`: the model's own float-level functions (E1, E3, E5, E9) in its order."""
    L, r, L2x, rL2, cL2, cr2, c2L2, cL3, kr, ka, kL, load0, XL = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], \
        k[8], k[9], k[10], k[11], k[12]
    twist, axial = model.helix_on(L, L2x, x)
    theta = twist / r
    J = model.jacobian_on(r, twist, axial)
    dJ = model.jacobian_dx_on(rL2, twist, axial)
    dC = model.compliance_dtheta_on(cL2, cr2, c2L2, cL3, r, kr, ka, theta)
    load = load0 + kL * (x - XL) if kL != 0.0 else load0
    return theta, J, dJ, dC, load


#: the rest of the model, compiled from tsa_topp/model.py itself (its float-level E6–E8)
rates, tension, torque = jit(model.motor_rates_of), jit(model.tension_of), jit(model.torque_of)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def motor_from(J, dJ, dC, load, xd, xdd, k):
    """(θ̇, θ̈, T, τ) of :func:`tsa_topp.model.motor_state_from` on a contraction's path terms; the
    Coulomb terms come times the friction sign in :func:`constants` (so the sign here is 1.0)."""
    mass, bX, Fcd, inertia, bth, tcd = k[13], k[14], k[15], k[16], k[17], k[18]
    theta_dot, theta_ddot = rates(J, dJ, xd, xdd)
    T = tension(mass, bX, Fcd, load, xd, xdd, 1.0)
    return theta_dot, theta_ddot, T, torque(inertia, bth, tcd, theta_dot, theta_ddot, J, dC, T, 1.0)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def motor(x, xd, xdd, k):
    """(θ, θ̇, θ̈, T, τ) of :func:`tsa_topp.model.motor_state` at one state, on :func:`constants`:
    model.path_terms and model.motor_state_from in their order of operations."""
    theta, J, dJ, dC, load = path(x, k)
    theta_dot, theta_ddot, T, tau = motor_from(J, dJ, dC, load, xd, xdd, k)
    return theta, theta_dot, theta_ddot, T, tau
