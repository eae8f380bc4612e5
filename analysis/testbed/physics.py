r"""The plants' arithmetic, written once and compiled (numba): one motor-and-string side, the load
the sides pull, the friction kick and one control period of integration (equations: :mod:`.plant`).

A plant is ``N`` sides (one for the single TSA, two for the antagonistic pair) pulling one load
coordinate y: side j is a motor and its tension-only series-elastic string (constants :data:`SC`),
whose contraction is X_j = X⁰ + e_j ρ y (e = +1, −1: E20; the single device: X⁰ = 0, ρ = 1, X = y);
the load (constants :data:`LC`) is the payload (y = X, force m g + k_L (X − X_L)) or the pair's joint
(y = q, torque G₀ sin q). The state vector is (θ_1, ω_1, …, θ_N, ω_N, y, ẏ).

The same compiled functions serve :class:`~.plant.Plant` and :class:`~.pair_plant.PairPlant`
(one state, called from Python), the Kalman filters' prediction (their frictionless design plants)
and the closed-loop kernel of :mod:`.loop`, which runs many realizations side by side.
"""
from __future__ import annotations

import math

import numpy as np

from tsa_topp import model
from tsa_topp.pair.model import SIDES   # e_j of E20 for side j = 0, 1 (the single device's side is the first)

from .compiled import njit

__all__ = ["SC", "LC", "SIDES", "side_constants", "load_constants", "string", "kick", "strings", "load_acceleration",
           "derivative", "step", "compliance"]


class SC:
    """Index of each constant of one motor-and-string side in the vector of :func:`side_constants`."""

    L, R, K_AXIAL, K_RADIAL, K_SCALE, T_REF, ZETA2SQM, B_TH, TAU_C, STICK, I, SAT, E7 = range(13)
    SIZE = 13


class LC:
    """Index of each load constant in the vector of :func:`load_constants`: inertia M (mass [kg] or
    joint inertia [kg·m²]), viscous B, Coulomb F_C, stiction ratio, constant load G (m g [N]), load
    spring K_L [N/m] with its free contraction Y_L [m], the joint's gravity torque G_SIN (× sin y
    [N·m]), the pulley ρ and the contraction X⁰ at y = 0."""

    M, B, F_C, STICK, G, K_L, Y_L, G_SIN, RHO, X0 = range(10)
    SIZE = 10


def side_constants(config, mass: float) -> np.ndarray:
    """The side constants of a :class:`~.plant.PlantConfig` (its string, motor and driver); ``mass``
    is the load reflected onto the string [kg] (its structural damper c_s = 2 ζ_s sqrt(m / C))."""
    c, p = config, config.params
    v = np.zeros(SC.SIZE)
    v[SC.L], v[SC.R], v[SC.K_AXIAL], v[SC.K_RADIAL] = p.length, p.radius, p.k_axial, p.k_radial
    v[SC.K_SCALE], v[SC.T_REF] = c.stiffness_scale, c.t_ref
    v[SC.ZETA2SQM] = 2.0 * c.damping_ratio * math.sqrt(mass)
    v[SC.B_TH] = p.motor_viscous if c.viscous else 0.0
    v[SC.TAU_C] = c.coulomb_scale * p.motor_coulomb if c.friction else 0.0
    v[SC.STICK] = c.stiction_ratio
    v[SC.I] = p.inertia
    v[SC.SAT] = c.max_torque
    v[SC.E7] = 1.0 if c.reaction == "E7" else 0.0
    return v


def load_constants(config, inertia: float, viscous: float, coulomb: float, weight: float = 0.0,
                   spring: float = 0.0, spring_free: float = 0.0, gravity_torque: float = 0.0, rho: float = 1.0,
                   x0: float = 0.0) -> np.ndarray:
    """The load constants (:data:`LC`); ``config`` switches viscous and Coulomb friction and scales
    the Coulomb level as on the sides."""
    c = config
    v = np.zeros(LC.SIZE)
    v[LC.M] = inertia
    v[LC.B] = viscous if c.viscous else 0.0
    v[LC.F_C] = c.coulomb_scale * coulomb if c.friction else 0.0
    v[LC.STICK] = c.stiction_ratio
    v[LC.G], v[LC.K_L], v[LC.Y_L], v[LC.G_SIN] = weight, spring, spring_free, gravity_torque
    v[LC.RHO], v[LC.X0] = rho, x0
    return v


# E3, E10 and E9 as the planning model writes them (tsa_topp.model), compiled
_jacobian_theta = njit(cache=True, nogil=True)(model.jacobian_theta_of)
_compliance = njit(cache=True, nogil=True)(model.compliance_of)
_compliance_dtheta = njit(cache=True, nogil=True)(model.compliance_dtheta_of)


@njit(cache=True, nogil=True)
def compliance(scs, j, theta):
    """(C, ∂C/∂θ) of E10/E9 of side j divided by the stiffness scale [m/N], [m/(N·rad)]."""
    L, r, k_axial, k_radial, scale = scs[j, 0], scs[j, 1], scs[j, 2], scs[j, 3], scs[j, 4]
    return (_compliance(L, r, k_radial, k_axial, theta) / scale,
            _compliance_dtheta(L, r, k_radial, k_axial, theta) / scale)


@njit(cache=True, nogil=True)
def string(scs, j, theta, X, omega, V):
    """(T, T_e, R, ok): tension, elastic tension [N], reaction torque on the motor [N·m] of side j
    (row j of the side constants ``scs``) at motor angle θ, string contraction X and their rates; ok is False when θ twists the string
    beyond 99.5 % of its length (no valid state)."""
    L, r = scs[j, 0], scs[j, 1]
    L2 = L * L
    w = L2 - r * r * theta * theta
    if not w > 0.01 * L2:
        return 0.0, 0.0, 0.0, False
    # E2, X_k(θ), in the order of operations the rig's calibration was computed with: the model's
    # x_of_theta_of rounds (θ r)² instead of r² θ² (the last bit of X_k on 3.7 % of angles), which
    # would change every tracked run's last bits and so the stored calibration (docs/testbed.md §1)
    xk = L - math.sqrt(w)
    jk = _jacobian_theta(L, r, theta)  # dX_k/dθ (E3 at X_k(θ))
    C, dC = compliance(scs, j, theta)
    e = xk + C * scs[j, 5] - X
    if e <= 0.0:
        return 0.0, 0.0, 0.0, True
    te = e / C
    xu_d = jk + dC * scs[j, 5]
    T = te + scs[j, 6] / math.sqrt(C) * (xu_d * omega - V)
    if scs[j, 12] != 0.0:                 # ablation: E7's (J + ½ C′ T) T at the rigid geometry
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
def strings(scs, lc, n, s, T, R):
    """Each side's tension and reaction at the state ``s`` into ``T``, ``R`` (shape (N,)); False
    where a string is twisted beyond its length."""
    y, yd = s[2 * n], s[2 * n + 1]
    for j in range(n):
        e = SIDES[j] * lc[8]
        t, _, r, ok = string(scs, j, s[2 * j], lc[9] + e * y, s[2 * j + 1], e * yd)
        if not ok:
            return False
        T[j], R[j] = t, r
    return True


@njit(cache=True, nogil=True)
def load_acceleration(lc, T0, T1, y, yd):
    """ÿ without Coulomb friction under the tensions T0 (side 1) and T1 (side 2; 0 for one side):
    (ρ Σ e_j T_j − G − k_L (y − Y_L) − G_SIN sin y − B ẏ) / M."""
    a = lc[8] * (T0 + SIDES[1] * T1) - lc[4]   # one side: T1 = 0 adds −0.0, exactly T0
    if lc[5] != 0.0:
        a -= lc[5] * (y - lc[6])
    if lc[7] != 0.0:
        a -= lc[7] * math.sin(y)
    return (a - lc[1] * yd) / lc[0]


@njit(cache=True, nogil=True)
def derivative(scs, lc, n, s, u, out):
    """ṡ of the frictionless plant (no saturation) at inputs ``u`` (N,) into ``out`` (2N + 2,), N = 1
    or 2; False where a string is twisted beyond its length. What the Kalman filters predict with."""
    y, yd = s[2 * n], s[2 * n + 1]
    T0 = T1 = 0.0
    for j in range(n):
        e = SIDES[j] * lc[8]
        t, _, r, ok = string(scs, j, s[2 * j], lc[9] + e * y, s[2 * j + 1], e * yd)
        if not ok:
            return False
        out[2 * j] = s[2 * j + 1]
        out[2 * j + 1] = (u[j] - scs[j, 7] * s[2 * j + 1] - r) / scs[j, 10]
        if j == 0:
            T0 = t
        else:
            T1 = t
    out[2 * n] = yd
    out[2 * n + 1] = load_acceleration(lc, T0, T1, y, yd)
    return True


@njit(cache=True, nogil=True)
def step(scs, lc, n, substeps, s, T, R, u, period, stats):
    """Advance the state ``s`` in place by ``period`` [s] under the held torques ``u`` (N,), N = 1 or 2.

    ``T``, ``R`` (N,) are the strings' tensions and reactions at ``s`` (the previous step's last
    values), updated. ``stats`` (N, 4) receives per side T_min, T_max [N], slack time [s] and the
    applied torque [N·m]. Returns the status: 0 ok, 1 a string twisted beyond its length, 2 a
    non-finite state. Velocity Verlet with the implicit friction in the kicks: motors, then load.
    The sides are held in locals (side 1 is inert for N = 1): the integrator stays in registers.
    """
    h = period / substeps
    hh = 0.5 * h
    two = n == 2
    M, rho, x0 = lc[0], lc[8], lc[9]
    fy = lc[2] / M
    sy = fy * lc[3]
    e1 = SIDES[1] * rho
    I0, b0 = scs[0, 10], scs[0, 7]
    f0 = scs[0, 8] / I0
    s0 = f0 * scs[0, 9]
    u0 = max(-scs[0, 11], min(scs[0, 11], u[0]))
    th0, om0, T0, R0 = s[0], s[1], T[0], R[0]
    I1 = b1 = f1 = s1 = u1 = th1 = om1 = T1 = R1 = 0.0
    if two:
        I1, b1 = scs[1, 10], scs[1, 7]
        f1 = scs[1, 8] / I1
        s1 = f1 * scs[1, 9]
        u1 = max(-scs[1, 11], min(scs[1, 11], u[1]))
        th1, om1, T1, R1 = s[2], s[3], T[1], R[1]
    y, yd = s[2 * n], s[2 * n + 1]
    lo0 = hi0 = T0
    lo1 = hi1 = T1
    slack0 = slack1 = 0.0
    status = 0
    for _ in range(substeps):
        om0 = kick(om0, (u0 - b0 * om0 - R0) / I0, hh, f0, s0)
        if two:
            om1 = kick(om1, (u1 - b1 * om1 - R1) / I1, hh, f1, s1)
        yd = kick(yd, load_acceleration(lc, T0, T1, y, yd), hh, fy, sy)
        th0 += h * om0
        if two:
            th1 += h * om1
        y += h * yd
        T0, _, R0, ok = string(scs, 0, th0, x0 + rho * y, om0, rho * yd)
        if two and ok:
            T1, _, R1, ok = string(scs, 1, th1, x0 + e1 * y, om1, e1 * yd)
        if not ok:
            status = 1
            break
        om0 = kick(om0, (u0 - b0 * om0 - R0) / I0, hh, f0, s0)
        if two:
            om1 = kick(om1, (u1 - b1 * om1 - R1) / I1, hh, f1, s1)
        yd = kick(yd, load_acceleration(lc, T0, T1, y, yd), hh, fy, sy)
        lo0, hi0 = min(lo0, T0), max(hi0, T0)
        lo1, hi1 = min(lo1, T1), max(hi1, T1)
        if T0 == 0.0:
            slack0 += h
        if T1 == 0.0:
            slack1 += h
    s[0], s[1], s[2 * n], s[2 * n + 1] = th0, om0, y, yd
    T[0], R[0], stats[0, 0], stats[0, 1], stats[0, 2], stats[0, 3] = T0, R0, lo0, hi0, slack0, u0
    if two:
        s[2], s[3] = th1, om1
        T[1], R[1], stats[1, 0], stats[1, 1], stats[1, 2], stats[1, 3] = T1, R1, lo1, hi1, slack1, u1
    if status == 0:
        for i in range(2 * n + 2):
            if not math.isfinite(s[i]):
                status = 2
    return status
