r"""Bang-bang baseline through ``toppra`` (TOPP-RA) with the TSA constraints as toppra constraints.

The path is the straight 1-DoF line X(s) = X_i + s Δ, s ∈ [0, 1] (a toppra ``SplineInterpolator``
through the two ends), on toppra's uniform gridpoints s_k = k/N. toppra needs constraints that
are linear in (u, x) = (s̈, ṡ²); the TSA's are not:

    τ = c_aa Ẍ² + c_av Ẍ Ẋ + c_vv Ẋ² + c_a Ẍ + c_v Ẋ + c_0,   Ẋ = Δ √x,  Ẍ = Δ u      (Q)

(coefficients read off ``model.motor_torque`` by ``PathGrid.quadratic``; tension likewise with
c_aa = c_av = c_vv = 0). The Ẋ = Δ√x terms (viscous friction) and the Ẍ², ẌẊ terms (compliance,
½ ∂C/∂θ T²) are what toppra's ``SecondOrderConstraint`` would silently fold into b x.

Conservative linearization
--------------------------
At a node, for fixed x the exact constraints give one interval of Ẍ (τ is increasing in Ẍ for
T > 0): Ẍ ≤ f_τ(x) from τ ≤ τ_n, Ẍ ≥ h_τ(x) from τ ≥ −τ_n, Ẍ ≥ h_T(x) from T ≥ T_min, for x in
[0, x_top] (x_top: speed ceiling E13, lowered to the torque MVC if that is lower; imposed as
toppra's xbound). Each boundary f is replaced by lines through its exact value at a reference
x_r, with slopes from the chords σ(x) = (f(x) − f(x_r)) / (x − x_r) to samples of f:

* an upper boundary gets ℓ(x) = f(x_r) + q (x − x_r) with q between s_L = max_{x<x_r} σ and
  s_R = min_{x>x_r} σ when s_L ≤ s_R (f "convex" around x_r: one line below f everywhere, the
  tangent for smooth convex f); when s_L > s_R (f concave) two rows, slope s_L valid on
  [0, x_r] and s_R valid on [x_r, x_top]: their minimum is below f everywhere and the two meet
  at x_r. Lower boundaries mirror this (max of rows above h).
* Each row is then **proved** on its range, not just on the samples: along ℓ, with w = √x,
  P(w) = τ(Ẍ = p + q w², Ẋ = Δ w) − τ_n is a degree-4 polynomial in w; its maximum over the
  range is at most the sampled maximum plus max|P''| h²/8 (h the sample spacing,
  max|P''| ≤ 12|P₄|w² + 6|P₃|w + 2|P₂|). Where that bound is > 0 the intercept is moved to the safe side
  by the bound over the smallest ∂τ/∂Ẍ along the row, and the proof repeated.

So every row set is an inner approximation of the exact admissible set at its node, for *every*
reference: each iterate, the first included, is feasible at the gridpoints. The rows are exact at
x = x_r, so re-linearizing around the solved profile (x_r ← ṡ_k²) makes the LP boundary touch the
exact one where the profile runs; this is repeated until t_f moves by less than ``rtol``
(0.1 %). The first reference is x_r = x_top / 2 (no solve needed).

toppra's interpolation discretization (each stage's rows at both interval ends, the far end with
x_{k+1} = x_k + 2 Δs u_k) is assembled here from the per-node lines, and the result is read as
constant-acceleration pieces (``profile_to_trajectory``, toppra's ``ParametrizeConstAccel``
semantics). Between gridpoints nothing is imposed, so :func:`~tsa_topp.verify.verify` judges the
continuous plan; if it breaks a bound, the limits are backed off by a measured relative margin
and the plan is redone, as :func:`~tsa_topp.phase_plane.plan_phase_plane` does.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from tsa_topp import model
from tsa_topp.constraints import MotorSpeedConstraint, PathGrid, TensionConstraint, TorqueConstraint
from tsa_topp.errors import InfeasibleTransitionError, InvalidParameterError, PlannerError, TSAToppError
from tsa_topp.params import Limits
from tsa_topp.phase_plane import DEFAULT_GRIDPOINTS as PHASE_PLANE_GRIDPOINTS
from tsa_topp.phase_plane import PhasePlaneProfile, phase_plane_profile, profile_to_trajectory
from tsa_topp.trajectory import Trajectory
from tsa_topp.transition import Transition
from tsa_topp.verify import verify

__all__ = ["plan_toppra", "toppra_profile", "theta_gridpoints", "ToppraProfile", "SOLVERS",
           "PARAMETRIZERS", "DEFAULT_GRIDPOINTS", "MAX_ITERATIONS"]

DEFAULT_GRIDPOINTS = 400
#: Re-linearization rounds allowed; the tests assert far fewer are used (see ``iterations``).
MAX_ITERATIONS = 8
_RTOL = 1e-3              # stop when t_f moves by less than 0.1 %
_SAMPLES = 16             # uniform samples of each boundary per node (in w = √x)
_CLUSTER = 6              # geometric samples each side of the reference (16, 6: t_f within 0.01 % of 32, 10)
_MAX_SHIFTS = 6
_MAX_MARGIN_ROUNDS = 8

#: toppra solver wrappers by name. All but seidel need optional packages; availability is
#: checked when a solver is asked for, with the names toppra itself reports.
SOLVERS: dict[str, str] = {
    "seidel": "seidel",
    "hotqpoases": "hotqpoases",
    "qpoases": "qpoases",
    "ecos": "ecos",
    "cvxpy": "cvxpy",
}

# row order of the linearized constraint: (name, +1 upper bound on Ẍ / -1 lower bound)
_SIDES = (("torque <= +max_torque", 1.0), ("torque >= -max_torque", -1.0), ("tension >= min_tension", -1.0))


# --------------------------------------------------------------------------- linearization
@dataclass
class _Node:
    """Exact data of the TSA constraints on the gridpoints of one transition and limit set."""

    transition: Transition
    limits: Limits
    s: np.ndarray
    coeffs: tuple[np.ndarray, np.ndarray]  # torque, tension coefficients, each (6, K)
    x_top: np.ndarray                      # (K,)


def _xdd_bounds(node: _Node, w: np.ndarray, idx=slice(None)):
    """Exact Ẍ boundaries (f_τ, h_τ, h_T) at nodes ``idx`` and path speeds w (shape (k,) or (k, M))."""
    tr, delta = node.transition, node.transition.delta
    extra = (None,) * (np.ndim(w) - 1)
    grid = PathGrid(tr, node.s[idx])
    out = []
    for con, c in zip((TorqueConstraint(node.limits), TensionConstraint(node.limits)), node.coeffs):
        lo, hi = con.accel_bounds(grid, w, c[(slice(None), idx) + extra])
        # s̈ bounds back to Ẍ = Δ s̈: for Δ < 0 the s̈ interval is the Ẍ interval flipped
        x_lo, x_hi = (lo * delta, hi * delta) if delta > 0 else (hi * delta, lo * delta)
        out.append((x_lo, x_hi))
    (tau_lo, tau_hi), (ten_lo, _) = out
    return tau_hi, tau_lo, ten_lo


def _build_node(tr: Transition, s: np.ndarray, limits: Limits) -> _Node:
    grid = PathGrid(tr, s)
    coeffs = (TorqueConstraint(limits).coefficients(grid), TensionConstraint(limits).coefficients(grid))
    node = _Node(tr, limits, s, coeffs, np.empty(0))
    x_ceil = MotorSpeedConstraint(limits).sd_max(grid) ** 2

    def feasible(x, idx=slice(None)):
        f, h1, h2 = _xdd_bounds(node, np.sqrt(x), idx)
        return f >= np.maximum(h1, h2)

    rest = feasible(np.zeros_like(s))
    if not rest.all():
        k = int(np.flatnonzero(~rest)[0])
        f, h1, h2 = (v[0] for v in _xdd_bounds(node, np.zeros(1), np.array([k])))
        culprit = "torque >= -max_torque" if h1 >= h2 else "tension >= min_tension"
        raise InfeasibleTransitionError(
            f"no admissible acceleration at rest at X = {tr.start * 1e3 + s[k] * tr.delta * 1e3:.4g} mm "
            f"(s = {s[k]:.4f}): torque <= {limits.max_torque * 1e3:.4g} mN·m needs Ẍ <= {f:.4g} m/s², "
            f"{culprit} needs Ẍ >= {max(h1, h2):.4g} m/s²"
        )
    x_top = x_ceil.copy()
    bad = np.flatnonzero(~feasible(x_ceil))
    if bad.size:  # MVC below the speed ceiling: bisection on x (feasible at 0, not at the ceiling)
        a, b = np.zeros(bad.size), x_ceil[bad]
        for _ in range(50):
            mid = 0.5 * (a + b)
            ok = feasible(mid, bad)
            a, b = np.where(ok, mid, a), np.where(ok, b, mid)
        x_top[bad] = a
    # rest to rest: x = 0 at the end gridpoints, so their rows only have to hold there (exactly)
    x_top[0] = x_top[-1] = 0.0
    node.x_top = x_top
    return node


def _poly(c: np.ndarray, delta: float, p: np.ndarray, q: np.ndarray):
    """Coefficients P₀..P₄ of g(Ẍ = p + q w², Ẋ = Δ w) in w, from the (Q) coefficients ``c``."""
    caa, cav, cvv, ca, cv, c0 = c
    return (caa * p * p + ca * p + c0,
            (cav * p + cv) * delta,
            2.0 * caa * p * q + cvv * delta * delta + ca * q,
            cav * delta * q,
            caa * q * q)


def _quadratic_roots(d0, d1, d2):
    """Real roots of d2 w² + d1 w + d0 (NaN where absent), stable also for d2 → 0; two (k,) arrays."""
    disc = d1 * d1 - 4.0 * d2 * d0
    sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    with np.errstate(divide="ignore", invalid="ignore"):
        qq = -0.5 * (d1 + np.where(d1 >= 0.0, sq, -sq))
        r1 = np.where(qq != 0.0, d0 / qq, np.nan)
        r2 = np.where(d2 != 0.0, qq / d2, np.nan)
    return r1, r2


def _horner(coef, w):
    """Σ coef[i] w^i for per-node coefficients (k,) and samples w (k, M)."""
    out = np.zeros_like(w)
    for cf in coef[::-1]:
        out = out * w + cf[:, None]
    return out


def _samples(w_top: np.ndarray, w_r: np.ndarray) -> np.ndarray:
    """Per-node samples of w = √x in [0, w_top], shape (K, M), sorted: uniform, plus a
    geometric cluster around the reference w_r where the rows touch the exact boundary."""
    uniform = np.linspace(0.0, 1.0, _SAMPLES + 1)
    offsets = 2.0 ** -np.arange(0, _CLUSTER) / _SAMPLES
    rel = np.concatenate([-offsets, [0.0], offsets])
    w = np.concatenate([w_top[:, None] * uniform, w_r[:, None] + w_top[:, None] * rel], axis=1)
    return np.sort(np.clip(w, 0.0, w_top[:, None]), axis=1)


def _prove(c, delta, p, q, w, bound, sense, domain=None):
    """Bound the worst excess of the row Ẍ = p + q w² over the sampled range w (shape (k, M)).

    Returns ``excess`` ≥ max sense·(g − bound) over [w[:, 0], w[:, -1]] (≤ 0: the row is
    proved), with ``sense`` +1 for g ≤ bound and −1 for g ≥ bound, and ``slope`` ≤ min ∂g/∂Ẍ
    along the row (both rigorous without ``domain``, shape (k,)). On each sample interval of width h the maximum
    is at most the larger end value plus max|P''| h²/8 (the maximiser is an end point or a
    stationary point within h/2 of one). ``domain`` = (c_d, value) restricts both to where that
    (Q) quantity is ≥ value along the row: the torque-upper row only has to hold where it keeps
    T ≥ T_min, elsewhere the tension row already excludes every point; the domain's end points
    (roots of a quadratic in w) are then evaluated exactly.
    """
    P = [sense * v for v in _poly(c, delta, p, q)]
    P[0] = P[0] - sense * bound
    caa, cav, _, ca, _, _ = c
    S = [2.0 * caa * p + ca, cav * delta, 2.0 * caa * q]  # ∂g/∂Ẍ along the row, quadratic in w
    keep = None
    if domain is not None:
        # split the samples at the domain's end points; each piece is then wholly in or out
        dc, dval = domain
        D = list(_poly(dc, delta, p, q)[:3])
        D[0] = D[0] - dval
        roots = [np.where(np.isfinite(r), np.clip(r, w[:, 0], w[:, -1]), w[:, 0]) for r in _quadratic_roots(*D)]
        w = np.sort(np.column_stack([w] + roots), axis=1)
        keep = _horner(D, 0.5 * (w[:, 1:] + w[:, :-1])) >= 0.0
    h2 = np.diff(w, axis=1) ** 2 / 8.0
    w_hi = w[:, 1:]  # |P''| on an interval is bounded with its right end (w ≥ 0)
    curv_P = 12.0 * np.abs(P[4])[:, None] * w_hi**2 + 6.0 * np.abs(P[3])[:, None] * w_hi + 2.0 * np.abs(P[2])[:, None]
    vP, vS = _horner(P, w), _horner(S, w)
    iv_P = np.maximum(vP[:, 1:], vP[:, :-1]) + curv_P * h2
    iv_S = np.minimum(vS[:, 1:], vS[:, :-1]) - 4.0 * np.abs(S[2])[:, None] * h2
    if keep is None:
        return iv_P.max(axis=1), iv_S.min(axis=1)
    # on the domain T ≥ T_min > 0, so ∂τ/∂Ẍ = I/J + m J + C' m T > 0 holds by the model itself;
    # the sampled value only sizes the intercept shift
    return np.where(keep, iv_P, -np.inf).max(axis=1), np.where(keep, iv_S, np.inf).min(axis=1)


def _lines(x: np.ndarray, f: np.ndarray, x_r: np.ndarray, f_r: np.ndarray, upper: bool):
    """Two rows (q1, q2) through (x_r, f_r) and the split flag (two distinct rows)."""
    sign = 1.0 if upper else -1.0
    dx = x - x_r[:, None]
    eps = 1e-12 * np.maximum(x[:, -1:], 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        sig = sign * (f - f_r[:, None]) / dx
        s_left = np.max(np.where(dx < -eps, sig, -np.inf), axis=1)
        s_right = np.min(np.where(dx > eps, sig, np.inf), axis=1)
        both = np.isfinite(s_left) & np.isfinite(s_right)
        mid = np.where(both, 0.5 * (s_left + s_right), np.where(np.isfinite(s_left), s_left, s_right))
    mid = np.where(np.isfinite(mid), mid, 0.0)
    split = both & (s_left > s_right)
    q1 = np.where(split, s_left, mid)
    q2 = np.where(split, s_right, mid)
    return sign * q1, sign * q2, split


def _node_rows(node: _Node, x_ref: np.ndarray):
    """Proved lines per node: arrays p, q of shape (K, 6) and the sense (+1 upper, −1 lower) per row."""
    tr, lim, delta = node.transition, node.limits, node.transition.delta
    K = node.s.size
    x_top = node.x_top
    w_top = np.sqrt(x_top)
    x_r = np.clip(np.nan_to_num(x_ref, nan=0.0), 0.0, x_top)
    w_r = np.sqrt(x_r)
    w_s = _samples(w_top, w_r)
    f_s = _xdd_bounds(node, w_s)
    f_r = _xdd_bounds(node, w_r)
    c_tau, c_ten = node.coeffs
    checks = ((c_tau, lim.max_torque), (c_tau, -lim.max_torque), (c_ten, lim.min_tension))
    domains = ((c_ten, lim.min_tension), None, None)
    P = np.empty((K, 6))
    Q = np.empty((K, 6))
    zeros = np.zeros(K)
    for j, ((name, sense), fs, fr, (c, bound)) in enumerate(zip(_SIDES, f_s, f_r, checks)):
        q1, q2, split = _lines(w_s * w_s, fs, x_r, fr, upper=sense > 0)
        for r, (q, w_a, w_b) in enumerate(((q1, zeros, np.where(split, w_r, w_top)),
                                           (q2, np.where(split, w_r, zeros), w_top))):
            p = fr - q * x_r
            w_row = np.clip(w_s, w_a[:, None], w_b[:, None])  # this row's range, still sorted
            for _ in range(_MAX_SHIFTS):
                excess, slope = _prove(c, delta, p, q, w_row, bound, sense, domains[j])
                if j == 1 and np.any(slope <= 0.0):  # the lower torque row needs ∂τ/∂Ẍ > 0 on it
                    k = int(np.flatnonzero(slope <= 0.0)[0])
                    raise PlannerError(
                        f"the linearized {name} row at X = {(tr.start + node.s[k] * delta) * 1e3:.4g} mm "
                        f"reaches accelerations where the torque no longer increases with Ẍ"
                    )
                if np.all(excess <= 0.0):
                    break
                bad = excess > 0.0
                # move the intercept to the safe side: down for an upper bound, up for a lower one
                step = 1.25 * excess / np.maximum(slope, 1e-12) + 1e-12 * (1.0 + np.abs(p))
                p = np.where(bad, p - sense * step, p)
            else:
                k = int(np.flatnonzero(excess > 0.0)[0])
                raise PlannerError(
                    f"could not prove the linearized {name} row at X = "
                    f"{(tr.start + node.s[k] * delta) * 1e3:.4g} mm (excess {excess[k]:.3g})"
                )
            P[:, 2 * j + r], Q[:, 2 * j + r] = p, q
    sense = np.repeat([sg for _, sg in _SIDES], 2)
    return P, Q, sense


def _stage_rows(node: _Node, P: np.ndarray, Q: np.ndarray, sense: np.ndarray):
    """Canonical rows a u + b x + c ≤ 0 of every stage (node k and node k+1 ends), shape (K, 12)."""
    delta = node.transition.delta
    # sense·(Δu − q x − p) ≤ 0 encodes Ẍ ≤ p + q x (sense +1) or Ẍ ≥ p + q x (sense −1)
    a = np.broadcast_to(sense * delta, P.shape)
    b = -sense * Q
    c = -sense * P
    ds = np.diff(node.s)
    a_next, b_next, c_next = a.copy(), b.copy(), c.copy()
    a_next[:-1] = a[1:] + 2.0 * ds[:, None] * b[1:]
    b_next[:-1], c_next[:-1] = b[1:], c[1:]
    return np.hstack([a, a_next]), np.hstack([b, b_next]), np.hstack([c, c_next])


# --------------------------------------------------------------------------- toppra run
@dataclass(frozen=True)
class ToppraProfile:
    """Result of the re-linearized toppra solve on one limit set.

    Attributes
    ----------
    profile : PhasePlaneProfile — gridpoints, ṡ, s̈ per interval, durations, x_top and K_max roofs
    durations : tuple[float, ...] — t_f of each re-linearization iterate [s]
    linearization_time_s : float — building and proving the linear rows, all iterates [s]
    solve_time_s : float — inside toppra (solver set-up and reachability), all iterates [s]
    """

    profile: PhasePlaneProfile
    durations: tuple[float, ...]
    linearization_time_s: float
    solve_time_s: float

    @property
    def iterations(self) -> int:
        return len(self.durations)


def _toppra():
    import toppra  # deferred: toppra imports matplotlib at module level

    from . import toppra_constraints

    return toppra, toppra_constraints


def _check_solver(solver: Any) -> str:
    try:
        wrapper = SOLVERS[solver]
    except (KeyError, TypeError):
        raise InvalidParameterError(f"unknown toppra solver {solver!r}; valid: {', '.join(SOLVERS)}") from None
    toppra, _ = _toppra()
    available = [name for name, ok in toppra.solverwrapper.available_solvers(output_msg=False) if ok]
    if wrapper not in available or wrapper == "ecos":  # ecos cannot take linear-only problems here
        raise InvalidParameterError(
            f"toppra solver {solver!r} is not available in this environment; available: "
            f"{', '.join(n for n in available if n in SOLVERS and n != 'ecos')}"
        )
    return wrapper


def _diagnose(node: _Node, P, sense, K: np.ndarray, what: str) -> TSAToppError:
    """Typed error for an empty controllable set: where it broke, and whether the exact model
    (the phase-plane profile, same limits) agrees or only the rows fail."""
    tr = node.transition
    bad = np.flatnonzero(np.isnan(K).any(axis=1))
    k = int(bad[-1]) if bad.size else 0
    where = f"controllable set empty at X = {(tr.start + node.s[k] * tr.delta) * 1e3:.4g} mm (s = {node.s[k]:.4f})"
    try:
        # on the phase plane's own default grid: on coarse grids (≈ 100) it can stop on a
        # fixed-point residual for moves it completes on finer ones
        exact = phase_plane_profile(tr, PHASE_PLANE_GRIDPOINTS, node.limits)
    except InfeasibleTransitionError as exc:
        return InfeasibleTransitionError(f"{what}: {where}; the exact model agrees: {exc}")
    upper = np.where(sense > 0, P[k], np.inf).min()
    j_lo = int(np.argmax(np.where(sense < 0, P[k], -np.inf)))
    return InfeasibleTransitionError(
        f"{what}: {where}, although the exact model admits the move (phase-plane t_f = "
        f"{exact.duration * 1e3:.4g} ms): the conservative linear rows are too strict there; at rest "
        f"the torque row allows Ẍ <= {upper:.4g} m/s², the {_SIDES[j_lo // 2][0]} row needs "
        f"Ẍ >= {P[k, j_lo]:.4g} m/s²"
    )


def _solve_once(node: _Node, x_ref: np.ndarray, wrapper: str):
    """One linearize-and-solve: (ṡ at the gridpoints, controllable sets, row time, toppra time)."""
    toppra, tc = _toppra()
    t0 = time.perf_counter()
    P, Q, sense = _node_rows(node, x_ref)
    a, b, c = _stage_rows(node, P, Q, sense)
    t1 = time.perf_counter()
    names = [name for name, _ in _SIDES for _ in range(2)] * 2
    tr = node.transition
    path = toppra.SplineInterpolator([0.0, 1.0], [[tr.start], [tr.goal]], bc_type="natural")
    constraints = [tc.PathSpeedCeiling(node.s, node.x_top), tc.LinearizedTSAConstraint(node.s, a, b, c, names)]
    try:
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=node.s, solver_wrapper=wrapper)
        _, sd, _, K = algo.compute_parameterization(0.0, 0.0, return_data=True)
        code = algo.problem_data.return_code
    except TSAToppError:
        raise
    except Exception as exc:  # toppra raises bare ValueError/AssertionError/solver errors
        raise PlannerError(f"toppra ({wrapper}) failed: {type(exc).__name__}: {exc}") from None
    ok = toppra.algorithm.ParameterizationReturnCode.Ok
    if code != ok:
        if K is None or np.isnan(K).any():
            raise _diagnose(node, P, sense, K if K is not None else np.full((node.s.size, 2), np.nan),
                            f"toppra returned {code.name}")
        raise PlannerError(f"toppra returned {code.name} (forward pass) on {node.s.size} gridpoints")
    if sd is None or not np.all(np.isfinite(sd)):
        raise PlannerError(f"toppra returned no finite path-velocity profile ({code.name})")
    return np.asarray(sd, dtype=float), np.asarray(K, dtype=float), t1 - t0, time.perf_counter() - t1


def _profile(node: _Node, sd: np.ndarray, K: np.ndarray) -> PhasePlaneProfile:
    s = node.s
    ds = np.diff(s)
    x = sd * sd
    sum_sd = sd[:-1] + sd[1:]
    if np.any(sum_sd <= 0.0):
        k = int(np.flatnonzero(sum_sd <= 0.0)[0])
        tr = node.transition
        raise InfeasibleTransitionError(
            f"the toppra profile stalls (ṡ = 0) at X = {(tr.start + s[k] * tr.delta) * 1e3:.4g} mm (s = {s[k]:.4f})"
        )
    dt = 2.0 * ds / sum_sd
    sdd = (x[1:] - x[:-1]) / (2.0 * ds)
    return PhasePlaneProfile(s, sd, sdd, dt, np.sqrt(node.x_top), np.sqrt(np.maximum(K[:, 1], 0.0)))


def toppra_profile(
    transition: Transition,
    gridpoints: int = DEFAULT_GRIDPOINTS,
    solver: str = "seidel",
    limits: Limits | None = None,
    max_iterations: int = MAX_ITERATIONS,
    rtol: float = _RTOL,
) -> ToppraProfile:
    """Re-linearized toppra profile on ``gridpoints`` uniform intervals (no continuous-time check).

    Parameters
    ----------
    transition : Transition
    gridpoints : int — number of path intervals N (N+1 toppra gridpoints), ≥ 10
    solver : str — toppra solver wrapper, a key of :data:`SOLVERS`
    limits : Limits, optional — overrides ``transition.limits`` (back-off margins)
    max_iterations : int — re-linearization rounds allowed (≥ 1); 1 gives the first iterate
    rtol : float — stop when t_f changes by less than this fraction

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError, PlannerError
    """
    N = _check_int("gridpoints", gridpoints, 10)
    its = _check_int("max_iterations", max_iterations, 1)
    wrapper = _check_solver(solver)
    node = _build_node(transition, theta_gridpoints(transition, N), transition.limits if limits is None else limits)
    x_ref = 0.5 * node.x_top
    durations: list[float] = []
    t_lin = t_solve = 0.0
    for _ in range(its):
        sd, K, dt_lin, dt_solve = _solve_once(node, x_ref, wrapper)
        t_lin, t_solve = t_lin + dt_lin, t_solve + dt_solve
        prof = _profile(node, sd, K)
        durations.append(prof.duration)
        if len(durations) > 1 and abs(durations[-1] - durations[-2]) < rtol * durations[-1]:
            break
        x_ref = sd * sd
    return ToppraProfile(prof, tuple(durations), t_lin, t_solve)


def theta_gridpoints(transition: Transition, intervals: int) -> np.ndarray:
    """toppra gridpoints s_k uniform in the motor angle θ (E2), shape (intervals + 1,).

    X ∝ θ² near zero twist, so a grid uniform in s is far too coarse where the string Jacobian
    J is small (1 mm → 45 mm on 100 uniform intervals: +2.3 % t_f; uniform in θ: +0.9 %).
    """
    p = transition.params
    theta = np.linspace(model.theta_of_x(p, transition.start), model.theta_of_x(p, transition.goal), intervals + 1)
    s = (model.x_of_theta(p, theta) - transition.start) / transition.delta
    s[0], s[-1] = 0.0, 1.0
    return s


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidParameterError(f"{name} = {value!r} must be an integer >= {minimum}")
    return int(value)


# --------------------------------------------------------------------------- trajectory
def _const_accel(transition: Transition, tp: ToppraProfile, toppra) -> Trajectory:
    # s̈ constant per interval: exactly toppra's ParametrizeConstAccel, as exact degree-2 pieces
    return profile_to_trajectory(transition, tp.profile)


def _spline(transition: Transition, tp: ToppraProfile, toppra) -> Trajectory:
    # toppra's default output: a cubic spline through (t_k, X(s_k)); it can overshoot the limits
    prof = tp.profile
    path = toppra.SplineInterpolator([0.0, 1.0], [[transition.start], [transition.goal]], bc_type="natural")
    spl = toppra.parametrizer.ParametrizeSpline(path, prof.s, prof.sd)
    return Trajectory(transition, spl.cspl.x, spl.cspl.c[:, :, 0])


#: toppra parametrizers by their toppra class name: how the solved profile becomes X(t).
PARAMETRIZERS: dict[str, Callable[..., Trajectory]] = {
    "ParametrizeConstAccel": _const_accel,
    "ParametrizeSpline": _spline,
}


def plan_toppra(
    transition: Transition,
    gridpoints: int = DEFAULT_GRIDPOINTS,
    solver: str = "seidel",
    parametrizer: str = "ParametrizeConstAccel",
    max_iterations: int = MAX_ITERATIONS,
) -> Trajectory:
    """Time-optimal bang-bang plan by toppra, feasible for the exact model by :func:`verify`.

    Parameters
    ----------
    transition : Transition
    gridpoints : int — number of uniform path intervals N (toppra gets N+1 gridpoints), ≥ 10
    solver : str — toppra solver wrapper (:data:`SOLVERS`; ``"seidel"`` is always installed)
    parametrizer : str — :data:`PARAMETRIZERS` key: ``"ParametrizeConstAccel"`` (exact
        constant-acceleration pieces, default) or ``"ParametrizeSpline"`` (toppra's cubic spline)
    max_iterations : int — re-linearization rounds allowed per limit set

    Returns
    -------
    Trajectory — ``info``: ``method`` ("toppra"), ``plan_time_s``, ``iterations`` (of the accepted
    round), ``gridpoints``, ``solver``, ``parametrizer``, ``margin`` (relative back-off that made
    the continuous plan feasible), ``rounds``, ``toppra_time_s`` (inside toppra),
    ``linearization_time_s`` (rows), ``first_iterate_duration_s``,
    ``durations_s`` (t_f per iterate).

    Raises
    ------
    InvalidParameterError — bad option (unknown solver or parametrizer names list the valid ones)
    InfeasibleTransitionError — empty controllable set (exact, or only under the conservative rows)
    PlannerError — toppra failed, or the continuous plan could not be made feasible
    """
    t0 = time.perf_counter()
    try:
        convert = PARAMETRIZERS[parametrizer]
    except (KeyError, TypeError):
        raise InvalidParameterError(
            f"unknown toppra parametrizer {parametrizer!r}; valid: {', '.join(PARAMETRIZERS)}"
        ) from None
    toppra, _ = _toppra()
    margin, t_toppra, t_lin = 0.0, 0.0, 0.0
    for rounds in range(1, _MAX_MARGIN_ROUNDS + 1):
        limits = transition.limits.tightened(margin) if margin else None
        tp = toppra_profile(transition, gridpoints, solver, limits, max_iterations)
        t_toppra, t_lin = t_toppra + tp.solve_time_s, t_lin + tp.linearization_time_s
        traj = convert(transition, tp, toppra)
        report = verify(traj)
        if report.feasible:
            traj.info.update(
                method="toppra", plan_time_s=time.perf_counter() - t0, iterations=tp.iterations,
                gridpoints=int(gridpoints), solver=solver, parametrizer=parametrizer, margin=margin,
                rounds=rounds, toppra_time_s=t_toppra, linearization_time_s=t_lin,
                first_iterate_duration_s=tp.durations[0],
                durations_s=list(tp.durations),
            )
            return traj
        if report.max_violation <= 0.0:  # boundary or monotonicity, not a limit: backing off cannot help
            raise PlannerError(f"toppra plan rejected by the verifier: {'; '.join(report.problems)}")
        margin = max(2.0 * margin, 2.0 * report.max_violation + 1e-9)
        if margin >= 0.5:
            break
    raise PlannerError(
        f"toppra plan ({parametrizer}) still breaks a bound after {rounds} back-off rounds "
        f"(margin {margin:.3g}): {'; '.join(report.problems)}"
    )
