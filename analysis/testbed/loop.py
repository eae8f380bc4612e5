r"""The 1 kHz closed loop, compiled (numba), over many lanes side by side.

One lane is one tracked run: its own plant constants, sensor noise, initial state, estimator state
and feedforward; lanes of one call share the estimator's tables, the gains and the record length.
The loop is sequential in time and independent across lanes, so R realizations cost about one
run's interpretation overhead plus R times the arithmetic (:func:`run`). The firmware's two
estimators are here as the per-sample functions :func:`kalman_correct`, :func:`kalman_predict`
(:mod:`.kalman`) and :func:`filter_step` (:mod:`.estimators`); their Python classes call these same
functions, so there is one implementation of each.

The sample, as :mod:`.simulate` states it: read (noise, then floor quantization), estimate, E17,
(one sample of delay,) predict, integrate the plant over the period.
"""
from __future__ import annotations

import math

import numpy as np
from .compiled import njit

from .physics import step, string

__all__ = ["ESTIMATE_SIZE", "KALMAN", "LINEAR", "REFERENCE_GAINS", "TABLE_GAINS", "ROW", "STATUS",
           "kalman_correct", "kalman_predict", "filter_step", "run"]

#: Length of an estimator's state vector (Kalman: ξ in [0:n], the last x̂ in [6:6+n]; linear
#: filters: the θ filter in [0:6], the X filter in [6:12]).
ESTIMATE_SIZE = 12
#: Estimator kinds of the kernel.
KALMAN, LINEAR = 0, 1
#: Gain kinds: the reference E17 gains through J(X̂) (:class:`~.controller.ReferenceGains`), or a
#: table over X interpolated linearly (:class:`~.controller.ScheduledGains`).
REFERENCE_GAINS, TABLE_GAINS = 0, 1
#: Columns of a lane's record.
ROW = dict(X=0, V=1, theta=2, omega=3, X_meas=4, theta_meas=5, V_est=6, omega_est=7, command=8, torque=9,
           tension_min=10, tension_max=11, slack_time=12, tension=13, X_est=14, theta_est=15)
#: Lane statuses of :func:`run`.
STATUS = {0: "ok", 1: "the string twisted beyond its length", 2: "a non-finite plant state",
          3: "the estimator's model twisted the string beyond its length"}


@njit(cache=True, nogil=True)
def _weights(xs, X):
    i = np.searchsorted(xs, X, side="right") - 1
    i = min(max(i, 0), xs.size - 2)
    w = (X - xs[i]) / (xs[i + 1] - xs[i])
    return i, min(max(w, 0.0), 1.0)


@njit(cache=True, nogil=True)
def kalman_correct(xs, Mt, n, half, xi, theta_m, X_m, xh):
    """x̂ = ξ + M(ξ_X)(y + q/2 − C ξ) into ``xh``; M interpolated over ``xs`` (shapes (m,), (m, n, 2))."""
    r0 = theta_m + half[0] - xi[0]
    r1 = X_m + half[1] - xi[2]
    i, w = _weights(xs, xi[2])
    v = 1.0 - w
    for j in range(n):
        xh[j] = xi[j] + (v * Mt[i, j, 0] + w * Mt[i + 1, j, 0]) * r0 + (v * Mt[i, j, 1] + w * Mt[i + 1, j, 1]) * r1


@njit(cache=True, nogil=True)
def kalman_predict(xs, Gt, n, pcd, xh, torque, xi):
    """ξ⁺ = x̂ + Γ(X̂) f(x̂, sat(w)) into ``xi`` with the frictionless design plant ``pcd``; False
    where that model has no valid string state."""
    sat = pcd[15]
    u = max(-sat, min(sat, torque))
    T, _, R, ok = string(pcd, xh[0], xh[2], xh[1], xh[3])
    if not ok:
        return False
    a_th = (u - pcd[7] * xh[1] - R) / pcd[12]
    a_x = (T - pcd[14] - pcd[8] * xh[3]) / pcd[13]
    if n == 6:
        a_th += xh[4] * (1.0 / pcd[12])
        a_x += xh[5] * (1.0 / pcd[13])
    f0, f1, f2, f3 = xh[1], a_th, xh[3], a_x
    i, w = _weights(xs, xh[2])
    v = 1.0 - w
    for j in range(n):
        acc = 0.0
        acc += (v * Gt[i, j, 0] + w * Gt[i + 1, j, 0]) * f0
        acc += (v * Gt[i, j, 1] + w * Gt[i + 1, j, 1]) * f1
        acc += (v * Gt[i, j, 2] + w * Gt[i + 1, j, 2]) * f2
        acc += (v * Gt[i, j, 3] + w * Gt[i + 1, j, 3]) * f3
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
def run(period, delay, refs, ff_prev0, w0, noise, q_theta, q_X, pcs, substeps, state, est_kind, est, xs, Mt, Gt,
        nk, half, pcd, FA, FB, FC, FD, gain_kind, gc, gxs, gK, gfac, rows, out_cmd, status):
    """Run every lane over its record (see the module docstring).

    Shapes (lanes ℓ, samples n): refs (ℓ, 5, n) — θ*, θ̇*, X*, Ẋ*, τ*; ff_prev0, w0 (ℓ,) — the
    feedforward before t = 0 and the torque held over the first period; noise (ℓ, 2, n) — position
    noise of the two encoders [rad], [m]; pcs (ℓ, PC.SIZE) — plant constants; state (ℓ, 4) — plant
    state, updated to the final state; est (ℓ, ESTIMATE_SIZE) — estimator state, updated; Kalman
    tables xs (m,), Mt (m, nk, 2), Gt (m, nk, 4), half (2,), pcd (PC.SIZE,); linear filter FA (ne,
    ne), FB, FC (ne,), FD; gains gc (8,) or the table gxs (g,), gK (g, 5); gfac (ℓ,) — a factor on
    every gain; rows (ℓ, n, 16) — the records (:data:`ROW`); out_cmd (ℓ,) — the last command;
    status (ℓ,) — :data:`STATUS`.
    """
    lanes, n = refs.shape[0], refs.shape[2]
    xh = np.zeros(ESTIMATE_SIZE)
    g = np.zeros(5)
    for ln in range(lanes):
        pc = pcs[ln]
        s = state[ln]
        e = est[ln]
        xth = e[0:6]
        xxx = e[6:12]
        T, _, R, ok = string(pc, s[0], s[2], s[1], s[3])
        if not ok:
            status[ln] = 1
            continue
        w = w0[ln]
        ff_prev = ff_prev0[ln]
        v = w
        for k in range(n):
            th_m = _quantize(s[0] + noise[ln, 0, k], q_theta)
            x_m = _quantize(s[2] + noise[ln, 1, k], q_X)
            if est_kind == KALMAN:
                kalman_correct(xs, Mt, nk, half, e, th_m, x_m, xh)
                th_e, om_e, x_e, v_e = xh[0], xh[1], xh[2], xh[3]
            else:
                th_e, x_e = th_m, x_m
                om_e = filter_step(FA, FB, FC, FD, xth, th_m)
                v_e = filter_step(FA, FB, FC, FD, xxx, x_m)
            if gain_kind == REFERENCE_GAINS:
                Xc = max(x_e, 1e-6)
                J = gc[7] * math.sqrt(Xc * (2.0 * gc[6] - Xc)) / (gc[6] - Xc)
                g[0], g[1], g[2], g[3], g[4] = gc[0], gc[1], gc[2] * J * gc[3], gc[4] * J * gc[5], 0.0
            else:
                i, wt = _weights(gxs, x_e)
                for j in range(5):
                    g[j] = (1.0 - wt) * gK[i, j] + wt * gK[i + 1, j]
            f = gfac[ln]
            v = (refs[ln, 4, k] + f * g[0] * (refs[ln, 0, k] - th_e) + f * g[1] * (refs[ln, 1, k] - om_e)
                 + f * g[2] * (refs[ln, 2, k] - x_e) + f * g[3] * (refs[ln, 3, k] - v_e) + f * g[4] * (ff_prev - w))
            row = rows[ln, k]
            row[0], row[1], row[2], row[3] = s[2], s[3], s[0], s[1]
            row[4], row[5], row[6], row[7], row[8] = x_m, th_m, v_e, om_e, v
            row[14], row[15] = x_e, th_e
            if delay == 0:
                w = v
            if est_kind == KALMAN:
                if not kalman_predict(xs, Gt, nk, pcd, xh, w, e):
                    status[ln] = 3
                    break
            t_start = T
            T, R, tmin, tmax, slack, u_sat, st = step(pc, substeps, s, T, R, w, period)
            row[9], row[10], row[11], row[12], row[13] = u_sat, tmin, tmax, slack, t_start
            if st != 0:
                status[ln] = st
                break
            w = v
            ff_prev = refs[ln, 4, k]
        out_cmd[ln] = v
        if est_kind == KALMAN:     # keep the last correction beside ξ (the disturbance estimates)
            for j in range(nk):
                e[6 + j] = xh[j]
