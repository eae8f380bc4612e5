"""A slow, straightforward phase-plane profile: the yardstick of the library's vectorized passes.

Scalar Python, one node after the other, written from the scheme in the docstring of
:mod:`tsa_topp.phase_plane` and nothing else of the library than the (Q) coefficients of each
constraint (themselves checked against the model in ``test_constraints``):

* the admissible s̈ interval at a node is solved from the coefficients with ``math``;
* the roof is the speed ceiling, lowered by bisection to where the interval stays non-empty;
* the backward pass solves, node by node from the goal, by fixed-point iteration until it stops
  moving, x_k = min(x_max,k, x̄_{k+1} − 2 Δs max(s̈_min(s_k, x_k), s̈_min(s_{k+1}, x̄_{k+1})));
* the forward pass, from the start, x_{k+1} = min(x̄_{k+1}, x_k + 2 Δs min(s̈_max(s_k, x_k),
  s̈_max(s_{k+1}, x_{k+1}))), likewise.

A failure raises :class:`Failure` with the grid index where the library must report it.
"""
from __future__ import annotations

import math

import numpy as np

from tsa_topp import model
from tsa_topp.constraints import PathGrid, TensionConstraint, TorqueConstraint, theta_uniform_grid
from tsa_topp.phase_plane import END_SPLITS

_ITERATIONS = 500


class Failure(Exception):
    """The controllable set empties (``kind`` "backward"), the forward pass stalls ("stall") or
    leaves the controllable set ("controllable") at grid index ``k``."""

    def __init__(self, kind: str, k: int):
        super().__init__(f"{kind} at node {k}")
        self.kind, self.k = kind, k


class ReferenceProfile:
    def __init__(self, transition, gridpoints=2000, limits=None):
        self.tr = tr = transition
        self.lim = lim = tr.limits if limits is None else limits
        self.s = s = theta_uniform_grid(tr, gridpoints, END_SPLITS)
        grid = PathGrid(tr, s)
        cons = (TorqueConstraint(lim), TensionConstraint(lim))
        coeffs = [c.coefficients(grid).T.tolist() for c in cons]
        self.nodes = [[(coeffs[j][k], cons[j].bounds()) for j in range(len(cons))] for k in range(s.size)]
        self.X = grid.X
        self.x_max = self._roof()
        self.xb = self._backward()
        self.xf = self._forward()
        self.sd = np.sqrt(self.xf)
        self.duration = float(np.sum(2.0 * np.diff(s) / (self.sd[:-1] + self.sd[1:])))

    def interval(self, k: int, sd: float) -> tuple[float, float]:
        """(s̈_min, s̈_max) at node k and path speed sd; lo > hi when empty."""
        delta = self.tr.delta
        Xd = delta * sd
        a_lo, a_hi = -math.inf, math.inf
        for (caa, cav, cvv, ca, cv, c0), (g_lo, g_hi) in self.nodes[k]:
            beta, gamma = cav * Xd + ca, (cvv * Xd + cv) * Xd + c0
            for g, upper in ((g_hi, True), (g_lo, False)):
                if not math.isfinite(g):
                    continue
                disc = beta * beta + 4.0 * caa * (g - gamma)
                if disc < 0.0:  # g beyond the bound for every Ẍ: empty (upper) or unbounded (lower)
                    if upper:
                        a_hi = -math.inf
                    continue
                root = 2.0 * (g - gamma) / (beta + math.sqrt(disc))
                a_hi, a_lo = (min(a_hi, root), a_lo) if upper else (a_hi, max(a_lo, root))
        return (a_lo / delta, a_hi / delta) if delta > 0 else (a_hi / delta, a_lo / delta)

    def _roof(self) -> np.ndarray:
        p, delta = self.tr.params, self.tr.delta
        out = np.empty(self.s.size)
        for k, X in enumerate(self.X):
            ceil = (model.jacobian(p, float(X)) * self.lim.max_speed / abs(delta)) ** 2
            lo, hi = self.interval(k, 0.0)
            if lo > hi:
                raise Failure("rest", k)
            lo, hi = self.interval(k, math.sqrt(ceil))
            if lo > hi:
                a, b = 0.0, ceil
                for _ in range(60):
                    mid = 0.5 * (a + b)
                    lo, hi = self.interval(k, math.sqrt(mid))
                    a, b = (mid, b) if lo <= hi else (a, mid)
                ceil = a
            out[k] = ceil
        return out

    def _backward(self) -> np.ndarray:
        K = self.s.size - 1
        ds = np.diff(self.s)
        xb = np.empty(K + 1)
        xb[K] = 0.0
        for k in range(K - 1, -1, -1):
            xn = xb[k + 1]
            lo_next = self.interval(k + 1, math.sqrt(xn))[0]
            x = min(xn, self.x_max[k])
            for _ in range(_ITERATIONS):
                u = max(self.interval(k, math.sqrt(max(x, 0.0)))[0], lo_next)
                x_new = min(xn - 2.0 * u * ds[k], self.x_max[k])
                moved = abs(x_new - x) > 1e-15 * max(abs(x_new), 1e-300)
                x = x_new
                if not moved:
                    break
            if x < 0.0:
                raise Failure("backward", k)
            xb[k] = x
        return xb

    def _forward(self) -> np.ndarray:
        K = self.s.size - 1
        ds = np.diff(self.s)
        xf = np.empty(K + 1)
        xf[0] = 0.0
        self.sdd = np.empty(K)
        for k in range(K):
            x0 = xf[k]
            lo0, hi0 = self.interval(k, math.sqrt(x0))
            u0 = min(hi0, (self.xb[k + 1] - x0) / (2.0 * ds[k]))
            u = u0
            for _ in range(_ITERATIONS):
                x1 = max(x0 + 2.0 * u * ds[k], 0.0)
                u_new = min(u0, self.interval(k + 1, math.sqrt(x1))[1])
                moved = abs(u_new - u) > 1e-15 * max(abs(u_new), 1.0)
                u = u_new
                if not moved:
                    break
            if u < lo0 - 1e-6 * max(1.0, abs(lo0)):
                raise Failure("controllable", k)
            x1 = x0 + 2.0 * u * ds[k]
            if x1 < -1e-12 * max(x0, 1.0):
                raise Failure("stall", k + 1)
            xf[k + 1] = max(x1, 0.0)
            self.sdd[k] = (xf[k + 1] - x0) / (2.0 * ds[k])
        return xf
