"""The phase plane's kernels: :func:`sdd_end`, one end of the s̈ interval at every node;
:func:`fold_sweep`, one sweep of the reachability fold; the torque's (Q) quadratic at the nodes
(:func:`torque_quadratic`, :func:`quadratic_coefficients`), for :mod:`tsa_topp.constraints`.
"""
from __future__ import annotations

from math import sqrt

import numpy as np

from .floats import constants, jit, maximum, minimum, motor_from, path

__all__ = ["sdd_end", "fold_sweep", "quadratic_coefficients", "torque_quadratic"]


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
