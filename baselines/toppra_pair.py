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
**proved** conservative along the row with the single device's machinery
(:mod:`tsa_topp.baselines.toppra_rows`: ``samples``, ``lines``, ``prove``), and re-linearized
around the solution until t_f moves < 0.1 %. The "⇐" rows are sufficient, not necessary (where the
other branch is active at a lower torque bound they are stricter than the policy): with the rows'
own conservatism, toppra's t_f is ≥ the policy's exact limit
(:func:`tsa_topp.pair.plan_pair_phase_plane` with ``policy="min-tension"``), measured in the tests.
The plan's T₂ is the policy's (split at its kink, quadratic per piece), and
:func:`~tsa_topp.pair.verify_pair` judges it with the back-off of every grid planner.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from tsa_topp.backoff import plan_with_backoff
from tsa_topp.checks import require_instance, require_int
from tsa_topp.errors import InfeasibleTransitionError, PlannerError, TSAToppError
from tsa_topp.pair.constraints import LimitValues, joint_nodes
from tsa_topp.pair.params import PairLimits
from tsa_topp.plan_info import PlanInfo
from tsa_topp.phase_plane import roof
from tsa_topp.pair.phase_plane import (PairProfile, PairTimeScaling, pair_profile, profile_to_pair_trajectory,
                                       rotation_grid)
from tsa_topp.pair.trajectory import PairTrajectory
from tsa_topp.pair.transition import PairTransition, angle_text
from tsa_topp.pair.verify import verify_pair

from . import toppra_rows as rows
from .toppra_planner import FALLBACK_FACTOR, MAX_ITERATIONS, RowsTooStrictError, check_solver, import_toppra

__all__ = ["plan_toppra_pair", "pair_rows", "PairRows", "POLICY", "DEFAULT_GRIDPOINTS"]

POLICY = "min-tension"
DEFAULT_GRIDPOINTS = 400
_END_SPLITS = 4
_RTOL = 1e-3
_MAX_MARGIN_ROUNDS = 8


@dataclass
class PairRows:
    """The policy's constraints on one grid, as (Q) quadratics in (Ẏ, Ÿ), Y = ρ q.

    Attributes
    ----------
    transition, limits : the move and the limits the rows are built for
    s : ndarray, shape (K,) — gridpoints
    delta : float — Δ_Y = ρ Δq [m]
    sides : list of (name, coefficients (6, K), bound, sense) — sense +1: g ≤ bound (an upper
        row on Ÿ), −1: g ≥ bound (a lower row)
    x_top : ndarray, shape (K,) — range of ṡ² the rows are proved on (also toppra's xbound)
    """

    transition: PairTransition
    limits: PairLimits
    s: np.ndarray
    delta: float
    sides: list
    x_top: np.ndarray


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
    sides = [("torque_1 <= max_torque_1 (string 1 at min_tension_1)", g1_min, tn1, 1.0),
             ("torque_1 <= max_torque_1 (string 2 at min_tension_2)", g1_pull, tn1, 1.0),
             ("torque_2 >= -max_torque_2", h2_min, tn2, 1.0),
             ("torque_1 >= -max_torque_1", g1_min, -tn1, -1.0),
             ("torque_2 <= max_torque_2 (string 2 at min_tension_2)", h2_min, -tn2, -1.0),
             ("torque_2 <= max_torque_2 (string 1 at min_tension_1)", h2_pull, -tn2, -1.0)]
    t_max = limits.max_tensions
    if np.isfinite(t_max[0]):  # T₁ = T_min,2 + ΔT ≤ T_max,1 (rows in tension units)
        sides.append(("tension_1 <= max_tension_1",
                      _quadratic(zero, tmin2 + n.d0, n.d1, zero, zero, zero, zero, zero, zero, rho) +
                      np.array([zero, zero, zero, n.gam / rho, zero, zero]), t_max[0], 1.0))
    if np.isfinite(t_max[1]):  # −T₂ = ΔT − T_min,1 ≥ −T_max,2
        sides.append(("tension_2 <= max_tension_2",
                      _quadratic(zero, n.d0 - tmin1, n.d1, zero, zero, zero, zero, zero, zero, rho) +
                      np.array([zero, zero, zero, n.gam / rho, zero, zero]), -t_max[1], -1.0))
    ts = PairTimeScaling(transition, s, limits, POLICY)
    x_top = roof(ts)  # the speed ceiling, lowered to the policy's exact MVC
    lo, hi = ts.accel_bounds(np.sqrt(x_top)[:, None] * np.linspace(0.0, 1.0, 9), np.arange(s.size)[:, None])
    u_max = 1.5 * np.max(np.abs(np.concatenate([lo, hi])))
    x_top = np.minimum(x_top, 2.0 * np.minimum(s, 1.0 - s) * u_max)  # reachable from rest (toppra_rows.node_data)
    x_top[0] = x_top[-1] = 0.0
    return PairRows(transition, limits, s, rho * transition.delta, sides, x_top)


def _boundary(c, delta, w, bound):
    """Ÿ where the (Q) quantity ``c`` equals ``bound`` on its increasing branch, at ṡ = w (K, M)."""
    caa, cav, cvv, ca, cv, c0 = (v[:, None] for v in c)
    Yd = delta * w
    alpha, beta, gamma = caa, cav * Yd + ca, (cvv * Yd + cv) * Yd + c0 - bound
    with np.errstate(invalid="ignore", divide="ignore"):
        return -2.0 * gamma / (beta + np.sqrt(beta * beta - 4.0 * alpha * gamma))


def node_rows(data: PairRows, x_ref: np.ndarray):
    """Proved lines Ÿ ≤ / ≥ p + q ṡ² per node: arrays P, Q of shape (K, 2 × sides) and the sense."""
    K, delta = data.s.size, data.delta
    w_top = np.sqrt(data.x_top)
    x_r = np.clip(np.nan_to_num(x_ref, nan=0.0), 0.0, data.x_top)
    w_r = np.sqrt(x_r)
    w_s = rows.samples(w_top, w_r)
    m = len(data.sides)
    P, Q = np.empty((K, 2 * m)), np.empty((K, 2 * m))
    zeros = np.zeros(K)
    for j, (name, c, bound, sense) in enumerate(data.sides):
        fs, fr = _boundary(c, delta, w_s, bound), _boundary(c, delta, w_r[:, None], bound)[:, 0]
        if not (np.all(np.isfinite(fs)) and np.all(np.isfinite(fr))):
            k = int(np.flatnonzero(~np.isfinite(fs).all(axis=1) | ~np.isfinite(fr))[0])
            tr = data.transition
            raise InfeasibleTransitionError(
                f"under the min-tension co-contraction {name} admits no acceleration at "
                f"q = {angle_text(tr.start + data.s[k] * tr.delta)}")
        q1, q2, split = rows.lines(w_s * w_s, fs, x_r, fr, upper=sense > 0)
        for r, (q, w_a, w_b) in enumerate(((q1, zeros, np.where(split, w_r, w_top)),
                                           (q2, np.where(split, w_r, zeros), w_top))):
            p = fr - q * x_r - sense * rows.NUDGE * (1.0 + np.abs(fr))
            w_row = np.clip(w_s, w_a[:, None], w_b[:, None])
            for _ in range(rows.MAX_SHIFTS):
                excess, slope = rows.prove(c, delta, p, q, w_row, bound, sense)
                if np.all(excess <= 0.0):
                    break
                step = 1.25 * excess / np.maximum(slope, 1e-12) + 1e-12 * (1.0 + np.abs(p))
                p = np.where(excess > 0.0, p - sense * step, p)
            else:
                raise PlannerError(f"could not prove the linearized {name} row (excess {float(np.max(excess)):.3g})")
            P[:, 2 * j + r], Q[:, 2 * j + r] = p, q
    sense = np.repeat([side[3] for side in data.sides], 2)
    return P, Q, sense


def _solve_once(data: PairRows, x_ref: np.ndarray, wrapper: str):
    toppra, tc = import_toppra()
    P, Q, sense = node_rows(data, x_ref)
    # the single device's stage assembly, which reads only the path's Δ (here Δ_Y) and the grid
    a, b, c = rows.stage_rows(SimpleNamespace(transition=SimpleNamespace(delta=data.delta), s=data.s), P, Q, sense)
    names = [side[0] for side in data.sides for _ in range(2)] * 2
    tr = data.transition
    path = toppra.SplineInterpolator([0.0, 1.0], [[tr.start], [tr.goal]], bc_type="natural")
    constraints = [tc.PathSpeedCeiling(data.s, data.x_top), tc.LinearizedTSAConstraint(data.s, a, b, c, names)]
    try:
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=data.s, solver_wrapper=wrapper)
        _, sd, _, K = algo.compute_parameterization(0.0, 0.0, return_data=True)
        code = algo.problem_data.return_code
    except TSAToppError:
        raise
    except Exception as exc:  # toppra raises bare ValueError/AssertionError/solver errors
        raise PlannerError(f"toppra ({wrapper}) failed on the pair: {type(exc).__name__}: {exc}") from None
    if code != toppra.algorithm.ParameterizationReturnCode.Ok or sd is None or not np.all(np.isfinite(sd)):
        bad = np.flatnonzero(np.isnan(K).any(axis=1)) if K is not None else np.array([0])
        k = int(bad[-1]) if bad.size else 0
        where = f"q = {angle_text(tr.start + data.s[k] * tr.delta)} (s = {data.s[k]:.4f})"
        try:
            exact = pair_profile(tr, 1000, data.limits, POLICY)
        except InfeasibleTransitionError as exc:
            raise InfeasibleTransitionError(f"toppra returned {code.name}: controllable set empty at {where}; "
                                            f"the exact policy agrees: {exc}") from None
        raise RowsTooStrictError(f"toppra returned {code.name}: controllable set empty at {where}, although the "
                                 f"exact policy admits the move (t_f = {exact.duration * 1e3:.4g} ms): the conservative "
                                 f"linear rows are too strict there")
    return np.asarray(sd, dtype=float), np.asarray(K, dtype=float)


def _profile(data: PairRows, sd: np.ndarray, K: np.ndarray) -> PairProfile:
    s, x = data.s, sd * sd
    total = sd[:-1] + sd[1:]
    if np.any(total <= 0.0):
        k = int(np.flatnonzero(total <= 0.0)[0])
        raise InfeasibleTransitionError(f"the toppra profile stalls (ṡ = 0) at "
                                        f"q = {angle_text(data.transition.start + s[k] * data.transition.delta)}")
    ds = np.diff(s)
    return PairProfile(s, sd, (x[1:] - x[:-1]) / (2.0 * ds), 2.0 * ds / total, np.sqrt(data.x_top),
                       np.sqrt(np.maximum(K[:, 1], 0.0)), data.limits, POLICY)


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
    state: dict[str, Any] = {"x_ref": None, "N": N, "durations": []}

    def profile(limits: PairLimits) -> PairProfile:
        data = pair_rows(transition, rotation_grid(transition, state["N"], _END_SPLITS), limits)
        x_ref = 0.5 * data.x_top if state["x_ref"] is None or state["x_ref"].shape != data.s.shape else state["x_ref"]
        durations = []
        for _ in range(its):
            sd, K = _solve_once(data, x_ref, wrapper)
            prof = _profile(data, sd, K)
            durations.append(prof.duration)
            if len(durations) > 1 and abs(durations[-1] - durations[-2]) < _RTOL * durations[-1]:
                break
            x_ref = sd * sd
        state.update(x_ref=sd * sd, durations=durations)
        return prof

    def plan_at(margin: float) -> PairTrajectory:
        limits = transition.limits.tightened(margin) if margin else transition.limits
        try:
            prof = profile(limits)
        except RowsTooStrictError:
            if state["N"] != N:
                raise
            state.update(N=FALLBACK_FACTOR * N, x_ref=None)
            prof = profile(limits)
        return profile_to_pair_trajectory(transition, prof)

    traj, margin, rounds = plan_with_backoff(plan_at, "toppra (min-tension pair)", max_rounds=_MAX_MARGIN_ROUNDS,
                                             judge=verify_pair)
    traj.info = PlanInfo("toppra-min-tension", time.perf_counter() - t0, rounds, margin, details=dict(
        policy=POLICY, iterations=len(state["durations"]), gridpoints=N, gridpoints_used=int(state["N"]),
        solver=solver, durations_s=list(state["durations"])))
    return traj
