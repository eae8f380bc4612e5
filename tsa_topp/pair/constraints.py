r"""The pair's constraints and the exact admissible joint acceleration (docs/model.md §6.4).

At a joint angle q, moving at q̇ in direction d, every quantity of E20–E22 is a polynomial in the
joint acceleration a = q̈ and the string tensions, read off the model functions themselves
(:func:`joint_nodes`, as :class:`tsa_topp.constraints.PathGrid` does for one string):

    τ_i = μ_i a + c_i + φ_i(T_i),   φ_i(T) = J_i T + k_i T²       (E21; k_i = ½ ∂C/∂θ ≥ 0)
    T₁ − T₂ = D(a) = γ a + δ                                       (E22; γ = I_q/ρ > 0)

with μ₁ = I ρ/J₁ > 0 and μ₂ = −I ρ/J₂ < 0 (string 2 releases as q grows), c_i the velocity,
friction and centripetal terms, J_i the string Jacobian. The constraints are |τ_i| ≤ τ_n,i,
T_min,i ≤ T_i ≤ T_max,i and the speed bound |q̇| ≤ J_i θ̇_n,i / ρ.

The admissible a at fixed (q, q̇) is the exact projection over the free tension T₂, one interval
[a⁻, a⁺] (derived in docs/model.md §6.4): with ψ_i the increasing inverse of φ_i, each string's
own constraints bound its tension to [ℓ_i(a), υ_i(a)], ℓ_i = max(T_min,i, ψ_i(−τ_n,i − μ_i a − c_i)),
υ_i = min(T_max,i, ψ_i(τ_n,i − μ_i a − c_i)); "ℓ₂ + D ≤ υ₁" gives a⁺, "ℓ₁ − D ≤ υ₂" gives a⁻,
each the minimum (maximum) over the *corners* where one constraint of each string is active
(:func:`_corners`): both tensions at a bound (:func:`_both_tensions`, linear), one tension at a
bound and the other torque at its limit (:func:`_tension_torque`, closed form on the increasing
branch), both torques at their limits — the co-contraction corner (:func:`_torque_torque`, a
convex increasing quartic solved by :data:`NEWTON_STEPS` Newton steps). Nothing is linearized
(checked against brute force in the tests); the same corners give the baseline's policy (the
lower tension held at T_min: ``policy="min-tension"``).

Every function evaluates on numpy arrays of any shape (broadcast), as the single device's
constraints do: the phase plane (:mod:`tsa_topp.phase_plane`) solves every node at once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import model
from .model import SIDES, string_motion, string_torque, tension_difference
from .params import PairLimits, PairParams

__all__ = ["JointNodes", "NodeCoeffs", "joint_nodes", "accel_interval", "binding", "lowest_tension",
           "speed_ceiling", "LimitValues", "NEWTON_STEPS", "POLICIES"]

#: Newton steps on the co-contraction corner's quartic: relative error in a after 1…4 steps 1e-1,
#: 2e-3, 1e-6, 2e-13 on the reference pair (201 angles × 21 speeds), rounding after 5
NEWTON_STEPS = 5
#: co-contraction choices: "optimal" (the planner's, exact projection) or a policy of a baseline
POLICIES = ("optimal", "min-tension")

# reference magnitudes for reading off the coefficients (exact for any choice; conditioning only)
_QD_REF = 10.0    # rad/s
_QDD_REF = 100.0  # rad/s²
_T_REF = 10.0     # N


def _sqrt(x):
    """√x, NaN where x < 0 (no real root), without numpy's warning."""
    with np.errstate(invalid="ignore"):
        return np.sqrt(x)


def _fill(x, value):
    """``x`` with NaN replaced by ``value``."""
    return np.where(np.isnan(x), value, x)


def _stack(xs):
    return np.broadcast_arrays(*xs)


@dataclass(frozen=True)
class LimitValues:
    """The limits of both sides as plain floats (index 0: side 1)."""

    max_torque: tuple[float, float]
    min_tension: tuple[float, float]
    max_tension: tuple[float, float]
    max_speed: tuple[float, float]

    @classmethod
    def of(cls, limits: PairLimits) -> "LimitValues":
        s1, s2 = limits.sides
        return cls((s1.max_torque, s2.max_torque), (s1.min_tension, s2.min_tension),
                   tuple(float(t) for t in limits.max_tensions), (s1.max_speed, s2.max_speed))


class NodeCoeffs(NamedTuple):
    """Coefficients at one joint speed (arrays): τ_i = mu[i] a + c[i] + J[i] T + k[i] T²,
    T₁ − T₂ = gam a + dlt."""

    mu: tuple
    c: tuple
    J: tuple
    k: tuple
    gam: object
    dlt: object


@dataclass(frozen=True)
class JointNodes:
    """Coefficients of E21–E22 at joint angles ``q`` for one direction of motion.

    Attributes (arrays of shape (K,), per string shape (2, K))
    ----------
    q : joint angles [rad]; direction : friction sign d of the move
    mu : ∂τ_i/∂q̈ [N·m·s²/rad]; c0, c1, c2 : τ_i at T = 0, q̈ = 0 is c0 + c1 q̇ + c2 q̇² [N·m]
    J, k : φ_i(T) = J_i T + k_i T² [m/rad, m/(N·rad)]
    gam, d0, d1 : T₁ − T₂ = gam q̈ + d0 + d1 q̇ [N]
    jacobian : string Jacobians J_i(X_i) of the speed bound [m/rad]
    """

    q: np.ndarray
    direction: float
    mu: np.ndarray
    c0: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    J: np.ndarray
    k: np.ndarray
    gam: np.ndarray
    d0: np.ndarray
    d1: np.ndarray
    jacobian: np.ndarray

    def at(self, qd, index=slice(None)) -> NodeCoeffs:
        """Coefficients at joint speed ``qd`` (broadcast against the nodes ``index``)."""
        c = tuple(self.c0[i, index] + (self.c1[i, index] + self.c2[i, index] * qd) * qd for i in (0, 1))
        return NodeCoeffs(tuple(self.mu[:, index]), c, tuple(self.J[:, index]), tuple(self.k[:, index]),
                          self.gam[index], self.d0[index] + self.d1[index] * qd)


def joint_nodes(pp: PairParams, q, direction: float) -> JointNodes:
    """Read the coefficients of :class:`JointNodes` off the model functions at angles ``q``."""
    q = np.atleast_1d(np.asarray(q, dtype=float))
    v, a, T = _QD_REF, _QDD_REF, _T_REF
    per = {name: np.empty((2, q.size)) for name in ("mu", "c0", "c1", "c2", "J", "k", "jac")}
    for i, p in enumerate(pp.strings):
        sign = SIDES[i] * direction

        def tau(qd, qdd, tension):
            return np.asarray(string_torque(p, *string_motion(pp, i + 1, q, qd, qdd), tension, sign), dtype=float)

        t00, tp, tm, ta = tau(0.0, 0.0, 0.0), tau(v, 0.0, 0.0), tau(-v, 0.0, 0.0), tau(0.0, a, 0.0)
        tTp, tTm = tau(0.0, 0.0, T), tau(0.0, 0.0, -T)
        per["c0"][i], per["c1"][i], per["c2"][i] = t00, (tp - tm) / (2 * v), (tp + tm - 2 * t00) / (2 * v * v)
        per["mu"][i] = (ta - t00) / a
        per["J"][i], per["k"][i] = (tTp - tTm) / (2 * T), (tTp + tTm - 2 * t00) / (2 * T * T)
        per["jac"][i] = model.jacobian(p, string_motion(pp, i + 1, q, 0.0, 0.0)[0])

    def diff(qd, qdd):
        return np.asarray(tension_difference(pp, q, qd, qdd, direction), dtype=float) + 0.0 * q

    D0 = diff(0.0, 0.0)
    return JointNodes(q, float(direction), per["mu"], per["c0"], per["c1"], per["c2"], per["J"], per["k"],
                      (diff(0.0, a) - D0) / a, D0, (diff(v, 0.0) - diff(-v, 0.0)) / (2 * v), per["jac"])


def speed_ceiling(nodes: JointNodes, pp: PairParams, limits: PairLimits) -> np.ndarray:
    """|q̇| ≤ min_i J_i θ̇_n,i / ρ at the nodes [rad/s], shape (K,) (E13 per motor, J multiplied)."""
    lv = LimitValues.of(limits)
    return np.min(nodes.jacobian * np.array(lv.max_speed)[:, None], axis=0) / pp.pulley_radius


# --------------------------------------------------------------------------- corners
def _phi(n: NodeCoeffs, i: int, T):
    return (n.J[i] + n.k[i] * T) * T


def _psi(n: NodeCoeffs, i: int, value):
    """Increasing inverse of φ_i: T with J T + k T² = value; NaN where none."""
    return 2.0 * value / (n.J[i] + _sqrt(n.J[i] * n.J[i] + 4.0 * n.k[i] * value))


def _root(alpha, beta, gamma0):
    """Root of α x² + β x + γ₀ = 0 on the increasing branch (α ≥ 0, β > 0); NaN where none."""
    return -2.0 * gamma0 / (beta + _sqrt(beta * beta - 4.0 * alpha * gamma0))


def _both_tensions(n: NodeCoeffs, T1, T2):
    """a with T₁, T₂ given (E22 inverted)."""
    return (T1 - T2 - n.dlt) / n.gam


def _single(n: NodeCoeffs, i: int, tau, T):
    """a where τ_i = ``tau`` at tension T (string i alone; τ_i is affine in a)."""
    return (tau - n.c[i] - _phi(n, i, T)) / n.mu[i]


def _tension_torque(n: NodeCoeffs, f: int, tau, T_other, tmin_f=None):
    """a at the corner τ_f = ``tau`` with the other string's tension fixed at ``T_other``.

    T_f solves k_f T² + (J_f + |μ_f|/γ) T + c_f − τ − |μ_f| (T_other + e_f δ)/γ = 0 (increasing
    root). With ``tmin_f`` (a torque *lower* bound, whose inverse may fall below T_min) a corner
    with T_f < T_min,f is implied by T_f = T_min,f: NaN is returned, as where no root exists.
    """
    e, mu = SIDES[f], np.abs(n.mu[f])
    Tf = _root(n.k[f], n.J[f] + mu / n.gam, n.c[f] - tau - mu * (T_other + e * n.dlt) / n.gam)
    a = e * (Tf - T_other - e * n.dlt) / n.gam
    if tmin_f is None:
        return a
    return np.where(Tf >= tmin_f, a, math.nan)


def _torque_torque(n: NodeCoeffs, p: int, tau_p, tau_o, tmin_p, tmin_o):
    """a at the corner where both torques are at a limit (τ_p = ``tau_p``, τ_o = ``tau_o``).

    Parametrized by T_p: a(T_p) = (τ_p − c_p − φ_p(T_p))/μ_p, T_o = T_p + e_o (γ a + δ) and
    H(T_p) = μ_o a + c_o + φ_o(T_o) − τ_o, convex and increasing for T_p ≥ T_min,p, T_o ≥ T_min,o.
    NaN where H ≥ 0 already at the start of that domain (the corner is implied by the ones with a
    tension at T_min).
    """
    oi = 1 - p
    e_o = SIDES[oi]
    g = e_o * n.gam / n.mu[p]  # < 0: T_o = κ T_p² + λ T_p + ν
    base = g * (tau_p - n.c[p]) + e_o * n.dlt
    kappa, lam = -g * n.k[p], 1.0 - g * n.J[p]
    start = np.maximum(tmin_p, _fill(_root(kappa, lam, base - tmin_o), -math.inf))
    # the k = 0 corner: H is then linear in T_p
    slope = -n.mu[oi] * n.J[p] / n.mu[p] + n.J[oi] * (1.0 - g * n.J[p])
    icpt = n.mu[oi] * (tau_p - n.c[p]) / n.mu[p] + n.c[oi] + n.J[oi] * base - tau_o

    def H(Tp):
        a = (tau_p - n.c[p] - _phi(n, p, Tp)) / n.mu[p]
        To = Tp + e_o * (n.gam * a + n.dlt)
        da = -(n.J[p] + 2.0 * n.k[p] * Tp) / n.mu[p]
        value = n.mu[oi] * a + n.c[oi] + _phi(n, oi, To) - tau_o
        deriv = n.mu[oi] * da + (n.J[oi] + 2.0 * n.k[oi] * To) * (1.0 + e_o * n.gam * da)
        return value, deriv, a

    h0 = H(start)[0]
    Tp = np.maximum(start, -icpt / slope)
    for _ in range(NEWTON_STEPS):
        value, deriv, _ = H(Tp)
        Tp = Tp - value / deriv
    return np.where(h0 < 0.0, H(Tp)[2], math.nan)


# --------------------------------------------------------------------------- intervals
def _corners(n: NodeCoeffs, lv: LimitValues, p: int, policy: str):
    """The corners that bound a on the side where string ``p`` pulls the joint (p = 0: a⁺, string
    1 at its torque limit; p = 1: a⁻, string 2), as (a, what a NaN stands for, name): the same
    corners mirrored, string o = 1 − p pushing. Under ``policy="min-tension"`` the lower tension is
    held at T_min: T₂ = max(T_min,2, T_min,1 − D)."""
    o, P, O = 1 - p, p + 1, 2 - p
    tn, tmin, tmax = lv.max_torque, lv.min_tension, lv.max_tension
    empty, free = (-math.inf, math.inf) if p == 0 else (math.inf, -math.inf)  # NaN: nothing, or no bound
    pull, push = f"torque_{P} <= max_torque_{P}", f"torque_{O} >= -max_torque_{O}"

    def tensions(t_p, t_o):  # (T₁, T₂) from string p's and string o's
        return (t_p, t_o) if p == 0 else (t_o, t_p)

    out = [(_single(n, p, tn[p], tmin[p]), empty, f"{pull} with string {P} at min_tension_{P}"),
           (_tension_torque(n, p, tn[p], tmin[o]), empty, f"{pull} with string {O} at min_tension_{O}")]
    if policy != "optimal":
        # string o's torque limit on the branch the policy is on: both at T_min where a = switch
        switch = _both_tensions(n, tmin[0], tmin[1])
        tau_sw = n.mu[o] * switch + n.c[o] + _phi(n, o, tmin[o])
        own, other = _single(n, o, -tn[o], tmin[o]), _tension_torque(n, o, -tn[o], tmin[p])
        held = np.where(tau_sw >= -tn[o], own, other) if p == 0 else np.where(tau_sw <= -tn[o], other, own)
        out.append((held, free, f"{push} with the lower tension at its minimum"))
        if math.isfinite(tmax[p]):
            out.append((_both_tensions(n, *tensions(tmax[p], tmin[o])), free, f"tension_{P} <= max_tension_{P}"))
        return out
    if math.isfinite(tmax[o]):
        out.append((_single(n, o, -tn[o], tmax[o]), free, f"{push} with string {O} at max_tension_{O}"))
    if math.isfinite(tmax[p]):
        out += [(_both_tensions(n, *tensions(tmax[p], tmin[o])), free,
                 f"tension_{P} <= max_tension_{P} with string {O} at min_tension_{O}"),
                (_tension_torque(n, o, -tn[o], tmax[p], tmin[o]), free, f"{push} with string {P} at max_tension_{P}")]
    out.append((_torque_torque(n, o, -tn[o], tn[p], tmin[o], tmin[p]), free, f"{pull} and {push} (co-contraction)"))
    return out


def _reduce(candidates, upper: bool):
    values = _stack([_fill(v, nan_as) for v, nan_as, _ in candidates])
    return np.minimum.reduce(values) if upper else np.maximum.reduce(values)


def _candidates(n: NodeCoeffs, lv: LimitValues, policy: str):
    return _corners(n, lv, 0, policy), _corners(n, lv, 1, policy)


def accel_interval(n: NodeCoeffs, lv: LimitValues, policy: str = "optimal"):
    """Exact admissible joint acceleration [a⁻, a⁺] [rad/s²] at the coefficients ``n`` (arrays,
    broadcast).

    ``policy`` "optimal": the projection over the free tension (module docstring); "min-tension":
    the lower tension held at T_min (the baseline's co-contraction). Empty where a⁻ > a⁺.
    """
    upper, lower = _candidates(n, lv, policy)
    return _reduce(lower, upper=False), _reduce(upper, upper=True)


def binding(n: NodeCoeffs, lv: LimitValues, upper: bool, policy: str = "optimal") -> str:
    """Which corner sets a⁺ (``upper``) or a⁻ at the first node of ``n``, for error messages."""
    cands = _candidates(n, lv, policy)[0 if upper else 1]
    values = _stack([_fill(v, nan_as) for v, nan_as, _ in cands])
    j = np.argmin(values, axis=0) if upper else np.argmax(values, axis=0)
    return cands[int(np.ravel(j)[0])][2]


def lowest_tension(n: NodeCoeffs, lv: LimitValues, a, policy: str = "optimal", which: bool = False):
    """The free tension T₂ [N] a plan uses at acceleration ``a``: the lowest admissible one (the
    least co-contraction that meets every constraint) or the policy's (T₂ = max(T_min,2, T_min,1 − D)).

    With ``which``, also the index of the lower bound that sets it (0: T₂ = T_min,2, 1: T₁ = T_min,1,
    2: τ₂ = −τ_n,2, 3: τ₁ = −τ_n,1): T₂ is smooth in the state where that index does not change.
    """
    tmin, tn = lv.min_tension, lv.max_torque
    D = n.gam * a + n.dlt
    terms = [tmin[1] + 0.0 * D, tmin[0] - D]
    if policy == "optimal":
        A2, A1 = n.mu[1] * a + n.c[1], n.mu[0] * a + n.c[0]
        terms += [_fill(_psi(n, 1, -tn[1] - A2), -math.inf), _fill(_psi(n, 0, -tn[0] - A1), -math.inf) - D]
    terms = _stack(terms)
    value = np.maximum.reduce(terms)
    return (value, np.argmax(terms, axis=0)) if which else value
