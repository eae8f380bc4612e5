r"""The TSA torque and tension as linear rows in (s̈, ṡ²), proved conservative for the exact model.

toppra needs constraints that are linear in (u, x) = (s̈, ṡ²); the TSA's are not. Along the
straight path X(s) = X_i + s Δ (E11), with coefficients read off ``model.motor_torque`` by
``PathGrid.quadratic`` (tension likewise, c_aa = c_av = c_vv = 0):

    τ = c_aa Ẍ² + c_av Ẍ Ẋ + c_vv Ẋ² + c_a Ẍ + c_v Ẋ + c_0,   Ẋ = Δ √x,  Ẍ = Δ u      (Q)

The Ẋ = Δ√x terms (viscous friction) and Ẍ², ẌẊ (compliance, ½ ∂C/∂θ T²) are what toppra's
``SecondOrderConstraint`` would silently fold into b x.

Lines through the exact boundary
--------------------------------
At a node, for fixed x the exact model bounds Ẍ to one interval (τ increases with Ẍ while
T > 0): Ẍ ≤ f_τ(x) from τ ≤ τ_n, Ẍ ≥ h_τ(x) from τ ≥ −τ_n, Ẍ ≥ h_T(x) from T ≥ T_min, for x in
[0, x_top] (x_top: speed ceiling E13, lowered to the torque MVC where that is lower; 0 at the
two end nodes, where the move is at rest). Each boundary f becomes two rows through its exact
value at a reference x_r, with slopes from the chords σ(x) = (f(x) − f(x_r)) / (x − x_r) to
samples of f (uniform in w = √x plus a geometric cluster around w_r):

* upper boundary: s_L = max_{x<x_r} σ, s_R = min_{x>x_r} σ. If s_L ≤ s_R (f convex around
  x_r) one line with slope ½(s_L + s_R) lies below f everywhere (the tangent, for smooth convex
  f); otherwise two rows, slope s_L valid on [0, x_r] and s_R on [x_r, x_top], whose minimum
  lies below f everywhere and touches it at x_r. Lower boundaries mirror this.
* each row is then **proved** on its range, not only on the samples: along the row
  Ẍ = p + q w², P(w) = τ(p + q w², Δ w) − τ_n is a degree-4 polynomial in w; on each sample
  interval of width h its maximum is at most the larger end value plus max|P''| h²/8
  (|P''| ≤ 12|P₄|w² + 6|P₃|w + 2|P₂|, w the interval's right end). The torque-upper row only
  has to hold where it keeps T ≥ T_min (elsewhere the tension row excludes every point, and
  there T > 0, so τ increases with Ẍ): that domain ends at roots of a quadratic in w, which
  become sample points. The torque-lower row is also proved to stay where ∂τ/∂Ẍ > 0. Where a
  proof fails, the intercept moves to the safe side by the excess over the smallest ∂τ/∂Ẍ, and
  the proof is repeated.

So for *every* reference the rows of a node are an inner approximation of its exact admissible
set, and they touch the exact boundary at x = x_r. The planner re-linearizes around its own
solution (x_r ← ṡ_k²) until t_f stops moving.

toppra's interpolation discretization (each stage's rows at both interval ends, the far end with
x_{k+1} = x_k + 2 Δs u_k) is assembled by :func:`stage_rows` from the per-node lines.

Written once for every device: :func:`node_rows` and :func:`stage_rows` read only a device's
*sides* (:class:`Side`: a (Q) quantity in the coordinate Y = Δ s of the path, its bound and sense),
its exact boundary of each side at any ṡ (``boundaries(w)``), the grid ``s``, the proved range
``x_top``, the stroke ``delta`` and ``where(k)`` for messages — the single device's
:class:`NodeData` here, the pair's :class:`~tsa_topp.baselines.toppra_pair.PairRows`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tsa_topp.constraints import (MotorSpeedConstraint, PathGrid, TensionConstraint, TorqueConstraint,
                                  theta_uniform_grid)
from tsa_topp.errors import InfeasibleTransitionError, PlannerError
from tsa_topp.params import Limits
from tsa_topp.transition import Transition

__all__ = ["Side", "NodeData", "node_data", "node_rows", "stage_rows", "xdd_bounds", "theta_gridpoints", "SIDES"]

_SAMPLES = 16             # uniform samples of each boundary per node (in w = √x)
_CLUSTER = 6              # geometric samples each side of the reference (16, 6: t_f within 0.01 % of 32, 10)
MAX_SHIFTS = 6
_END_SPLITS = 4           # geometric splits of the first and last grid interval
NUDGE = 1e-5             # relative safe-side offset of the touching point (saves a proof pass on most rows)

#: Row order: (name, +1 upper bound on Ẍ / −1 lower bound); rows 2j and 2j+1 stand for side j.
SIDES = (("torque <= +max_torque", 1.0), ("torque >= -max_torque", -1.0), ("tension >= min_tension", -1.0))


class Side(NamedTuple):
    """One side of a device's admissible set, two rows per node: g ≤ bound (``sense`` +1, an upper
    row on Ÿ) or g ≥ bound (−1, a lower row), g the (Q) quadratic ``coeffs`` (6, K) in (Ẏ, Ÿ).

    ``domain`` = (c_d, value): the rows only have to hold where that (Q) quantity is ≥ value
    (:func:`prove`); ``rising``: the rows must also stay where ∂g/∂Ÿ > 0 (else PlannerError).
    """

    name: str
    coeffs: np.ndarray
    bound: float
    sense: float
    domain: tuple | None = None
    rising: bool = False


@dataclass
class NodeData:
    """Exact data of the TSA constraints on the gridpoints of one transition and limit set.

    Attributes
    ----------
    transition, limits : the move and the limits the rows are built for
    s : ndarray, shape (K,) — gridpoints
    coeffs : (torque, tension) coefficients of (Q), each shape (6, K)
    x_top : ndarray, shape (K,) — range of ṡ² the rows are proved on [1/s²] (also toppra's xbound)
    """

    transition: Transition
    limits: Limits
    s: np.ndarray
    coeffs: tuple[np.ndarray, np.ndarray]  # torque, tension coefficients, each (6, K)
    x_top: np.ndarray                      # (K,)

    @property
    def delta(self) -> float:
        """Stroke Δ [m] (Y = X − X_i)."""
        return self.transition.delta

    @property
    def sides(self) -> tuple[Side, ...]:
        """The sides in :data:`SIDES`' order: the torque-upper rows only have to hold where T ≥
        T_min (elsewhere the tension row excludes every point), the torque-lower ones must stay
        where τ rises with Ẍ."""
        (c_tau, c_ten), lim = self.coeffs, self.limits
        (up, _), (down, _), (ten, _) = SIDES
        return (Side(up, c_tau, lim.max_torque, 1.0, (c_ten, lim.min_tension)),
                Side(down, c_tau, -lim.max_torque, -1.0, rising=True),
                Side(ten, c_ten, lim.min_tension, -1.0))

    def boundaries(self, w: np.ndarray) -> list[np.ndarray]:
        """The exact Ẍ boundary of each side at path speeds w (shape (K,) or (K, M)). The
        torque-lower boundary is max(h_τ, h_T): finite also where τ ≥ −τ_n for every Ẍ (then
        h_τ = −∞), and the row then stays where T > 0, so ∂τ/∂Ẍ > 0 along it."""
        f, h1, h2 = xdd_bounds(self, w)
        return [f, np.maximum(h1, h2), h2]

    def where(self, k: int) -> str:
        """Gridpoint ``k`` in the user's words."""
        tr = self.transition
        return f"X = {(tr.start + self.s[k] * tr.delta) * 1e3:.4g} mm (s = {self.s[k]:.4f})"


def xdd_bounds(node: NodeData, w: np.ndarray, idx=slice(None)):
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


def node_data(tr: Transition, s: np.ndarray, limits: Limits) -> NodeData:
    """Coefficients and proved x-range of every gridpoint ``s`` (shape (K,)) under ``limits``.

    Raises
    ------
    InfeasibleTransitionError — some gridpoint admits no Ẍ at all at rest (named, X in mm).
    """
    grid = PathGrid(tr, s)
    coeffs = (TorqueConstraint(limits).coefficients(grid), TensionConstraint(limits).coefficients(grid))
    node = NodeData(tr, limits, s, coeffs, np.empty(0))
    x_ceil = MotorSpeedConstraint(limits).sd_max(grid) ** 2

    def feasible(x, idx=slice(None)):
        f, h1, h2 = xdd_bounds(node, np.sqrt(x), idx)
        return f >= np.maximum(h1, h2)

    rest = feasible(np.zeros_like(s))
    if not rest.all():
        k = int(np.flatnonzero(~rest)[0])
        f, h1, h2 = (v[0] for v in xdd_bounds(node, np.zeros(1), np.array([k])))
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
    # Reachability: x(s) = 2 ∫ s̈ ds from rest at either end, so x ≤ 2 min(s, 1 − s) max|s̈|.
    # Short strokes have speed ceilings (J θ̇_n / Δ)² far above that; proving the rows on the
    # reachable range keeps the samples where the profile runs. max|s̈| is sampled, with a 1.5
    # margin: an x bound is a constraint, so a low estimate would cost time, never feasibility.
    w = np.sqrt(x_top)[:, None] * np.linspace(0.0, 1.0, 9)
    f, h1, h2 = xdd_bounds(node, w)
    u_max = 1.5 * np.max(np.abs(np.concatenate([f, np.maximum(h1, h2)]))) / abs(tr.delta)
    x_top = np.minimum(x_top, 2.0 * np.minimum(s, 1.0 - s) * u_max)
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


def samples(w_top: np.ndarray, w_r: np.ndarray) -> np.ndarray:
    """Per-node samples of w = √x in [0, w_top], shape (K, M), sorted: uniform, plus a
    geometric cluster around the reference w_r where the rows touch the exact boundary."""
    uniform = np.linspace(0.0, 1.0, _SAMPLES + 1)
    offsets = 2.0 ** -np.arange(0, _CLUSTER) / _SAMPLES
    rel = np.concatenate([-offsets, [0.0], offsets])
    w = np.concatenate([w_top[:, None] * uniform, w_r[:, None] + w_top[:, None] * rel], axis=1)
    return np.sort(np.clip(w, 0.0, w_top[:, None]), axis=1)


def prove(c, delta, p, q, w, bound, sense, domain=None):
    """Bound the worst excess of the row Ẍ = p + q w² over the sampled range w (shape (k, M)).

    Returns ``excess`` ≥ max sense·(g − bound) over [w[:, 0], w[:, -1]] (≤ 0: the row is
    proved; ``sense`` +1 for g ≤ bound, −1 for g ≥ bound) and ``slope`` ≤ min ∂g/∂Ẍ along the
    row, both shape (k,) and rigorous without ``domain``. On each sample interval of width h the
    maximum is at most the larger end value plus max|P''| h²/8: the maximiser is an end point or
    a stationary point within h/2 of one. ``domain`` = (c_d, value) restricts the proof to where
    that (Q) quantity is ≥ value along the row (the torque-upper row only has to hold where it
    keeps T ≥ T_min; elsewhere the tension row already excludes every point). Its end points,
    roots of a quadratic in w, become sample points, so each piece is wholly inside or outside.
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


def lines(x: np.ndarray, f: np.ndarray, x_r: np.ndarray, f_r: np.ndarray, upper: bool):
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


def node_rows(node, x_ref: np.ndarray):
    """Proved lines Ÿ ≤ / ≥ p + q ṡ² of every side of a device (``node``: :class:`NodeData` or
    any with its ``s``, ``x_top``, ``delta``, ``sides``, ``boundaries`` and ``where``) around the
    reference ``x_ref`` (K,): arrays p, q of shape (K, 2 × sides) and the sense (+1 upper, −1
    lower) per row."""
    K, delta = node.s.size, node.delta
    w_top = np.sqrt(node.x_top)
    x_r = np.clip(np.nan_to_num(x_ref, nan=0.0), 0.0, node.x_top)
    w_r = np.sqrt(x_r)
    w_s = samples(w_top, w_r)
    sides = node.sides
    P, Q = np.empty((K, 2 * len(sides))), np.empty((K, 2 * len(sides)))
    zeros = np.zeros(K)
    for j, (side, fs, fr) in enumerate(zip(sides, node.boundaries(w_s), node.boundaries(w_r))):
        name, c, bound, sense, domain, rising = side
        q1, q2, split = lines(w_s * w_s, fs, x_r, fr, upper=sense > 0)
        for r, (q, w_a, w_b) in enumerate(((q1, zeros, np.where(split, w_r, w_top)),
                                           (q2, np.where(split, w_r, zeros), w_top))):
            # through the exact boundary point, moved 1e-5 (relative) to the safe side: exactly
            # through it the proof's pad there always fails the first pass (+0.0005 % t_f measured)
            p = fr - q * x_r - sense * NUDGE * (1.0 + np.abs(fr))
            w_row = np.clip(w_s, w_a[:, None], w_b[:, None])  # this row's range, still sorted
            for _ in range(MAX_SHIFTS):
                excess, slope = prove(c, delta, p, q, w_row, bound, sense, domain)
                if rising and np.any(slope <= 0.0):
                    raise PlannerError(f"the linearized {name} row at {node.where(int(np.flatnonzero(slope <= 0.0)[0]))} "
                                       f"reaches accelerations where the torque no longer increases with Ẍ")
                if np.all(excess <= 0.0):
                    break
                # move the intercept to the safe side: down for an upper bound, up for a lower one
                step = 1.25 * excess / np.maximum(slope, 1e-12) + 1e-12 * (1.0 + np.abs(p))
                p = np.where(excess > 0.0, p - sense * step, p)
            else:
                k = int(np.flatnonzero(excess > 0.0)[0])
                raise PlannerError(f"could not prove the linearized {name} row at {node.where(k)} "
                                   f"(excess {excess[k]:.3g})")
            P[:, 2 * j + r], Q[:, 2 * j + r] = p, q
    sense = np.repeat([side.sense for side in sides], 2)
    return P, Q, sense


def stage_rows(node, P: np.ndarray, Q: np.ndarray, sense: np.ndarray):
    """Canonical rows a u + b x + c ≤ 0 of every stage (node k and node k+1 ends), shape (K, 4 ×
    sides), in units of s̈ [1/s²] (``node``: its ``s`` and ``delta``, as :func:`node_rows`)."""
    delta = node.delta
    # sense·(Δu − q x − p)/|Δ| ≤ 0 encodes Ẍ ≤ p + q x (sense +1) or Ẍ ≥ p + q x (sense −1);
    # divided by |Δ| the rows bound s̈ itself: seidel's tolerances are absolute (1e-10), and
    # rows in Ẍ units of a 0.1 mm stroke (a ≈ 1e-4, b ≈ 1e-7) looked parallel to it
    scale = 1.0 / abs(delta)
    a = np.broadcast_to(sense * delta * scale, P.shape)
    b = -sense * Q * scale
    c = -sense * P * scale
    ds = np.diff(node.s)
    a_next, b_next, c_next = a.copy(), b.copy(), c.copy()
    a_next[:-1] = a[1:] + 2.0 * ds[:, None] * b[1:]
    b_next[:-1], c_next[:-1] = b[1:], c[1:]
    return np.hstack([a, a_next]), np.hstack([b, b_next]), np.hstack([c, c_next])


def theta_gridpoints(transition: Transition, intervals: int) -> np.ndarray:
    """toppra gridpoints s_k uniform in the motor angle θ (E2), the two end intervals split
    geometrically _END_SPLITS times; shape (intervals + 1 + 2 _END_SPLITS,).

    X ∝ θ² near zero twist, so a grid uniform in s is far too coarse where the string Jacobian
    J is small (1 mm → 45 mm on 100 uniform intervals: +2.3 % t_f; uniform in θ: +0.9 %).
    Leaving and reaching rest ṡ grows like √t, and the viscous torque can exceed its values at
    both ends of a coarse end interval; the splits leave that to a negligible back-off
    (measured: worst t_f error at N = 400 on 12 moves 0.23 % → 0.14 %).
    """
    return theta_uniform_grid(transition, intervals, _END_SPLITS)
