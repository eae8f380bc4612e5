r"""The single rig's plant arithmetic, written once and compiled (numba): the string, the friction
kick and one control period of integration (the equations are in :mod:`.plant`).

Everything here takes the plant as one float vector (:func:`constants`, layout :data:`PC`) so the
same compiled functions serve :class:`~.plant.Plant` (one state, called from Python), the Kalman
filter's prediction (its frictionless design plant) and the closed-loop kernel of :mod:`.loop`,
which runs many realizations side by side. There is no second copy of this arithmetic.
"""
from __future__ import annotations

import math

import numpy as np

from tsa_topp import model

from .compiled import njit

__all__ = ["PC", "constants", "string", "kick", "step", "compliance"]


class PC:
    """Index of each plant constant in the vector of :func:`constants`."""

    L, R, K_AXIAL, K_RADIAL, K_SCALE, T_REF, ZETA2SQM, B_TH, B_X, TAU_C, F_C, STICK, I, M, MG, SAT, E7 = range(17)
    SIZE = 17


def constants(config) -> np.ndarray:
    """The plant constants of a :class:`~.plant.PlantConfig` as the vector the kernels take."""
    c, p = config, config.params
    v = np.zeros(PC.SIZE)
    v[PC.L], v[PC.R], v[PC.K_AXIAL], v[PC.K_RADIAL] = p.length, p.radius, p.k_axial, p.k_radial
    v[PC.K_SCALE], v[PC.T_REF] = c.stiffness_scale, c.t_ref
    v[PC.ZETA2SQM] = 2.0 * c.damping_ratio * math.sqrt(p.mass)
    v[PC.B_TH] = p.motor_viscous if c.viscous else 0.0
    v[PC.B_X] = p.payload_viscous if c.viscous else 0.0
    v[PC.TAU_C] = c.coulomb_scale * p.motor_coulomb if c.friction else 0.0
    v[PC.F_C] = c.coulomb_scale * p.payload_coulomb if c.friction else 0.0
    v[PC.STICK] = c.stiction_ratio
    v[PC.I], v[PC.M], v[PC.MG] = p.inertia, p.mass, p.mass * p.gravity
    v[PC.SAT] = c.max_torque
    v[PC.E7] = 1.0 if c.reaction == "E7" else 0.0
    return v


# E10 and E9 as the planning model writes them (tsa_topp.model), compiled
_compliance = njit(cache=True, nogil=True)(model.compliance_of)
_compliance_dtheta = njit(cache=True, nogil=True)(model.compliance_dtheta_of)


@njit(cache=True, nogil=True)
def compliance(pc, theta):
    """(C, ∂C/∂θ) of E10/E9 divided by the stiffness scale [m/N], [m/(N·rad)]."""
    L, r, k_axial, k_radial, scale = pc[0], pc[1], pc[2], pc[3], pc[4]
    return (_compliance(L, r, k_radial, k_axial, theta) / scale,
            _compliance_dtheta(L, r, k_radial, k_axial, theta) / scale)


@njit(cache=True, nogil=True)
def string(pc, theta, X, omega, V):
    """(T, T_e, R, ok): tension, elastic tension [N], reaction torque on the motor [N·m]; ok is
    False when θ twists the string beyond 99.5 % of its length (no valid state)."""
    L, r = pc[0], pc[1]
    L2, r2 = L * L, r * r
    w = L2 - r2 * theta * theta
    if not w > 0.01 * L2:
        return 0.0, 0.0, 0.0, False
    sq = math.sqrt(w)
    xk = L - sq                       # E2, X_k(θ)
    jk = theta * r2 / sq              # dX_k/dθ
    C, dC = compliance(pc, theta)
    e = xk + C * pc[5] - X
    if e <= 0.0:
        return 0.0, 0.0, 0.0, True
    te = e / C
    xu_d = jk + dC * pc[5]
    T = te + pc[6] / math.sqrt(C) * (xu_d * omega - V)
    if pc[16] != 0.0:                 # ablation: E7's (J + ½ C′ T) T at the rigid geometry
        if T > 0.0:
            return T, te, (jk + 0.5 * dC * T) * T, True
        return 0.0, te, 0.0, True
    if T <= 0.0:
        return 0.0, te, -0.5 * dC * te * te, True
    return T, te, xu_d * T - 0.5 * dC * te * te, True


@njit(cache=True, nogil=True)
def kick(v, acc, dt, fric_acc, stick_acc):
    """v + dt·acc with Coulomb friction as an implicit set-valued law (exact stop and hold)."""
    vs = v + dt * acc
    limit = dt * (stick_acc if v == 0.0 else fric_acc)
    if abs(vs) <= limit:
        return 0.0
    return vs - math.copysign(dt * fric_acc, vs)


@njit(cache=True, nogil=True)
def step(pc, substeps, s, T, R, u, period):
    """Advance the state ``s`` = [θ, ω, X, V] in place by ``period`` [s] under the held torque u.

    ``T``, ``R`` are the string's tension and reaction at ``s`` (the previous step's last values).
    Returns (T, R, T_min, T_max, slack time [s], applied torque, status): status 0 ok, 1 the string
    twisted beyond its length, 2 a non-finite state.
    """
    sat = pc[15]
    u = max(-sat, min(sat, u))
    h = period / substeps
    hh = 0.5 * h
    I, m, mg, bth, bx = pc[12], pc[13], pc[14], pc[7], pc[8]
    fth, fx = pc[9] / I, pc[10] / m
    sth, sx = fth * pc[11], fx * pc[11]
    th, om, X, V = s[0], s[1], s[2], s[3]
    tmin = tmax = T
    slack = 0.0
    status = 0
    for _ in range(substeps):
        om = kick(om, (u - bth * om - R) / I, hh, fth, sth)
        V = kick(V, (T - mg - bx * V) / m, hh, fx, sx)
        th += h * om
        X += h * V
        T, _, R, ok = string(pc, th, X, om, V)
        if not ok:
            status = 1
            break
        om = kick(om, (u - bth * om - R) / I, hh, fth, sth)
        V = kick(V, (T - mg - bx * V) / m, hh, fx, sx)
        if T < tmin:
            tmin = T
        if T > tmax:
            tmax = T
        if T == 0.0:
            slack += h
    if status == 0 and not (math.isfinite(th) and math.isfinite(om) and math.isfinite(X) and math.isfinite(V)):
        status = 2
    s[0], s[1], s[2], s[3] = th, om, X, V
    return T, R, tmin, tmax, slack, u, status
