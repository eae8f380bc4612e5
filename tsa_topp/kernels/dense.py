"""The verifier's dense pass (:func:`tsa_topp.compiled.scan_dense`): :func:`dense_scan`.

It takes the pieces :data:`CHUNK` at a time, and one row of samples (sample j of each piece) at a
time: one loop over the pieces computes the row (their times, the four Horner evaluations, the
model: :func:`sample_row`), further loops fold it into each piece's running reductions
(:func:`extremes`). These loops have no branch (selects only) and index one buffer per loop at
offsets the compiler knows, so that LLVM vectorizes them across the pieces; the model's nine
divisions and square root per sample bound the first. It is compiled once per degree of the pieces
(X's coefficients come as a tuple of rows), so that the Horner loops unroll.
"""
from __future__ import annotations

import numba
import numpy as np

from .floats import constants, jit, maximum, minimum, motor

__all__ = ["CHUNK", "layout", "load_rows", "derive", "load_chunk", "horner", "sample_row", "buffers", "samples",
           "extremes", "any_nan", "extreme", "chain", "first_worst", "coefficient", "horner_at", "motion_end",
           "dense_scan"]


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
