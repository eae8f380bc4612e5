"""The sampled check's pass over its samples at one duration, compiled with numba where it is installed.

:class:`~.check.SampledCheck` evaluates a path's X-only model terms once (numpy:
:func:`~tsa_topp.model.path_terms`) and then, per candidate duration, the rest of the model, the
three ratios, their extremes and their second differences. In numpy that pass is some thirty
array operations on ~300 samples, each dominated by its call overhead; here it is one loop. The loop
calls the model's own float-level functions (:func:`~tsa_topp.model.motor_rates_of`,
:func:`~tsa_topp.model.tension_of`, :func:`~tsa_topp.model.torque_of`, compiled from tsa_topp/model.py)
in :func:`~tsa_topp.model.motor_state_from`'s order, and forms every ratio, difference and
extreme as the numpy pass does, so the two give the same bits (tests/tsa_topp/online/test_kernel.py
compares them on every sample of hundreds of moves). Without numba (a core install) the numpy pass
runs: slower, the same answers.
"""
from __future__ import annotations

import functools
import importlib.util
import math

import numpy as np

from .. import model

__all__ = ["AVAILABLE", "check_pass"]

#: whether the compiled pass runs (numba installed); False makes :func:`check_pass` give way to numpy
AVAILABLE = importlib.util.find_spec("numba") is not None


@functools.cache
def _compiled():
    """The compiled loop, built on first use (numba is imported then, not with the package; every
    function is cached on disk, so a later process loads it instead of compiling)."""
    import numba

    # error_model="numpy": a division by zero gives inf or NaN, as in the numpy pass, not an exception
    jit = numba.njit(cache=True, nogil=True, error_model="numpy")
    global _rates, _tension, _torque  # the pass reads them as globals: numba then caches it on disk
    _rates, _tension, _torque = jit(model.motor_rates_of), jit(model.tension_of), jit(model.torque_of)
    return jit(_run)


_rates, _tension, _torque = model.motor_rates_of, model.tension_of, model.torque_of


def _run(v, a, J, dJ_dX, dC_dtheta, load, duration, duration2, direction, payload, motor, limits, m, out):
    mass, b_x, f_c = payload
    inertia, b_m, tau_c = motor
    max_torque, max_speed, min_tension = limits
    n = v.size
    tau_hi = tau_lo = spd_hi = ten_lo = 0.0
    i_hi = i_lo = 0
    d2_tau = d2_spd = d2_ten = 0.0
    finite = True
    tp = tc = sp = sc = np_ = nc = 0.0  # the two samples before, per ratio
    for i in range(n):
        Xd, Xdd = v[i] / duration, a[i] / duration2
        theta_dot, theta_ddot = _rates(J[i], dJ_dX[i], Xd, Xdd)
        T = _tension(mass, b_x, f_c, load[i], Xd, Xdd, direction)
        tq = _torque(inertia, b_m, tau_c, theta_dot, theta_ddot, J[i], dC_dtheta[i], T, direction) / max_torque
        sd = direction * theta_dot / max_speed
        te = T / min_tension
        if not (math.isfinite(tq) and math.isfinite(sd) and math.isfinite(te)):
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
        # a window (i − 2, i − 1, i) inside a piece: its centre i − 1 is not a break k (m − 1)
        if i >= 2 and (i - 1) % (m - 1) != 0:
            d2_tau = max(d2_tau, abs(tq - 2.0 * tc + tp))
            d2_spd = max(d2_spd, abs(sd - 2.0 * sc + sp))
            d2_ten = max(d2_ten, abs(te - 2.0 * nc + np_))
        tp, tc, sp, sc, np_, nc = tc, tq, sc, sd, nc, te
    out[0], out[1], out[2], out[3] = tau_hi, tau_lo, spd_hi, ten_lo
    out[4], out[5], out[6] = d2_tau, d2_spd, d2_ten
    return i_hi, i_lo, finite


def check_pass(v: np.ndarray, a: np.ndarray, terms: model.PathTerms, load: np.ndarray, duration: float,
               params, limits, direction: float, samples_per_piece: int):
    """The compiled pass of one duration, or None without numba.

    Parameters
    ----------
    v, a : ndarray, shape (n,) — Ẋ T [m] and Ẍ T² [m] per sample (T the duration)
    terms : PathTerms — :func:`~tsa_topp.model.path_terms` of the samples (arrays, shape (n,))
    load : ndarray, shape (n,) — F_L(X) per sample [N] (terms.load broadcast)
    duration : float — T [s]; params : TSAParams; limits : Limits; direction : float — ±1
    samples_per_piece : int — m, both ends of a piece included

    Returns
    -------
    tuple or None — (extremes, i_hi, i_lo, finite): extremes ndarray (7,) = largest τ/τ_n, smallest
    τ/τ_n, largest sgn(Δ) θ̇/θ̇_n, smallest T/T_min, then the largest |second difference| of each
    ratio over the windows inside a piece; i_hi / i_lo the first sample of the largest / smallest
    τ; finite False where any ratio is not finite (then the extremes are not numpy's: the caller
    runs the numpy pass)
    """
    if not AVAILABLE:
        return None
    out = np.empty(7)
    p = params
    i_hi, i_lo, finite = _compiled()(v, a, terms.J, terms.dJ_dX, terms.dC_dtheta, load, duration, duration**2, direction,
                              (p.mass, p.payload_viscous, p.payload_coulomb), (p.inertia, p.motor_viscous, p.motor_coulomb),
                              (limits.max_torque, limits.max_speed, limits.min_tension), samples_per_piece, out)
    return out, i_hi, i_lo, finite
