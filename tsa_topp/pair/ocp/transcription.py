r"""Multiple-shooting transcription of a :class:`~tsa_topp.pair.ocp.problem.PairOCPProblem` into one
CasADi ``nlpsol``, built once and re-solved with the move and the weights as parameters.

Layout (stage-wise, as :mod:`tsa_topp.ocp.transcription`): decision vector ``[z_0, u_0, …, z_N]``;
time in units of a reference duration T_ref, tension in units of 10 N, so every entry is O(1):

* ``ocp``: z_k = (s, ṡ T_ref, h N/T_ref), u_k = (s̈ T_ref², T₂ᴸ/10 N, T₂ᴿ/10 N) — T₂ at both ends
  of interval k;
* ``ocp-jerk``: z_k = (s, ṡ T_ref, s̈ T_ref², T₂/10 N, h N/T_ref), u_k = (s⃛ T_ref³, Ṫ₂ T_ref/10 N).

The flow over an interval is exact (the integrator chain under constant controls, the single
device's ``flow``; T₂ is linear in time in the jerk variant). Path rows, normalized by their
bound (margins enter through the bounds): τ₁/τ_n,1, τ₂/τ_n,2 ∈ [−(1−ε), 1−ε];
T_i/T_min,i ∈ [1+ε, (1−ε) T_max,i/T_min,i]; speed ṡ T_ref − (1−ε) θ̇_n,i J_i T_ref/(ρ|Δq|) ≤ 0 —
from :func:`tsa_topp.pair.model.motor_torques` on CasADi symbols, the verifier's own model. For
``ocp`` they hold at both ends of every interval with that interval's s̈ (the right end through the
flow); for ``ocp-jerk`` at every node (no margin at the two rest nodes, whose s, ṡ, s̈ are pinned).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ... import model
from ...ocp.transcription import H_BOUNDS, DEFAULT_MAX_ITER, flow, make_solver
from ..model import motor_torques, string_motion
from .problem import PairOCPProblem

__all__ = ["PairTranscription", "build", "PARAMETERS", "TENSION_SCALE", "DEFAULT_MAX_ITER"]

#: names of the entries of the parameter vector p, in order
PARAMETERS = ("start", "delta", "direction", "t_ref", "weight", "tension_rate_weight", "cocontraction_weight",
              "margin")
TENSION_SCALE = 10.0  # N
_ROWS = 6  # per evaluation point: torque_1, torque_2, tension_1, tension_2, speed_1, speed_2


@dataclass
class PairTranscription:
    """The built NLP and its bookkeeping.

    Attributes
    ----------
    problem : PairOCPProblem
    nz, nu : int — stage-state and control sizes
    nx : int — decision variables
    nlp : dict — CasADi NLP (x, p, f, g)
    extra : casadi.Function — (x, p) → (t_f [s], smoothing cost [s], tension-rate cost [s], co-contraction cost [s])
    """

    problem: PairOCPProblem
    nz: int
    nu: int
    nx: int
    nlp: dict
    extra: ca.Function
    _solvers: dict

    def z_index(self, k: int) -> int:
        return k * (self.nz + self.nu)

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stage states Z (N+1, nz) and controls U (N, nu)."""
        N = self.problem.intervals
        x = np.asarray(x, dtype=float).ravel()
        Z = np.vstack([x[self.z_index(k): self.z_index(k) + self.nz] for k in range(N + 1)])
        U = np.vstack([x[self.z_index(k) + self.nz: self.z_index(k + 1)] for k in range(N)])
        return Z, U

    def pack(self, Z: np.ndarray, U: np.ndarray) -> np.ndarray:
        N = self.problem.intervals
        x = np.empty(self.nx)
        for k in range(N + 1):
            i = self.z_index(k)
            x[i: i + self.nz] = Z[k]
            if k < N:
                x[i + self.nz: i + self.nz + self.nu] = U[k]
        return x

    def bounds(self, margin: float):
        """(lbx, ubx, lbg, ubg) for a relative back-off ``margin``."""
        pb = self.problem
        N, order, lim = pb.intervals, pb.order, pb.limits
        lbz = [0.0, 0.0] + [-math.inf] * (order - 2) + [0.0] * (order == 3) + [H_BOUNDS[0]]
        ubz = [1.0, math.inf] + [math.inf] * (order - 2) + [math.inf] * (order == 3) + [H_BOUNDS[1]]
        lbu = [-math.inf] + ([0.0, 0.0] if order == 2 else [-math.inf])
        ubu = [math.inf] * self.nu
        lbx = np.concatenate([lbz + (lbu if k < N else []) for k in range(N + 1)])
        ubx = np.concatenate([ubz + (ubu if k < N else []) for k in range(N + 1)])

        def rows(m: float) -> tuple[list, list]:
            t_hi = [(1.0 - m) * t / s.min_tension for t, s in zip(lim.max_tensions, lim.sides)]
            return [-(1.0 - m)] * 2 + [1.0 + m] * 2 + [-math.inf] * 2, [1.0 - m] * 2 + t_hi + [0.0] * 2

        lbg, ubg = [], []
        for k in range(N + 1):
            if k < N:
                lbg += [0.0] * self.nz
                ubg += [0.0] * self.nz
            if k in (0, N):
                end = [0.0 if k == 0 else 1.0] + [0.0] * (order - 1)
                lbg += end
                ubg += end
            points = (2 if k < N else 0) if order == 2 else 1
            lo, hi = rows(0.0 if order == 3 and k in (0, N) else margin)
            lbg += lo * points
            ubg += hi * points
        return lbx, ubx, np.array(lbg), np.array(ubg)

    def solver(self, warm: bool, max_iter: int = DEFAULT_MAX_ITER) -> ca.Function:
        """The nlpsol for a cold or primal-dual warm start, capped at ``max_iter`` (built on first use)."""
        key = (bool(warm), int(max_iter))
        if key not in self._solvers:
            _, _, lbg, ubg = self.bounds(0.0)
            self._solvers[key] = make_solver(self.problem, self.nlp, key[0], (lbg == ubg).tolist(), key[1])
        return self._solvers[key]


def build(problem: PairOCPProblem) -> PairTranscription:
    """Transcribe ``problem`` (symbolic work only; the solvers are made on first use)."""
    N, order, pp, lim = problem.intervals, problem.order, problem.params, problem.limits
    nz, nu = (3, 3) if order == 2 else (5, 2)
    p = ca.SX.sym("p", len(PARAMETERS))
    start, delta, direction, T, w_x, w_T, w_c, margin = (p[i] for i in range(len(PARAMETERS)))
    abs_delta, rho, Ts = delta * direction, pp.pulley_radius, TENSION_SCALE

    def path_rows(y, acc, t2):
        """Normalized rows at scaled (s, ṡ T), s̈ T² = acc and T₂/10 N = t2."""
        q, qd, qdd = start + y[0] * delta, delta * y[1] / T, delta * acc / T**2
        tau1, tau2, T1 = motor_torques(pp, q, qd, qdd, Ts * t2, direction)
        out = [tau1 / lim.side_1.max_torque, tau2 / lim.side_2.max_torque,
               T1 / lim.side_1.min_tension, Ts * t2 / lim.side_2.min_tension]
        for i, (par, side) in enumerate(zip(pp.strings, lim.sides), 1):
            X = string_motion(pp, i, q, 0.0, 0.0)[0]
            out.append(y[1] - (1.0 - margin) * side.max_speed * model.jacobian(par, X) * T / (rho * abs_delta))
        return out

    x, g = [], []
    t_cost = s_cost = r_cost = c_cost = 0
    zs = [ca.SX.sym(f"z{k}", nz) for k in range(N + 1)]
    us = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
    for k in range(N):
        z, u = zs[k], us[k]
        h = z[nz - 1]
        dtau = h / N  # interval length in units of T
        y_next = flow([z[i] for i in range(order)], u[0], dtau, order)
        x += [z, u]
        if order == 2:
            g += [zs[k + 1] - ca.vertcat(*y_next, h)]
        else:
            g += [zs[k + 1] - ca.vertcat(*y_next, z[3] + u[1] * dtau, h)]
        if k == 0:
            g += [z[i] for i in range(order)]
        dt = dtau * T
        if order == 2:
            g += path_rows(z, u[0], u[1]) + path_rows(y_next, u[0], u[2])
            s_cost = s_cost + w_x * (rho * delta) ** 2 * (u[0] / T**2) ** 2 * (y_next[0] - z[0])
            c_cost = c_cost + w_c * Ts * 0.5 * (u[1] + u[2]) * dt
        else:
            g += path_rows(z, z[2], z[3])
            s_cost = s_cost + w_x * (rho * delta) ** 2 * (u[0] / T**3) ** 2 * dt
            r_cost = r_cost + w_T * (Ts * u[1] / T) ** 2 * dt
            c_cost = c_cost + w_c * Ts * (z[3] + 0.5 * u[1] * dtau) * dt
        t_cost = t_cost + dt
    x.append(zs[N])
    g += [zs[N][i] for i in range(order)]
    if order == 3:
        g += path_rows(zs[N], zs[N][2], zs[N][3])
    xv, gv = ca.vertcat(*x), ca.vertcat(*g)
    nlp = {"x": xv, "p": p, "f": (t_cost + s_cost + r_cost + c_cost) / T, "g": gv}
    extra = ca.Function("pair_ocp_costs", [xv, p], [t_cost, s_cost, r_cost, c_cost])
    return PairTranscription(problem, nz, nu, xv.numel(), nlp, extra, {})
