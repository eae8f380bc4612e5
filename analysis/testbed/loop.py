r"""The 1 kHz closed loop, compiled (numba), over many lanes side by side, for any number of sides.

One lane is one tracked run: its own plant constants, sensor noise, initial state, estimator state
and feedforward; lanes of one call share the device (its number of sides N: 1 for the single TSA,
2 for the pair), the estimator's tables, the gains and the record length. The loop is sequential
in time and independent across lanes, so R realizations cost about one run's interpretation
overhead plus R times the arithmetic (:func:`run`). The firmware's estimators are here as the
per-sample functions :func:`kalman_correct`, :func:`kalman_predict` (:mod:`.kalman`) and
:func:`filter_step` (:mod:`.estimators`); their Python classes call these same functions, so there
is one implementation of each.

The sample, as :mod:`.simulate` states it: read (noise, then floor quantization) each motor encoder
and the load's encoder, estimate, E17 on every side (X̂_j = X⁰ + e_j ρ ŷ, E20), (one sample of
delay,) predict, integrate the plant over the period.
"""
from __future__ import annotations

import math

import numpy as np

from tsa_topp import model

from .compiled import njit
from .physics import SIDES, derivative, step, strings

__all__ = ["ESTIMATE_SIZE", "KALMAN", "LINEAR", "REFERENCE_GAINS", "TABLE_GAINS", "LOAD_ROW", "SIDE_ROW",
           "row_size", "side_column", "STATUS", "kalman_correct", "kalman_predict", "filter_step", "run"]

#: Length of an estimator's state vector (Kalman with n states: ξ in [0:n], the last x̂ in [n:2n];
#: linear filters of the single device: the θ filter in [0:6], the X filter in [6:12]).
ESTIMATE_SIZE = 18
#: Estimator kinds of the kernel.
KALMAN, LINEAR = 0, 1
#: Gain kinds: the reference E17 gains through J(X̂) (:class:`~.controller.ReferenceGains`), or a
#: table over X interpolated linearly (:class:`~.controller.ScheduledGains`).
REFERENCE_GAINS, TABLE_GAINS = 0, 1
#: Columns of a lane's record: the load's, then :data:`SIDE_ROW` for each side j at 3 + 13 j.
LOAD_ROW = dict(y=0, yd=1, y_meas=2)
SIDE_ROW = dict(theta=0, omega=1, theta_meas=2, theta_est=3, omega_est=4, X_est=5, V_est=6, command=7, torque=8,
                tension_min=9, tension_max=10, slack_time=11, tension=12)
#: Lane statuses of :func:`run`.
STATUS = {0: "ok", 1: "the string twisted beyond its length", 2: "a non-finite plant state",
          3: "the estimator's model twisted the string beyond its length"}


def row_size(sides: int) -> int:
    """Columns of a record of ``sides`` sides."""
    return len(LOAD_ROW) + len(SIDE_ROW) * sides


def side_column(name: str, side: int) -> int:
    """The record's column of :data:`SIDE_ROW` entry ``name`` of side ``side`` (0, 1, …)."""
    return len(LOAD_ROW) + SIDE_ROW[name] + len(SIDE_ROW) * side


_jacobian = njit(cache=True, nogil=True)(model.jacobian_of)


@njit(cache=True, nogil=True)
def _weights(xs, X):
    i = np.searchsorted(xs, X, side="right") - 1
    i = min(max(i, 0), xs.size - 2)
    w = (X - xs[i]) / (xs[i + 1] - xs[i])
    return i, min(max(w, 0.0), 1.0)


@njit(cache=True, nogil=True)
def kalman_correct(xs, Mt, n, half, xi, meas, xh):
    """x̂ = ξ + M(ξ_y)(y + q/2 − C ξ) into ``xh``, readings ``meas`` (N + 1,) of the states 0, 2, …, 2N
    (each motor angle, then the load); M interpolated over ``xs`` in ξ_y (shapes (m,), (m, n, N + 1))."""
    nr = meas.size
    yi = 2 * (nr - 1)
    i, w = _weights(xs, xi[yi])
    v = 1.0 - w
    for j in range(n):
        acc = xi[j]
        for c in range(nr):
            acc += (v * Mt[i, j, c] + w * Mt[i + 1, j, c]) * (meas[c] + half[c] - xi[2 * c])
        xh[j] = acc


@njit(cache=True, nogil=True)
def kalman_predict(xs, Gt, n, scd, lcd, xh, torques, xi, u, f):
    """ξ⁺ = x̂ + Γ(ŷ) f(x̂, sat(w)) into ``xi`` with the frictionless design plant (``scd`` (N, SC),
    ``lcd``), the disturbance estimates (one per side and the load, after the 2N + 2 states) added;
    ``u`` (N,), ``f`` (2N + 2,) are working space; False where that model has no valid string state."""
    ns = torques.size
    m = 2 * ns + 2
    for j in range(ns):
        sat = scd[j, 11]
        u[j] = max(-sat, min(sat, torques[j]))
    if not derivative(scd, lcd, ns, xh, u, f):
        return False
    if n > m:
        for j in range(ns):
            f[2 * j + 1] += xh[m + j] * (1.0 / scd[j, 10])
        f[m - 1] += xh[m + ns] * (1.0 / lcd[0])
    i, w = _weights(xs, xh[m - 2])
    v = 1.0 - w
    for j in range(n):
        acc = 0.0
        for c in range(m):
            acc += (v * Gt[i, j, c] + w * Gt[i + 1, j, c]) * f[c]
        xi[j] = xh[j] + acc
    return True


@njit(cache=True, nogil=True)
def filter_step(A, B, C, D, x, y):
    """One sample of x⁺ = A x + B y, v̂ = C x + D y (a velocity filter, state ``x`` updated in place)."""
    ne = B.size
    v = D * y
    for i in range(ne):
        v += C[i] * x[i]
    tmp = np.empty(ne)
    for i in range(ne):
        acc = 0.0
        for j in range(ne):
            acc += A[i, j] * x[j]
        tmp[i] = B[i] * y + acc
    for i in range(ne):
        x[i] = tmp[i]
    return v


@njit(cache=True, nogil=True)
def _quantize(x, q):
    return math.floor(x / q) * q if q > 0.0 else x


@njit(cache=True, nogil=True)
def run(period, delay, refs, ff_prev0, w0, noise, q_theta, q_y, scs, lcs, substeps, state, est_kind, est, xs, Mt,
        Gt, nk, half, scd, lcd, FA, FB, FC, FD, gain_kind, gc, gxs, gK, gfac, rows, out_cmd, status):
    """Run every lane over its record (see the module docstring).

    Shapes (lanes ℓ, sides N, samples n): refs (ℓ, N, 5, n) — θ*, θ̇*, X*, Ẋ*, τ* per side;
    ff_prev0, w0 (ℓ, N) — the feedforward before t = 0 and the torques held over the first period;
    noise (ℓ, N + 1, n) — position noise of each motor encoder and the load's [rad], [m or rad];
    scs (ℓ, N, SC.SIZE), lcs (ℓ, LC.SIZE) — plant constants; state (ℓ, 2N + 2) — plant state,
    updated to the final state; est (ℓ, ESTIMATE_SIZE) — estimator state, updated; Kalman tables xs
    (m,), Mt (m, nk, N + 1), Gt (m, nk, 2N + 2), half (N + 1,), scd (N, SC.SIZE), lcd (LC.SIZE,);
    linear filter (N = 1 only) FA (ne, ne), FB, FC (ne,), FD; gains gc (N, 8) or the table gxs (g,),
    gK (g, 5); gfac (ℓ,) — a factor on every gain; rows (ℓ, n, :func:`row_size` (N)) — the records
    (:data:`LOAD_ROW`, :data:`SIDE_ROW`); out_cmd (ℓ, N) — the last commands; status (ℓ,) —
    :data:`STATUS`.
    """
    lanes, ns, n = refs.shape[0], refs.shape[1], refs.shape[3]
    yi = 2 * ns
    xh = np.zeros(ESTIMATE_SIZE)
    g = np.zeros(5)
    meas = np.zeros(ns + 1)
    T = np.zeros(ns)
    R = np.zeros(ns)
    stats = np.zeros((ns, 4))
    v = np.zeros(ns)
    w = np.zeros(ns)
    ff_prev = np.zeros(ns)
    est_e = np.zeros(ns + 1)
    u_sat = np.zeros(ns)
    f_sc = np.zeros(2 * ns + 2)
    for ln in range(lanes):
        sc, lc, s, e = scs[ln], lcs[ln], state[ln], est[ln]
        if not strings(sc, lc, ns, s, T, R):
            status[ln] = 1
            continue
        for j in range(ns):
            w[j] = w0[ln, j]
            ff_prev[j] = ff_prev0[ln, j]
            v[j] = w[j]
        for k in range(n):
            for c in range(ns + 1):
                meas[c] = _quantize(s[2 * c] + noise[ln, c, k], q_theta if c < ns else q_y)
            if est_kind == KALMAN:
                kalman_correct(xs, Mt, nk, half, e, meas, xh)
                for c in range(ns):
                    est_e[c] = xh[2 * c + 1]
                y_e, yd_e = xh[yi], xh[yi + 1]
            else:
                est_e[0] = filter_step(FA, FB, FC, FD, e[0:6], meas[0])
                y_e, yd_e = meas[1], filter_step(FA, FB, FC, FD, e[6:12], meas[1])
            row = rows[ln, k]
            row[0], row[1], row[2] = s[yi], s[yi + 1], meas[ns]
            f = gfac[ln]
            for j in range(ns):
                sg = SIDES[j] * lc[8]
                x_e, v_e = lc[9] + sg * y_e, sg * yd_e
                th_e = xh[2 * j] if est_kind == KALMAN else meas[j]
                om_e = est_e[j]
                if gain_kind == REFERENCE_GAINS:
                    J = _jacobian(gc[j, 6], gc[j, 7], max(x_e, 1e-6))
                    g[0], g[1], g[2], g[3], g[4] = gc[j, 0], gc[j, 1], gc[j, 2] * J * gc[j, 3], gc[j, 4] * J * gc[j, 5], 0.0
                else:
                    i, wt = _weights(gxs, x_e)
                    for c in range(5):
                        g[c] = (1.0 - wt) * gK[i, c] + wt * gK[i + 1, c]
                v[j] = (refs[ln, j, 4, k] + f * g[0] * (refs[ln, j, 0, k] - th_e) + f * g[1] * (refs[ln, j, 1, k] - om_e)
                        + f * g[2] * (refs[ln, j, 2, k] - x_e) + f * g[3] * (refs[ln, j, 3, k] - v_e)
                        + f * g[4] * (ff_prev[j] - w[j]))
                o = 3 + 13 * j
                row[o], row[o + 1], row[o + 2], row[o + 3], row[o + 4] = s[2 * j], s[2 * j + 1], meas[j], th_e, om_e
                row[o + 5], row[o + 6], row[o + 7], row[o + 12] = x_e, v_e, v[j], T[j]
            if delay == 0:
                for j in range(ns):
                    w[j] = v[j]
            if est_kind == KALMAN:
                if not kalman_predict(xs, Gt, nk, scd, lcd, xh, w, e, u_sat, f_sc):
                    status[ln] = 3
                    break
            st = step(sc, lc, ns, substeps, s, T, R, w, period, stats)
            for j in range(ns):
                o = 3 + 13 * j
                row[o + 8], row[o + 9], row[o + 10], row[o + 11] = stats[j, 3], stats[j, 0], stats[j, 1], stats[j, 2]
            if st != 0:
                status[ln] = st
                break
            for j in range(ns):
                w[j] = v[j]
                ff_prev[j] = refs[ln, j, 4, k]
        for j in range(ns):
            out_cmd[ln, j] = v[j]
        if est_kind == KALMAN:     # keep the last correction beside ξ (the disturbance estimates)
            for j in range(nk):
                e[nk + j] = xh[j]
