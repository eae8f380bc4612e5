r"""Co-contraction baseline for the pair: the lower tension held at T_min, planned by toppra.

The policy a practitioner writes first: never co-contract more than needed to keep both strings
taut — at every instant the string with the lower tension sits at its T_min,

    T₂ = max(T_min,2, T_min,1 − ΔT),   T₁ = T₂ + ΔT               (ΔT = T₁ − T₂ of E22)

With the tensions fixed by the state, each motor torque is a function of (q̇, q̈) alone, and toppra
can plan the time-optimal motion under it (TOPP-RA), as for the single device
(:mod:`tsa_topp.baselines.toppra_planner`). In the strings' coordinate Y = ρ q (Δ_Y = ρ Δq) the
policy's torques are maxima of (Q)-quadratics of the single device's form (φ_i increasing):

* τ₁ = max(g₁⁰, g₁⁺): g₁⁰ with T₁ = T_min,1, g₁⁺ with T₂ = T_min,2 (T₁ = T_min,2 + ΔT), both
  increasing in Ÿ; τ₁ ≤ τ_n ⇔ both ≤ τ_n (upper rows), τ₁ ≥ −τ_n ⇐ g₁⁰ ≥ −τ_n (lower rows);
* −τ₂ = min(h₂⁰, h₂⁻) likewise (h₂⁰ = −τ₂ with T₂ = T_min,2, h₂⁻ with T₁ = T_min,1, increasing in
  Ÿ); τ₂ ≤ τ_n ⇔ both ≥ −τ_n (lower rows), τ₂ ≥ −τ_n ⇐ h₂⁰ ≤ τ_n (upper rows);
* T_i ≤ T_max,i (when set) are linear rows.

Every side becomes two linear rows in (s̈, ṡ²) through its exact boundary at a reference ṡ²,
**proved** conservative along the row, and re-linearized around the solution until t_f moves
< 0.1 %: the single device's rows (:func:`tsa_topp.baselines.toppra_rows.node_rows`) and toppra
loop (:func:`tsa_topp.baselines.toppra_planner.relinearize`) on this device's :class:`PairRows`. The "⇐" rows are sufficient, not necessary (where the
other branch is active at a lower torque bound they are stricter than the policy): with the rows'
own conservatism, toppra's t_f is ≥ the policy's exact limit
(:func:`tsa_topp.pair.plan_pair_phase_plane` with ``policy="min-tension"``), measured in the tests.
The plan's T₂ is the policy's (split at its kink, quadratic per piece), and
:func:`~tsa_topp.pair.verify_pair` judges it with the back-off of every grid planner.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np

from tsa_topp.checks import require_instance, require_int
from tsa_topp.errors import InfeasibleTransitionError, TSAToppError
from tsa_topp.pair.constraints import LimitValues, joint_nodes
from tsa_topp.pair.params import PairLimits
from tsa_topp.phase_plane import PhasePlaneProfile, roof
from tsa_topp.pair.phase_plane import (PairProfile, PairTimeScaling, pair_profile, profile_to_pair_trajectory,
                                       rotation_grid)
from tsa_topp.pair.trajectory import PairTrajectory
from tsa_topp.pair.transition import PairTransition, angle_text
from tsa_topp.pair.verify import verify_pair

from .toppra_planner import (MAX_ITERATIONS, check_solver, empty_set_error, plan_relinearized, relinearize,
                             relinearized_info)
from .toppra_rows import Side

__all__ = ["plan_toppra_pair", "pair_rows", "PairRows", "POLICY", "DEFAULT_GRIDPOINTS"]

POLICY = "min-tension"
DEFAULT_GRIDPOINTS = 400
_END_SPLITS = 4


@dataclass
class PairRows:
    """The policy's constraints on one grid, as (Q) quadratics in (Ẏ, Ÿ), Y = ρ q: the device data
    the single device's row machinery reads (:func:`~tsa_topp.baselines.toppra_rows.node_rows`).

    Attributes
    ----------
    transition, limits : the move and the limits the rows are built for
    s : ndarray, shape (K,) — gridpoints
    delta : float — Δ_Y = ρ Δq [m]
    sides : tuple of :class:`~tsa_topp.baselines.toppra_rows.Side`
    x_top : ndarray, shape (K,) — range of ṡ² the rows are proved on (also toppra's xbound)
    """

    transition: PairTransition
    limits: PairLimits
    s: np.ndarray
    delta: float
    sides: tuple
    x_top: np.ndarray

    def where(self, k: int) -> str:
        tr = self.transition
        return f"q = {angle_text(tr.start + self.s[k] * tr.delta)} (s = {self.s[k]:.4f})"

    def boundaries(self, w: np.ndarray) -> list[np.ndarray]:
        """Ÿ where each side's quantity equals its bound on its increasing branch, at path speeds
        w (shape (K,) or (K, M)); a side that admits no acceleration somewhere is refused."""
        out = []
        for side in self.sides:
            caa, cav, cvv, ca, cv, c0 = (v[(slice(None),) + (None,) * (np.ndim(w) - 1)] for v in side.coeffs)
            Yd = self.delta * w
            alpha, beta, gamma = caa, cav * Yd + ca, (cvv * Yd + cv) * Yd + c0 - side.bound
            with np.errstate(invalid="ignore", divide="ignore"):
                f = -2.0 * gamma / (beta + np.sqrt(beta * beta - 4.0 * alpha * gamma))
            if not np.all(np.isfinite(f)):
                k = int(np.flatnonzero(~np.isfinite(f).reshape(f.shape[0], -1).all(axis=1))[0])
                raise InfeasibleTransitionError(f"under the min-tension co-contraction {side.name} admits no "
                                                f"acceleration at {self.where(k)}")
            out.append(f)
        return out


def _quadratic(mu, c0, c1, c2, J, k, t0, ta, tv, rho):
    """(Q) coefficients in (Ẏ, Ÿ) of τ = μ a + c0 + c1 q̇ + c2 q̇² + J T + k T² with T = t0 + ta a + tv q̇."""
    return np.array([k * ta * ta / rho**2, 2.0 * k * ta * tv / rho**2, (c2 + k * tv * tv) / rho**2,
                     (mu + J * ta + 2.0 * k * t0 * ta) / rho, (c1 + J * tv + 2.0 * k * t0 * tv) / rho,
                     c0 + J * t0 + k * t0 * t0])


def pair_rows(transition: PairTransition, s: np.ndarray, limits: PairLimits) -> PairRows:
    """The policy's sides at gridpoints ``s`` and the proved ṡ² range (exact policy MVC).

    Raises
    ------
    InfeasibleTransitionError — a gridpoint admits no acceleration at rest under the policy.
    """
    pp, lv = transition.params, LimitValues.of(limits)
    n = joint_nodes(pp, transition.start + s * transition.delta, transition.direction)
    rho = pp.pulley_radius
    (tn1, tn2), (tmin1, tmin2) = lv.max_torque, lv.min_tension
    zero = np.zeros_like(n.gam)

    def string(i, t0, ta, tv, sign):  # sign −1: the negated torque (increasing in Ÿ for string 2)
        return sign * _quadratic(n.mu[i], n.c0[i], n.c1[i], n.c2[i], n.J[i], n.k[i], t0, ta, tv, rho)

    g1_min = string(0, tmin1 + zero, zero, zero, 1.0)                       # T₁ = T_min,1
    g1_pull = string(0, tmin2 + n.d0, n.gam, n.d1, 1.0)                     # T₂ = T_min,2
    h2_min = string(1, tmin2 + zero, zero, zero, -1.0)                      # T₂ = T_min,2
    h2_pull = string(1, tmin1 - n.d0, -n.gam, -n.d1, -1.0)                  # T₁ = T_min,1
    sides = [Side("torque_1 <= max_torque_1 (string 1 at min_tension_1)", g1_min, tn1, 1.0),
             Side("torque_1 <= max_torque_1 (string 2 at min_tension_2)", g1_pull, tn1, 1.0),
             Side("torque_2 >= -max_torque_2", h2_min, tn2, 1.0),
             Side("torque_1 >= -max_torque_1", g1_min, -tn1, -1.0),
             Side("torque_2 <= max_torque_2 (string 2 at min_tension_2)", h2_min, -tn2, -1.0),
             Side("torque_2 <= max_torque_2 (string 1 at min_tension_1)", h2_pull, -tn2, -1.0)]
    t_max = limits.max_tensions
    if np.isfinite(t_max[0]):  # T₁ = T_min,2 + ΔT ≤ T_max,1 (rows in tension units)
        sides.append(Side("tension_1 <= max_tension_1",
                          _quadratic(zero, tmin2 + n.d0, n.d1, zero, zero, zero, zero, zero, zero, rho) +
                          np.array([zero, zero, zero, n.gam / rho, zero, zero]), t_max[0], 1.0))
    if np.isfinite(t_max[1]):  # −T₂ = ΔT − T_min,1 ≥ −T_max,2
        sides.append(Side("tension_2 <= max_tension_2",
                          _quadratic(zero, n.d0 - tmin1, n.d1, zero, zero, zero, zero, zero, zero, rho) +
                          np.array([zero, zero, zero, n.gam / rho, zero, zero]), -t_max[1], -1.0))
    ts = PairTimeScaling(transition, s, limits, POLICY)
    x_top = roof(ts)  # the speed ceiling, lowered to the policy's exact MVC
    lo, hi = ts.accel_bounds(np.sqrt(x_top)[:, None] * np.linspace(0.0, 1.0, 9), np.arange(s.size)[:, None])
    u_max = 1.5 * np.max(np.abs(np.concatenate([lo, hi])))
    x_top = np.minimum(x_top, 2.0 * np.minimum(s, 1.0 - s) * u_max)  # reachable from rest (toppra_rows.node_data)
    x_top[0] = x_top[-1] = 0.0
    return PairRows(transition, limits, s, rho * transition.delta, tuple(sides), x_top)


def _diagnose(data: PairRows, P, sense, K: np.ndarray, what: str) -> TSAToppError:
    """An empty controllable set, checked against the exact policy (whether it agrees or only the
    conservative rows fail)."""
    return empty_set_error(data, K, what, lambda: pair_profile(data.transition, 1000, data.limits, POLICY),
                           "the exact policy", "t_f")


def plan_toppra_pair(transition: PairTransition, gridpoints: int = DEFAULT_GRIDPOINTS, solver: str = "seidel",
                     max_iterations: int = MAX_ITERATIONS) -> PairTrajectory:
    """The min-tension co-contraction baseline: toppra's bang-bang with the lower tension at T_min.

    Parameters
    ----------
    transition : PairTransition
    gridpoints : int — path intervals N (uniform in the motors' total rotation, the end intervals
        split 4 times more), ≥ 10
    solver : str — toppra solver wrapper (:data:`tsa_topp.baselines.toppra_planner.SOLVERS`)
    max_iterations : int — re-linearization rounds allowed per limit set, ≥ 1

    Returns
    -------
    PairTrajectory — ``info`` (:class:`~tsa_topp.PlanInfo`); ``info.details``: ``policy``,
    ``iterations``, ``gridpoints``, ``gridpoints_used`` (2 N after one retry when the rows alone
    emptied the controllable set), ``solver``, ``durations_s``

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError, PlannerError
    """
    t0 = time.perf_counter()
    require_instance("transition", transition, PairTransition)
    N = require_int("gridpoints", gridpoints, 10)
    its = require_int("max_iterations", max_iterations, 1)
    wrapper = check_solver(solver)

    def solve(n: int, x_ref, limits: PairLimits | None):
        data = pair_rows(transition, rotation_grid(transition, n, _END_SPLITS), limits or transition.limits)
        x_ref = None if x_ref is None or x_ref.shape != data.s.shape else x_ref
        return relinearize(data, wrapper, its, x_ref=x_ref, diagnose=_diagnose)   # the single device's toppra loop

    def convert(tp, limits: PairLimits | None) -> PairTrajectory:
        return profile_to_pair_trajectory(transition, PairProfile(
            **{f.name: getattr(tp.profile, f.name) for f in fields(PhasePlaneProfile)},
            limits=limits or transition.limits, policy=POLICY))

    traj, margin, rounds, state = plan_relinearized(transition, N, solve, convert, "toppra (min-tension pair)",
                                                    verify_pair)
    traj.info = relinearized_info("toppra-min-tension", t0, rounds, margin, state, N, solver, policy=POLICY)
    return traj
