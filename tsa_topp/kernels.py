"""The compiled kernels of :mod:`tsa_topp.compiled` (imports numba: reach them through that module,
which falls back to the numpy paths without numba): :func:`dense_scan`, the verifier's pass over
its dense samples; :func:`sdd_end`, one end of the phase plane's s̈ interval at every node; and
:func:`fold_sweep`, one sweep of its reachability fold.

:func:`dense_scan` takes the pieces :data:`CHUNK` at a time, and one row of samples (sample j of
each piece) at a time: one loop over the pieces computes the row (their times, the four Horner
evaluations, the model: :func:`sample_row`), further loops fold it into each piece's running
reductions (:func:`extremes`). These loops have no branch (selects only) and index one buffer
per loop at offsets the compiler knows, so that LLVM vectorizes them across the pieces; the
model's nine divisions and square root per sample bound the first. It is compiled once per
degree of the pieces (X's coefficients come as a tuple of rows), so that the Horner loops unroll.

Module-level functions, so that numba's on-disk cache finds them again in the next process (a
closure's cache entry does not match across processes).
"""
from __future__ import annotations

import math
from math import sqrt

import numba
import numpy as np
from numba.extending import overload, register_jitable

from . import model

__all__ = ["dense_scan", "samples", "sample_row", "load_chunk", "load_rows", "layout", "derive", "coefficient", "buffers", "any_nan", "extreme", "chain", "first_worst", "horner_at", "motion_end", "CHUNK", "constants", "path", "motor_from", "motor", "check_samples", "check_pass", "rest_errors", "torque_quadratic", "quadratic_coefficients", "extremes", "horner", "maximum", "minimum", "sdd_end", "fold_sweep"]

#: numpy's semantics: x/0 is ±inf or NaN (not ZeroDivisionError); no fastmath: IEEE operations in
#: the order written, no fused multiply-add
jit = numba.njit(cache=True, nogil=True, error_model="numpy")


# The model's float-level functions, callable from compiled code as they are written in
# tsa_topp/model.py (one registration for every compiled caller: these kernels and the simulated
# testbed's plant): model.sqrt dispatches between numpy and CasADi in Python, here it is math.sqrt.
@overload(model.sqrt)
def _sqrt_on_floats(x):  # noqa: ANN001 - numba compares this signature with the model's: no annotations
    return lambda x: math.sqrt(x)


for _f in (model.helix_on, model.jacobian_on, model.jacobian_dx_on, model.compliance_dtheta_on):
    register_jitable(_f)


@jit
def maximum(a, b):
    """np.maximum(a, b): NaN if either is NaN, ``b`` on a tie (numpy's order: −0 and +0 as numpy)."""
    if a != a or b != b:
        return a + b
    return a if a > b else b


@jit
def minimum(a, b):
    """np.minimum(a, b), as :func:`maximum`."""
    if a != a or b != b:
        return a + b
    return a if a < b else b


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def constants(K):
    """The model constants (:func:`tsa_topp.compiled.model_constants`) as a tuple: values, not an
    array the compiler must reload after every store."""
    return (K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8], K[9], K[10], K[11], K[12], K[13], K[14], K[15],
            K[16], K[17], K[18])


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def path(x, k):
    """(θ, J, dJ/dX, ∂C/∂θ, F_L) of :func:`tsa_topp.model.path_terms` at one contraction, on
    :func:`constants`: the model's own float-level functions (E1, E3, E5, E9) in its order."""
    L, r, L2x, rL2, cL2, cr2, c2L2, cL3, kr, ka, kL, load0, XL = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], \
        k[8], k[9], k[10], k[11], k[12]
    twist, axial = model.helix_on(L, L2x, x)
    theta = twist / r
    J = model.jacobian_on(r, twist, axial)
    dJ = model.jacobian_dx_on(rL2, twist, axial)
    dC = model.compliance_dtheta_on(cL2, cr2, c2L2, cL3, r, kr, ka, theta)
    load = load0 + kL * (x - XL) if kL != 0.0 else load0
    return theta, J, dJ, dC, load


#: the rest of the model, compiled from tsa_topp/model.py itself (its float-level E6–E8)
rates, tension, torque = jit(model.motor_rates_of), jit(model.tension_of), jit(model.torque_of)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def motor_from(J, dJ, dC, load, xd, xdd, k):
    """(θ̇, θ̈, T, τ) of :func:`tsa_topp.model.motor_state_from` on a contraction's path terms; the
    Coulomb terms come times the friction sign in :func:`constants` (so the sign here is 1.0)."""
    mass, bX, Fcd, inertia, bth, tcd = k[13], k[14], k[15], k[16], k[17], k[18]
    theta_dot, theta_ddot = rates(J, dJ, xd, xdd)
    T = tension(mass, bX, Fcd, load, xd, xdd, 1.0)
    return theta_dot, theta_ddot, T, torque(inertia, bth, tcd, theta_dot, theta_ddot, J, dC, T, 1.0)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def motor(x, xd, xdd, k):
    """(θ, θ̇, θ̈, T, τ) of :func:`tsa_topp.model.motor_state` at one state, on :func:`constants`:
    model.path_terms and model.motor_state_from in their order of operations."""
    theta, J, dJ, dC, load = path(x, k)
    theta_dot, theta_ddot, T, tau = motor_from(J, dJ, dC, load, xd, xdd, k)
    return theta, theta_dot, theta_ddot, T, tau


#: Pieces per pass of :func:`dense_scan` inside a block (512 ran faster than 128 and 256). Every
#: buffer of a pass holds its rows CHUNK apart in one array: offsets the compiler knows, so that a
#: loop over the pieces needs one runtime alias check per array, not one per row (LLVM does not
#: vectorize a loop that needs more than 8).
CHUNK = 512


@numba.njit(cache=True, nogil=True, inline="always")
def layout(c0):
    """Where a chunk's buffer (:func:`load_chunk`) holds the coefficients of X, Ẋ, Ẍ and X⃛: their
    first rows and numbers of rows (a0, n0, a1, n1, a2, n2, a3, n3), from X's rows ``c0`` (a tuple:
    its length, so all of these, is known to the compiler). A derivative has one row fewer, a
    constant's is one row of zeros, as the verifier derives them."""
    n0 = len(c0)
    n1 = n0 - 1 if n0 > 1 else 1
    n2 = n1 - 1 if n1 > 1 else 1
    n3 = n2 - 1 if n2 > 1 else 1
    return 0, n0, n0, n1, n0 + n1, n2, n0 + n1 + n2, n3


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def load_rows(rows, at, first, w, cb):
    """Pieces first … first + w − 1 of the rows ``rows`` (a tuple of rows) into cb's rows
    at, at + 1, …"""
    for r in range(len(rows)):
        src, o = rows[r][first:first + w], (at + r) * CHUNK
        for kk in range(w):  # indices ≥ 0 the compiler knows: no negative-index wraparound
            cb[o + kk] = src[kk]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def derive(cb, src, n, dst, w):
    """The derivative of the polynomials in cb's rows src … src + n − 1 into its rows dst, …: row
    r times its power (n − 1 − r, a float), as the verifier derives them; a constant's is one row
    of zeros."""
    if n == 1:
        for kk in range(w):
            cb[dst * CHUNK + kk] = 0.0
    for r in range(n - 1):
        power, o, i = float(n - 1 - r), (dst + r) * CHUNK, (src + r) * CHUNK
        for kk in range(w):
            cb[o + kk] = cb[i + kk] * power


@jit
def load_chunk(c0, breaks, first, w, cb):
    """Pieces first … first + w − 1 (w ≤ CHUNK) into cb (rows :data:`CHUNK` apart, :func:`layout`):
    the rows of X's coefficients (c0, a tuple of rows, highest power first), those of Ẋ, Ẍ, X⃛
    derived from them, then the pieces' starts and ends [s]."""
    _, n0, a1, n1, a2, n2, a3, n3 = layout(c0)
    load_rows(c0, 0, first, w, cb)
    derive(cb, 0, n0, a1, w)
    derive(cb, a1, n1, a2, w)
    derive(cb, a2, n2, a3, w)
    load_rows((breaks[:-1], breaks[1:]), a3 + n3, first, w, cb)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def horner(cb, at, n, kk, tau):
    """Σ_r cb[(at + r) CHUNK + kk] τ^(n−1−r), as numpy's broadcast Horner on the rows computes it;
    ``n`` is known to the compiler (:func:`layout`), so that the loop unrolls."""
    acc = cb[at * CHUNK + kk]
    for r in range(1, n):
        acc = acc * tau + cb[(at + r) * CHUNK + kk]
    return acc


@jit
def sample_row(c0, cb, fj, w, k, Q):
    """Sample ``fj`` (0 … 1) of the chunk's pieces kk < w (cb: :func:`load_chunk`; c0 gives only
    the degree): its time as the numpy path's t = min(start + fj (end − start), end) (t when NaN),
    τ = t − start, X, Ẋ, Ẍ, X⃛ and :func:`motor` there into Q[r CHUNK + kk] (r: θ, θ̇, θ̈, T, τ, X,
    Ẋ, X⃛). One loop over the pieces with no branch (selects only): it vectorizes across them."""
    _, n0, a1, n1, a2, n2, a3, n3 = layout(c0)
    a4 = a3 + n3
    # kk < CHUNK: the compiler then knows every index below is ≥ 0 (no negative-index wraparound,
    # which would turn a row's contiguous load into a gather)
    for kk in range(min(w, CHUNK)):
        start, end = cb[a4 * CHUNK + kk], cb[(a4 + 1) * CHUNK + kk]
        t = start + fj * (end - start)
        tau = (end if t > end else t) - start
        X, xd = horner(cb, 0, n0, kk, tau), horner(cb, a1, n1, kk, tau)
        xdd, xddd = horner(cb, a2, n2, kk, tau), horner(cb, a3, n3, kk, tau)
        theta, theta_dot, theta_ddot, T, torque = motor(X, xd, xdd, k)
        Q[kk], Q[CHUNK + kk], Q[2 * CHUNK + kk], Q[3 * CHUNK + kk] = theta, theta_dot, theta_ddot, T
        Q[4 * CHUNK + kk], Q[5 * CHUNK + kk], Q[6 * CHUNK + kk], Q[7 * CHUNK + kk] = torque, X, xd, xddd


@numba.njit(cache=True, nogil=True, inline="always")
def buffers(c0):
    """cb and Q of :func:`sample_row`."""
    _, n0, _, n1, _, n2, _, n3 = layout(c0)
    return np.empty((n0 + n1 + n2 + n3 + 2) * CHUNK), np.empty(8 * CHUNK)


@jit
def samples(c0, breaks, frac, K, S):
    """Every sample of every piece into S[r, j, piece] (sample j; the rows r of
    :func:`sample_row`), as :func:`dense_scan` computes them, chunk by chunk."""
    k, n = constants(K), breaks.size - 1
    cb, Q = buffers(c0)
    for first in range(0, n, CHUNK):
        w = min(first + CHUNK, n) - first
        load_chunk(c0, breaks, first, w, cb)
        for j in range(frac.size):
            sample_row(c0, cb, frac[j], w, k, Q)
            for r in range(8):
                for kk in range(w):
                    S[r, j, first + kk] = Q[r * CHUNK + kk]


@jit
def extremes(Q, at, up, j, w, st):
    """Sample j (0, 1, … in turn) of the chunk's pieces kk < w, s = Q[at + kk], into each piece's
    running reductions, rows of st CHUNK apart: 0, the NaN-propagating max of |s| (``up``) or min
    of s (numpy's maximum.reduce and minimum.reduce over the piece's samples); 1, the
    NaN-propagating max of its |second differences|; 2 and 3, its last first difference and
    sample. Selects, no branch, so that the loop vectorizes (what a select drops before j = 2 is
    never read)."""
    row = Q[at:at + w]  # indices ≥ 0 the compiler knows
    for kk in range(w):
        s = row[kk]
        v, p = (abs(s) if up else s), st[kk]
        keep = p != p or (v <= p if up else v >= p)
        st[kk] = v if j == 0 else (p if keep else v)
        d1 = s - st[3 * CHUNK + kk]
        d2, q = abs(d1 - st[2 * CHUNK + kk]), st[CHUNK + kk]
        st[CHUNK + kk] = q if j < 2 else (d2 if j == 2 else (q if (q != q or d2 <= q) else d2))
        st[2 * CHUNK + kk] = d1
        st[3 * CHUNK + kk] = s


@jit
def any_nan(x):
    """Whether x holds a NaN (a pass that vectorizes)."""
    nan = False
    for kk in range(x.size):
        nan |= x[kk] != x[kk]
    return nan


@jit
def extreme(x, up):
    """max(x) (``up``) or min(x) of an x without NaN (−inf or inf when empty), in any order: its
    value, not the sign of a zero. Eight running extremes side by side (a chain of selects one
    after the other waits for each comparison)."""
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = -np.inf if up else np.inf
    n8 = x.size // 8 * 8
    for b in range(0, n8, 8):
        if up:
            a0, a1, a2, a3 = max(a0, x[b]), max(a1, x[b + 1]), max(a2, x[b + 2]), max(a3, x[b + 3])
            a4, a5, a6, a7 = max(a4, x[b + 4]), max(a5, x[b + 5]), max(a6, x[b + 6]), max(a7, x[b + 7])
        else:
            a0, a1, a2, a3 = min(a0, x[b]), min(a1, x[b + 1]), min(a2, x[b + 2]), min(a3, x[b + 3])
            a4, a5, a6, a7 = min(a4, x[b + 4]), min(a5, x[b + 5]), min(a6, x[b + 6]), min(a7, x[b + 7])
    for kk in range(n8, x.size):
        a0 = max(a0, x[kk]) if up else min(a0, x[kk])
    if up:
        return max(max(max(a0, a1), max(a2, a3)), max(max(a4, a5), max(a6, a7)))
    return min(min(min(a0, a1), min(a2, a3)), min(min(a4, a5), min(a6, a7)))


@jit
def chain(x, k0, r, up):
    """r, then r = maximum(r, x[kk]) (``up``) or minimum(r, x[kk]) for kk = k0, k0 + 1, … in turn:
    NaN-propagating, the later on a tie. Without a NaN: r where it is strictly beyond every
    x[kk], else the last x[kk] equal to their extreme (the one a tie leaves: its bits, the sign
    of a zero)."""
    x = x[k0:]  # indices from 0: no negative-index wraparound in the loops
    if x.size == 0:
        return r
    if r != r or any_nan(x):
        for kk in range(x.size):
            r = maximum(r, x[kk]) if up else minimum(r, x[kk])
        return r
    e = extreme(x, up)
    if r > e if up else r < e:
        return r
    last = x.size - 1
    while x[last] != e:
        last -= 1
    return x[last]


@jit
def first_worst(x, k0, worst, up):
    """The first x[kk], kk = k0, k0 + 1, …, that replaces ``worst`` in turn: a NaN, or a strictly
    larger (``up``) or smaller value, while ``worst`` is not NaN; returns (its value, kk), or
    (worst, −1) where none does. Without a NaN: the first x[kk] equal to their extreme, where
    that is beyond ``worst``."""
    at = -1
    if worst != worst:
        return worst, at
    x = x[k0:]  # indices from 0 (chain)
    if any_nan(x):
        for kk in range(x.size):
            p = x[kk]
            if worst == worst and (p != p or (p > worst if up else p < worst)):
                worst, at = p, k0 + kk
        return worst, at
    e = extreme(x, up)
    if e > worst if up else e < worst:
        at = 0
        while x[at] != e:
            at += 1
        worst, at = x[at], k0 + at
    return worst, at


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def coefficient(c0, order, r, p):
    """Row r of the coefficients of the order-th derivative (highest power first) at piece p,
    from X's rows c0 as the verifier derives them (:func:`derive`): the products in its order,
    0 past a constant."""
    v, n = c0[r][p], len(c0)
    for _ in range(order):
        if n == 1:
            return 0.0
        v = v * float(n - 1 - r)
        n -= 1
    return v


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def horner_at(c0, order, n, p, x):
    """Piece p's order-th derivative (its n rows of :func:`coefficient`) at x, as the verifier's
    numpy Horner (``verify._horner``) computes it."""
    acc = coefficient(c0, order, 0, p)
    for r in range(1, n):
        acc = acc * x + coefficient(c0, order, r, p)
    return acc


@jit
def motion_end(c0, breaks):
    """(X, Ẋ, Ẍ) at the start of the first piece and at the end of the last, and the largest |Ẍ|
    jump across a break (0 for one piece), from X's coefficients (rows c0) as the verifier's numpy
    path computes them: its derivatives, Horner at the pieces' lengths, np.max of the jumps
    (NaN-propagating; |·| ≥ +0, so no order matters but a NaN's)."""
    _, n0, _, n1, _, n2, _, _ = layout(c0)
    n = breaks.size - 1
    h = breaks[n] - breaks[n - 1]
    jump, nan, xdd = 0.0, False, 0.0
    for kk in range(n):
        xdd = horner_at(c0, 2, n2, kk, breaks[kk + 1] - breaks[kk])
        if kk + 1 < n:
            d = abs(coefficient(c0, 2, n2 - 1, kk + 1) - xdd)
            nan |= d != d
            jump = d if (kk == 0 or d > jump) else jump
    if nan:  # the first NaN, as np.max's
        for kk in range(n - 1):
            d = abs(coefficient(c0, 2, n2 - 1, kk + 1) - horner_at(c0, 2, n2, kk, breaks[kk + 1] - breaks[kk]))
            if d != d:
                jump = d
                break
    return (c0[n0 - 1][0], coefficient(c0, 1, n1 - 1, 0), coefficient(c0, 2, n2 - 1, 0),
            horner_at(c0, 0, n0, n - 1, h), horner_at(c0, 1, n1, n - 1, h), xdd, jump)


@jit
def dense_scan(c0, breaks, frac, cols, K, forward, which, upper, limits):
    """The verifier's dense pass (:func:`tsa_topp.compiled.scan_dense`): c0 the coefficients of X
    (a tuple of rows, highest power first; those of Ẋ, Ẍ, X⃛ derived here), block by block of
    ``cols`` pieces as the numpy path's blocks, a row of samples (one per piece) of up to
    :data:`CHUNK` pieces at a time. Returns (per check: ratio, signed worst, its t [s] and X [m],
    reach; min sgn(Δ)·Ẋ, max |X⃛| and :func:`motion_end`'s seven)."""
    k = constants(K)
    n, m, nq = breaks.size - 1, frac.size, which.size
    cb, Q = buffers(c0)
    ext = np.empty(2 * CHUNK)  # per piece: min (max) Ẋ, then max |X⃛|
    st = np.empty((nq, 4 * CHUNK))  # per check, extremes()'s rows
    # within a block, over its pieces in order (per check)
    b_reach, b_pw = np.empty(nq), np.empty(nq)
    b_k = np.zeros(nq, dtype=np.int64)
    # across blocks (Python's comparisons in the numpy path)
    have = np.zeros(nq, dtype=np.bool_)
    out = np.zeros((nq, 5))  # per check: ratio, signed worst, its t [s] and X [m], reach
    best_r, reach = out[:, 0], out[:, 4]
    for i in range(nq):
        reach[i] = -np.inf if upper[i] else np.inf
    min_along, jerk_peak = np.inf, 0.0
    for first in range(0, n, cols):
        w = min(first + cols, n) - first
        xd_ext = jerk_max = 0.0
        for c_first in range(0, w, CHUNK):
            cw = min(c_first + CHUNK, w) - c_first
            load_chunk(c0, breaks, first + c_first, cw, cb)
            for j in range(m):
                sample_row(c0, cb, frac[j], cw, k, Q)
                # per piece, Xd.min() (or .max()) and |X⃛|.max(), NaN-propagating
                for kk in range(cw):
                    v, e = Q[6 * CHUNK + kk], ext[kk]
                    ext[kk] = v if j == 0 else (e if (e != e or (v >= e if forward else v <= e)) else v)
                    v, e = abs(Q[7 * CHUNK + kk]), ext[CHUNK + kk]
                    ext[CHUNK + kk] = v if j == 0 else (e if (e != e or v <= e) else v)
                for i in range(nq):
                    extremes(Q, which[i] * CHUNK, upper[i], j, cw, st[i])
            # the chunk's pieces into the block's results, in piece order as over the whole block:
            # the worst of (sampled worst ± curvature bound), NaN-propagating, and the first worst
            # piece (the first NaN, else the first largest or smallest)
            k0 = 1 if c_first == 0 else 0  # the block's first piece starts each fold
            if c_first == 0:
                xd_ext, jerk_max = ext[0], ext[CHUNK]
            xd_ext = chain(ext[:cw], k0, xd_ext, not forward)
            jerk_max = chain(ext[CHUNK:CHUNK + cw], k0, jerk_max, True)
            for i in range(nq):
                up, pw, miss, pm = upper[i], st[i, :cw], st[i, CHUNK:CHUNK + cw], st[i, 2 * CHUNK:3 * CHUNK]
                for kk in range(cw):  # (its row of first differences is free now)
                    pm[kk] = pw[kk] + miss[kk] / 8.0 if up else pw[kk] - miss[kk] / 8.0
                if c_first == 0:
                    b_reach[i], b_pw[i], b_k[i] = pm[0], pw[0], 0
                b_reach[i] = chain(pm[:cw], k0, b_reach[i], up)
                worst, at = first_worst(pw, k0, b_pw[i], up)
                if at >= 0:
                    b_pw[i], b_k[i] = worst, c_first + at
        min_along = minimum(min_along, xd_ext if forward else -xd_ext)
        jerk_peak = maximum(jerk_peak, jerk_max)
        for i in range(nq):
            up, worst = upper[i], b_pw[i]
            # the block's results joined to the others as the numpy path's Python does
            rr = b_reach[i] / limits[i]
            if up:
                if rr > reach[i]:
                    reach[i] = rr
            elif rr < reach[i]:
                reach[i] = rr
            rb = worst / limits[i]
            if not have[i] or (best_r[i] == best_r[i] and (rb != rb or (rb > best_r[i] if up else rb < best_r[i]))):
                # its first worst sample (the first NaN, else the first equal to the piece's
                # worst): the piece's samples again, by the same code on the same numbers
                piece, one = first + b_k[i], min(cw, 1)  # (a variable: a literal 1 is compiled apart)
                load_chunk(c0, breaks, piece, one, cb)
                for j in range(m):
                    sample_row(c0, cb, frac[j], one, k, Q)
                    s = Q[which[i] * CHUNK]
                    v = abs(s) if up else s
                    match = (v != v) if worst != worst else v == worst
                    if j == 0 or match:
                        # its time as the numpy path's Python computes it: min(start + f h, end)
                        start, end = breaks[piece], breaks[piece + 1]
                        t = start + frac[j] * (end - start)
                        out[i, 1], out[i, 2], out[i, 3] = s, end if end < t else t, Q[5 * CHUNK]
                    if match:
                        break
                have[i] = True
                best_r[i] = rb
    scalars = np.empty(9)
    scalars[0], scalars[1] = min_along, jerk_peak
    scalars[2], scalars[3], scalars[4], scalars[5], scalars[6], scalars[7], scalars[8] = motion_end(c0, breaks)
    return out, scalars


@jit
def sdd_end(coeffs, g_end, sd, delta, upper, slope, reverse, end, d_end):
    """:class:`tsa_topp.constraints.SddEnd` at ṡ = ``sd`` (shape (n,)) into ``end`` and ``d_end``:
    per constraint j (its (Q) coefficients ``coeffs[:, j]``, shape (6, n), in grid order, read from
    the last node with ``reverse``; bound ``g_end[j]``) the Ẍ end and its slope as ``_xdd_end_of``
    computes them, the tightest of them (the first on ties), over Δ. Constraint by constraint across
    the nodes, with selects, so that the loops vectorize."""
    n = sd.size
    for j in range(coeffs.shape[1]):
        g = g_end[j]
        for i in range(n):
            k = n - 1 - i if reverse else i
            caa, cav, cvv, ca, cv, c0 = coeffs[0, j, k], coeffs[1, j, k], coeffs[2, j, k], coeffs[3, j, k], coeffs[4, j, k], coeffs[5, j, k]
            Xd = delta * sd[i]
            beta = cav * Xd + ca
            rhs = g - ((cvv * Xd + cv) * Xd + c0)
            dg_dxdd = sqrt(beta * beta + (4.0 * caa) * rhs)
            root = 2.0 * rhs / (beta + dg_dxdd)
            e = root if root == root else -np.inf  # np.fmax(root, -inf)
            d = -(cav * root + (2.0 * cvv) * Xd + cv) / dg_dxdd if slope else 0.0
            if j == 0:
                end[i], d_end[i] = e, d
            else:
                take = e < end[i] if upper else e > end[i]
                end[i] = e if take else end[i]
                d_end[i] = d if take else d_end[i]
    for i in range(n):
        end[i] = end[i] / delta


@jit
def fold_sweep(x, sd, F, dF, ds, ds2, ceiling, floor_rel, x_floor, linearize_max, x_new, u):
    """One Newton sweep of :func:`tsa_topp.reachability.solve_fold` after its rate call: the
    linearized steps, :func:`~tsa_topp.reachability.min_affine_scan` of them into ``x_new``, the
    step rates into ``u``; returns (the first failed node or −1, the change). numpy's operations in
    numpy's order (its accumulations run left to right; NaN propagates through minimum, maximum
    and max)."""
    n = ds.size
    a, b, P, S, c = np.empty(n), np.empty(n), np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    for j in range(n):
        f0, f1 = F[j], F[j + 1]
        later = f1 <= f0  # the step's rate is set at its far end
        u[j] = minimum(f1, f0)
        lin = ds[j] * (dF[j + 1] / sd[j + 1] if later else dF[j] / sd[j])
        lin = lin if abs(lin) <= linearize_max else 0.0
        bj = ds2[j] * u[j] - lin * (x[j + 1] if later else x[j])
        aj = 1.0 / (1.0 - lin) if later else 1.0 + lin
        a[j], b[j] = aj, (bj * aj if later else bj)
    # min_affine_scan(ceiling, a, b)
    P[0], S[0] = 1.0, 0.0
    P[1] = a[0]
    for j in range(1, n):
        P[j + 1] = P[j] * a[j]
    S[1] = b[0] / P[1]
    for j in range(1, n):
        S[j + 1] = S[j] + b[j] / P[j + 1]
    w = np.inf
    for k in range(n + 1):
        c[k] = ceiling[k] / P[k] - S[k]
        w = c[k] if k == 0 else minimum(w, c[k])
        x_new[k] = ceiling[k] if c[k] <= w else (w + S[k]) * P[k]
    # the first failure, and the change up to it
    low = x_new[0]
    for k in range(1, n + 1):
        low = minimum(low, x_new[k])
    failed = -1
    if not low >= 0.0:
        for j in range(n):
            if not x_new[j + 1] >= -floor_rel * maximum(x_new[j], 1.0):
                failed = j + 1
                break
    end = n + 1 if failed < 0 else failed
    top, change = x_new[0], 0.0
    for k in range(end):
        top = x_new[k] if k == 0 else maximum(top, x_new[k])
        r = abs(x_new[k] - x[k]) / maximum(top, x_floor)
        change = r if k == 0 else maximum(change, r)
    return failed, change


@jit
def quadratic_coefficients(g, a, v, a2, aa2, v2, vv2, av, out):
    """:meth:`tsa_topp.constraints.PathGrid.quadratic`'s coefficients (c_aa, c_av, c_vv, c_a, c_v,
    c_0) into ``out`` (shape (6, n)) from g at its six probes (shape (6, n), any strides), with its
    scalars 2a, 2a², 2v, 2v², a v computed as it computes them."""
    for i in range(g.shape[1]):
        g00, g0p, g0m, gp0, gm0, gpp = g[0, i], g[1, i], g[2, i], g[3, i], g[4, i], g[5, i]
        ca = (g0p - g0m) / a2
        caa = (g0p + g0m - 2.0 * g00) / aa2
        cv = (gp0 - gm0) / v2
        cvv = (gp0 + gm0 - 2.0 * g00) / vv2
        out[0, i], out[1, i], out[2, i] = caa, (gpp - g00 - ca * a - caa * a * a - cv * v - cvv * v * v) / av, cvv
        out[3, i], out[4, i], out[5, i] = ca, cv, g00


@jit
def torque_quadratic(X, vv, aa, K, g):
    """τ of :func:`tsa_topp.model.motor_torque` at X (shape (n,)) and the probes (Ẋ, Ẍ) =
    (vv[p], aa[p]) into g (shape (len(vv), n)); the X-only terms once per node, as the numpy
    path's broadcast computes them."""
    k = constants(K)
    for i in range(X.size):
        _, J, dJ, dC, load = path(X[i], k)
        for p in range(vv.size):
            g[p, i] = motor_from(J, dJ, dC, load, vv[p], aa[p], k)[3]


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
