r"""Multiple-shooting transcription of an :class:`~tsa_topp.ocp.problem.OCPProblem` into one CasADi
``nlpsol``, built once and re-solved with the transition and weight as parameters.

Layout (stage-wise, as fatrop's structure detection needs it): the decision vector is
``[z_0, u_0, z_1, u_1, …, z_N]`` with the stage state z_k = (s, ṡ T_ref, [s̈ T_ref²,] h N/T_ref) and
the control u_k = s̈ T_ref² (``ocp``) or s⃛ T_ref³ (``ocp-jerk``). The interval duration h is a state
copied from stage to stage (h_{k+1} = h_k), the known trick that gives a free final time stage
structure. Constraint rows are ordered per stage: the gap-closing rows z_{k+1} − F(z_k, u_k), then
the path rows of stage k, which depend on (z_k, u_k) only. The rest-to-rest boundary conditions are
equality rows of stages 0 and N (fatrop fails with them as fixed variable bounds).

F is the exact flow of the integrator chain under a constant control (a Taylor polynomial of
degree = order; RK4 gives the same for a double or triple integrator with piecewise-constant input).

Path rows, normalized by their bound (margins enter through the bounds, see :func:`bounds`):

* torque τ/τ_n ∈ [−(1−ε), 1−ε]; tension T/T_min ≥ 1+ε (E14, E15 from :mod:`tsa_topp.model`)
* speed  ṡ T_ref − (1−ε) θ̇_n J(X) T_ref/|Δ| ≤ 0 (E13, J multiplied, never divided)

For ``ocp`` (s̈ constant on each interval) they hold at both ends of every interval with that
interval's s̈ — the right end computed through F — so the polynomial pieces keep the bounds at
every node from both sides, as the phase-plane planner does. For ``ocp-jerk`` s̈ is continuous and
the rows hold at every node 0…N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import model
from .problem import OCPProblem

__all__ = ["Transcription", "build", "PARAMETERS", "DEFAULT_MAX_ITER"]

#: names of the entries of the parameter vector p, in order
#: ``time_weight`` is 1 for the cost t_f + smoothing, 0 for a time budget (smoothing alone)
PARAMETERS = ("start", "delta", "direction", "t_ref", "weight", "margin", "time_weight")

H_BOUNDS = (1e-2, 1e2)  # h N / T_ref: the plan may take 1 % … 100 × the reference time

#: Solver iteration cap per solve unless the caller sets one (``max_iter``).
DEFAULT_MAX_ITER = 500

_IPOPT_COMMON = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-9,
    "constr_viol_tol": 1e-9,
    "mu_strategy": "adaptive",
}
_IPOPT_WARM = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-5,
}


def flow(y, u, tau: float, order: int) -> list:
    """Exact state after time ``tau`` of y^(order) = u from y = (y_0, …, y_{order−1})."""
    out = []
    for i in range(order):
        acc = 0
        for m in range(order - i):
            acc = acc + y[i + m] * tau**m / math.factorial(m)
        out.append(acc + u * tau ** (order - i) / math.factorial(order - i))
    return out


@dataclass
class Transcription:
    """The built NLP and the bookkeeping to fill and read it.

    Attributes
    ----------
    problem : OCPProblem
    nz : int — stage-state size (order + 1, the last entry is the scaled interval duration)
    nx, ng : int — number of decision variables and constraint rows
    nlp : dict — CasADi NLP (x, p, f, g)
    extra : casadi.Function — (x, p) → (t_f [s], time cost [s], smoothing cost [s])
    rows : int — path rows per stage
    """

    problem: OCPProblem
    nz: int
    nx: int
    ng: int
    nlp: dict
    extra: ca.Function
    rows: int
    _solvers: dict

    # --- indexing ------------------------------------------------------------------------------
    def z_index(self, k: int) -> int:
        return k * (self.nz + 1)

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stage states Z, shape (N+1, nz), and controls U, shape (N,), from a decision vector."""
        N, nz = self.problem.intervals, self.nz
        x = np.asarray(x, dtype=float).ravel()
        Z = np.vstack([x[self.z_index(k): self.z_index(k) + nz] for k in range(N + 1)])
        U = np.array([x[self.z_index(k) + nz] for k in range(N)])
        return Z, U

    def pack(self, Z: np.ndarray, U: np.ndarray) -> np.ndarray:
        N, nz = self.problem.intervals, self.nz
        x = np.empty(self.nx)
        for k in range(N + 1):
            x[self.z_index(k): self.z_index(k) + nz] = Z[k]
            if k < N:
                x[self.z_index(k) + nz] = U[k]
        return x

    # --- bounds --------------------------------------------------------------------------------
    def bounds(self, margin: float, control_bound: float = math.inf, h_max: float = math.inf):
        """(lbx, ubx, lbg, ubg) for a relative back-off ``margin``, |u| ≤ ``control_bound`` and a
        scaled duration h N / T_ref ≤ ``h_max`` (a time budget: t_f ≤ h_max T_ref)."""
        N, nz, order = self.problem.intervals, self.nz, self.problem.order
        lbz = np.r_[0.0, 0.0, [-math.inf] * (order - 2), H_BOUNDS[0]]
        ubz = np.r_[1.0, math.inf, [math.inf] * (order - 2), min(H_BOUNDS[1], h_max)]
        lbx, ubx = np.empty(self.nx), np.empty(self.nx)
        for k in range(N + 1):
            i = self.z_index(k)
            lbx[i: i + nz], ubx[i: i + nz] = lbz, ubz
            if k < N:
                lbx[i + nz], ubx[i + nz] = -control_bound, control_bound
        def rows(m: float) -> tuple[list, list]:  # (lo, hi) of torque, tension, speed at margin m
            return [-(1.0 - m), 1.0 + m, -math.inf], [1.0 - m, math.inf, 0.0]

        lbg, ubg = [], []
        per_stage = self.rows // 3
        for k in range(N + 1):
            if k < N:
                lbg += [0.0] * nz
                ubg += [0.0] * nz
            if k in (0, N):  # rest to rest: s = 0 / 1, the derivatives below the control vanish
                end = [0.0 if k == 0 else 1.0] + [0.0] * (order - 1)
                lbg += end
                ubg += end
            n_rows = per_stage if (k < N or order == 3) else 0
            # rows of a rest node (ocp-jerk: s, ṡ, s̈ pinned) are constants: a margin guards nothing
            # there and makes the NLP infeasible when the holding torque sits within it of τ_n
            lo, hi = rows(0.0 if order == 3 and k in (0, N) else margin)
            lbg += lo * n_rows
            ubg += hi * n_rows
        return lbx, ubx, np.array(lbg), np.array(ubg)

    def solver(self, warm: bool, max_iter: int = DEFAULT_MAX_ITER) -> ca.Function:
        """The nlpsol for a cold start or a primal-dual warm start, capped at ``max_iter``
        iterations (each combination built on first use and kept: nlpsol options are fixed at
        construction, and a solver object carries no state from one call to the next)."""
        key = (bool(warm) and self.problem.solver == "ipopt", int(max_iter))
        if key not in self._solvers:
            _, _, lbg, ubg = self.bounds(0.0)
            self._solvers[key] = make_solver(self.problem, self.nlp, key[0], (lbg == ubg).tolist(), key[1])
        return self._solvers[key]


def make_solver(problem: OCPProblem, nlp: dict, warm: bool, equality: list, max_iter: int) -> ca.Function:
    opts: dict = {"print_time": False, "error_on_fail": False}
    if problem.solver == "ipopt":
        opts["ipopt"] = {**_IPOPT_COMMON, **(_IPOPT_WARM if warm else {}), "max_iter": max_iter}
    else:
        opts["structure_detection"] = "auto"
        opts["equality"] = equality
        opts["fatrop"] = {"print_level": 0, "max_iter": max_iter}  # tol 1e-9 stalls its refinement
    return ca.nlpsol(f"tsa_{problem.variant.replace('-', '_')}_{problem.solver}_{problem.intervals}", problem.solver, nlp, opts)


def build(problem: OCPProblem) -> Transcription:
    """Transcribe ``problem`` (symbolic work only; the solvers are made on first use)."""
    N, order, pr, lim = problem.intervals, problem.order, problem.params, problem.limits
    nz = order + 1
    p = ca.SX.sym("p", len(PARAMETERS))
    start, delta, direction, T, weight, margin, time_weight = (p[i] for i in range(len(PARAMETERS)))
    abs_delta = delta * direction

    def path_rows(y, acc):
        """Normalized E13–E15 at scaled state y = (s, ṡ T, …) with scaled s̈ T² = acc."""
        X = start + y[0] * delta
        Xd = delta * y[1] / T
        Xdd = delta * acc / T**2
        tau = model.motor_torque(pr, X, Xd, Xdd, direction) / lim.max_torque
        ten = model.tension(pr, X, Xd, Xdd, direction) / lim.min_tension
        speed = y[1] - (1.0 - margin) * lim.max_speed * model.jacobian(pr, X) * T / abs_delta
        return [tau, ten, speed]

    x, g = [], []
    f = 0
    t_cost = 0
    s_cost = 0
    zs = [ca.SX.sym(f"z{k}", nz) for k in range(N + 1)]
    us = [ca.SX.sym(f"u{k}") for k in range(N)]
    for k in range(N):
        z, u = zs[k], us[k]
        h = z[order]  # h N / T
        y_next = flow([z[i] for i in range(order)], u, h / N, order)
        x += [z, u]
        g += [zs[k + 1] - ca.vertcat(*y_next, h)]
        if k == 0:  # boundary rows, not fixed bounds: fatrop wants them as stage equalities
            g += [z[i] for i in range(order)]
        if order == 2:
            g += path_rows(z, u) + path_rows(y_next, u)
            smooth = weight * delta**2 * (u / T**2) ** 2 * (y_next[0] - z[0])  # w_x ∫ Ẍ² ds
        else:
            g += path_rows(z, z[2])
            smooth = weight * delta**2 * (u / T**3) ** 2 * h * T / N  # w_x ∫ X⃛² dt
        t_cost = t_cost + h * T / N
        s_cost = s_cost + smooth
    x.append(zs[N])
    g += [zs[N][i] for i in range(order)]
    if order == 3:
        g += path_rows(zs[N], zs[N][2])
    f = (time_weight * t_cost + s_cost) / T  # O(1) objective
    xv, gv = ca.vertcat(*x), ca.vertcat(*g)
    nlp = {"x": xv, "p": p, "f": f, "g": gv}
    extra = ca.Function("ocp_costs", [xv, p], [t_cost, t_cost, s_cost])
    rows = 6 if order == 2 else 3
    return Transcription(problem, nz, xv.numel(), gv.numel(), nlp, extra, rows, {})
