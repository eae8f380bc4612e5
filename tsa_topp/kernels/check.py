"""The online planner's sampled check, compiled (:class:`tsa_topp.online.SampledCheck`): its
samples and path terms (:func:`check_samples`), its pass at one duration (:func:`check_pass`) and
the rest-to-rest errors (:func:`rest_errors`).
"""
from __future__ import annotations

import numpy as np

from .floats import constants, jit, maximum, minimum, motor_from, path

__all__ = ["check_samples", "check_pass", "rest_errors"]


@jit
def check_samples(coeffs, start, delta, sig, K, X, v, a, theta, J, dJ, dC, load):
    """The online check's samples (:class:`tsa_topp.online.SampledCheck`) and their path terms:
    X, Ẋ T, Ẍ T² at the m points ``sig`` of each cubic piece (coeffs (4, N), σ-local), a piece's
    first the previous piece's last (taken from the earlier piece), N (m − 1) + 1 in all, then
    :func:`path` at each X; the numpy path's expressions in its order."""
    N, m = coeffs.shape[1], sig.size
    i = 0
    for kk in range(N):
        c3, c2, c1, c0 = coeffs[0, kk], coeffs[1, kk], coeffs[2, kk], coeffs[3, kk]
        for j in range(0 if kk == 0 else 1, m):
            u = sig[j]
            X[i] = start + delta * (((c3 * u + c2) * u + c1) * u + c0)
            v[i] = delta * ((3.0 * c3 * u + 2.0 * c2) * u + c1)
            a[i] = delta * (6.0 * c3 * u + 2.0 * c2)
            i += 1
    k = constants(K)
    for i in range(X.size):
        theta[i], J[i], dJ[i], dC[i], load[i] = path(X[i], k)


@jit
def check_pass(v, a, J, dJ, dC, load, duration, duration2, direction, K, limits, m, out):
    """The online check at one duration: the rest of the model at every sample, the three ratios
    (τ/τ_n, sgn(Δ) θ̇/θ̇_n, T/T_min), their extremes (the first largest and smallest τ) and the
    largest |second difference| of each over the windows inside a piece (centre not a break
    k (m − 1)), as the numpy pass forms them. out[:7] = the extremes and differences; returns
    (first sample of the largest τ, of the smallest τ, every ratio finite)."""
    k = constants(K)
    max_torque, max_speed, min_tension = limits[0], limits[1], limits[2]
    tau_hi = tau_lo = spd_hi = ten_lo = 0.0
    i_hi = i_lo = 0
    d2_tau = d2_spd = d2_ten = 0.0
    finite = True
    tp = tc = sp = sc = np_ = nc = 0.0  # the two samples before, per ratio
    for i in range(v.size):
        theta_dot, _, T, tq = motor_from(J[i], dJ[i], dC[i], load[i], v[i] / duration, a[i] / duration2, k)
        tq = tq / max_torque
        sd = direction * theta_dot / max_speed
        te = T / min_tension
        if not (np.isfinite(tq) and np.isfinite(sd) and np.isfinite(te)):
            finite = False
        if i == 0:
            tau_hi = tau_lo = tq
            spd_hi = sd
            ten_lo = te
        else:
            if tq > tau_hi:
                tau_hi, i_hi = tq, i
            if tq < tau_lo:
                tau_lo, i_lo = tq, i
            spd_hi = max(spd_hi, sd)
            ten_lo = min(ten_lo, te)
        if i >= 2 and (i - 1) % (m - 1) != 0:
            d2_tau = max(d2_tau, abs(tq - 2.0 * tc + tp))
            d2_spd = max(d2_spd, abs(sd - 2.0 * sc + sp))
            d2_ten = max(d2_ten, abs(te - 2.0 * nc + np_))
        tp, tc, sp, sc, np_, nc = tc, tq, sc, sd, nc, te
    out[0], out[1], out[2], out[3] = tau_hi, tau_lo, spd_hi, ten_lo
    out[4], out[5], out[6] = d2_tau, d2_spd, d2_ten
    return i_hi, i_lo, finite


@jit
def rest_errors(coeffs, delta, duration, out):
    """The seven errors of :func:`tsa_topp.online.check.rest_to_rest_problems` for one time-scaling
    (coeffs (4, N), σ-local), in its order (start and goal position, start and goal velocity, the
    position and velocity jumps across the breaks, the reversal), with its arithmetic and numpy's
    NaN rules (np.minimum / np.maximum, a reduction propagating NaN)."""
    N = coeffs.shape[1]
    h = 1.0 / N
    pos = abs(delta)
    vel = pos / duration
    s_jump = v_jump = 0.0
    v_min = s1 = v1 = 0.0
    for k in range(N):
        a, b, c, d = coeffs[0, k], coeffs[1, k], coeffs[2, k], coeffs[3, k]
        if k > 0:
            s_jump = maximum(s_jump, abs(s1 - d))
            v_jump = maximum(v_jump, abs(v1 - c))
        s1 = ((a * h + b) * h + c) * h + d
        v1 = (3.0 * a * h + 2.0 * b) * h + c
        vertex = -b / (3.0 * a)
        inner = c - b * b / (3.0 * a) if (a > 0.0 and vertex > 0.0 and vertex < h) else np.inf
        vm = minimum(minimum(c, v1), inner)
        v_min = vm if k == 0 else minimum(v_min, vm)
    out[0] = pos * abs(coeffs[3, 0])
    out[1] = pos * abs(s1 - 1.0)
    out[2] = vel * abs(coeffs[2, 0])
    out[3] = vel * abs(v1)
    out[4] = pos * s_jump
    out[5] = vel * v_jump
    out[6] = -vel * v_min
