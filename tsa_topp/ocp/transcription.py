r"""Multiple-shooting transcription of an :class:`~tsa_topp.ocp.problem.OCPProblem` into one CasADi
``nlpsol``, built once and re-solved with the transition and weight as parameters.

The scaffolding is written once for every device: the stage layout, the integrator chain on s, the
rest-to-rest rows, the smoothing and time costs, the bounds and the solvers. What a device adds is
its :class:`Stage` (its path rows, free channels such as the pair's tension T₂, their bounds and
costs); :class:`TSAStage` is the single TSA's.

Layout (stage-wise, as fatrop's structure detection needs it): the decision vector is
``[z_0, u_0, z_1, u_1, …, z_N]`` with the stage state z_k = (s, ṡ T_ref, [s̈ T_ref²,] device states,
h N/T_ref) and the control u_k = (s̈ T_ref² (``ocp``) or s⃛ T_ref³ (``ocp-jerk``), device controls). The interval duration h is a state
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

__all__ = ["Stage", "TSAStage", "Transcription", "build", "flow", "make_solver", "PARAMETERS", "H_BOUNDS",
           "DEFAULT_MAX_ITER"]

#: names of the entries of the parameter vector p every device shares, in order (a stage appends its own)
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


class Stage:
    """What a device adds to the transcription of its problem (the defaults: nothing but the path).

    A stage sees the scaled path state y = (s, ṡ T_ref, …), the scaled s̈ T_ref², the values of its
    own free channels at the evaluation point and the symbolic parameters by name (``c["t_ref"]``,
    ``c["margin"]``, … and its own :attr:`parameters`).

    Attributes
    ----------
    parameters : tuple[str, ...] — its entries of the parameter vector, after :data:`PARAMETERS`
    rows : int — path rows per evaluation point
    state_bounds, control_bounds : (list, list) — bounds of its own stage states and controls
    """

    parameters: tuple[str, ...] = ()
    rows: int = 0
    state_bounds: tuple[list, list] = ([], [])
    control_bounds: tuple[list, list] = ([], [])

    def __init__(self, problem: OCPProblem) -> None:
        self.problem = problem

    def row_bounds(self, margin: float) -> tuple[list, list]:
        """(lo, hi) of the path rows of one evaluation point at a relative back-off ``margin``."""
        raise NotImplementedError

    def path_rows(self, c: dict, y, acc, free: list) -> list:
        """The normalized path rows at scaled state ``y``, scaled acceleration ``acc`` and the free
        channels' values ``free``."""
        raise NotImplementedError

    def payload_delta(self, delta):
        """Payload motion per unit s (Ẍ = payload_delta · s̈): the unit of the smoothing weight [m]."""
        return delta

    def free(self, z, u, end: int) -> list:
        """The free channels' values at the left (``end`` 0) or right (1) end of an interval."""
        return []

    def free_flow(self, z, u, dtau) -> list:
        """Its stage states at the end of an interval of ``dtau`` (in units of T_ref)."""
        return []

    def costs(self, c: dict, z, u, dtau, dt) -> list:
        """Its cost terms over one interval of ``dtau`` T_ref = ``dt`` [s]."""
        return []


class TSAStage(Stage):
    """The single TSA: torque, tension and speed (E13–E15, :mod:`tsa_topp.model`), no free channel."""

    rows = 3

    def row_bounds(self, margin: float) -> tuple[list, list]:
        return [-(1.0 - margin), 1.0 + margin, -math.inf], [1.0 - margin, math.inf, 0.0]

    def path_rows(self, c: dict, y, acc, free: list) -> list:
        pr, lim = self.problem.params, self.problem.limits
        start, delta, direction, T = c["start"], c["delta"], c["direction"], c["t_ref"]
        X = start + y[0] * delta
        Xd = delta * y[1] / T
        Xdd = delta * acc / T**2
        tau = model.motor_torque(pr, X, Xd, Xdd, direction) / lim.max_torque
        ten = model.tension(pr, X, Xd, Xdd, direction) / lim.min_tension
        speed = y[1] - (1.0 - c["margin"]) * lim.max_speed * model.jacobian(pr, X) * T / (delta * direction)
        return [tau, ten, speed]


@dataclass
class Transcription:
    """The built NLP and the bookkeeping to fill and read it.

    Attributes
    ----------
    problem : OCPProblem
    stage : Stage — the device's part
    nz, nu : int — stage-state size (order + the device's states + 1: the last entry is the scaled
        interval duration) and control size (1 + the device's controls)
    nx, ng : int — number of decision variables and constraint rows
    nlp : dict — CasADi NLP (x, p, f, g)
    extra : casadi.Function — (x, p) → (t_f [s], smoothing cost, the stage's costs)
    """

    problem: OCPProblem
    stage: Stage
    nz: int
    nu: int
    nx: int
    ng: int
    nlp: dict
    extra: ca.Function
    _solvers: dict

    # --- indexing ------------------------------------------------------------------------------
    def z_index(self, k: int) -> int:
        return k * (self.nz + self.nu)

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stage states Z, shape (N+1, nz), and controls U, shape (N, nu), from a decision vector."""
        N, nz = self.problem.intervals, self.nz
        x = np.asarray(x, dtype=float).ravel()
        Z = np.vstack([x[self.z_index(k): self.z_index(k) + nz] for k in range(N + 1)])
        U = np.vstack([x[self.z_index(k) + nz: self.z_index(k + 1)] for k in range(N)])
        return Z, U

    def pack(self, Z: np.ndarray, U: np.ndarray) -> np.ndarray:
        N, nz = self.problem.intervals, self.nz
        U = np.asarray(U, dtype=float).reshape(N, self.nu)
        x = np.empty(self.nx)
        for k in range(N + 1):
            x[self.z_index(k): self.z_index(k) + nz] = Z[k]
            if k < N:
                x[self.z_index(k) + nz: self.z_index(k + 1)] = U[k]
        return x

    # --- bounds --------------------------------------------------------------------------------
    def bounds(self, margin: float, control_bound: float = math.inf, h_max: float = math.inf):
        """(lbx, ubx, lbg, ubg) for a relative back-off ``margin``, |u| ≤ ``control_bound`` and a
        scaled duration h N / T_ref ≤ ``h_max`` (a time budget: t_f ≤ h_max T_ref)."""
        N, nz, order, stage = self.problem.intervals, self.nz, self.problem.order, self.stage
        lbz = np.r_[0.0, 0.0, [-math.inf] * (order - 2), stage.state_bounds[0], H_BOUNDS[0]]
        ubz = np.r_[1.0, math.inf, [math.inf] * (order - 2), stage.state_bounds[1], min(H_BOUNDS[1], h_max)]
        lbu = np.r_[-control_bound, stage.control_bounds[0]]
        ubu = np.r_[control_bound, stage.control_bounds[1]]
        lbx, ubx = np.empty(self.nx), np.empty(self.nx)
        for k in range(N + 1):
            i = self.z_index(k)
            lbx[i: i + nz], ubx[i: i + nz] = lbz, ubz
            if k < N:
                lbx[i + nz: i + nz + self.nu], ubx[i + nz: i + nz + self.nu] = lbu, ubu
        lbg, ubg = [], []
        for k in range(N + 1):
            if k < N:
                lbg += [0.0] * nz
                ubg += [0.0] * nz
            if k in (0, N):  # rest to rest: s = 0 / 1, the derivatives below the control vanish
                end = [0.0 if k == 0 else 1.0] + [0.0] * (order - 1)
                lbg += end
                ubg += end
            points = (2 if k < N else 0) if order == 2 else 1
            # rows of a rest node (ocp-jerk: s, ṡ, s̈ pinned) are constants: a margin guards nothing
            # there and makes the NLP infeasible when the holding torque sits within it of τ_n
            lo, hi = stage.row_bounds(0.0 if order == 3 and k in (0, N) else margin)
            lbg += lo * points
            ubg += hi * points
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
    """The CasADi nlpsol of ``problem``'s solver (IPOPT or fatrop) with the project's options."""
    opts: dict = {"print_time": False, "error_on_fail": False}
    if problem.solver == "ipopt":
        opts["ipopt"] = {**_IPOPT_COMMON, **(_IPOPT_WARM if warm else {}), "max_iter": max_iter}
    else:
        opts["structure_detection"] = "auto"
        opts["equality"] = equality
        opts["fatrop"] = {"print_level": 0, "max_iter": max_iter}  # tol 1e-9 stalls its refinement
    return ca.nlpsol(f"tsa_{problem.variant.replace('-', '_')}_{problem.solver}_{problem.intervals}", problem.solver, nlp, opts)


def build(problem: OCPProblem, stage: Stage | None = None) -> Transcription:
    """Transcribe ``problem`` with the device's ``stage`` (default: :class:`TSAStage`); symbolic
    work only, the solvers are made on first use."""
    stage = TSAStage(problem) if stage is None else stage
    N, order = problem.intervals, problem.order
    nz, nu = order + len(stage.state_bounds[0]) + 1, 1 + len(stage.control_bounds[0])
    names = PARAMETERS + stage.parameters
    p = ca.SX.sym("p", len(names))
    c = {name: p[i] for i, name in enumerate(names)}
    delta, T, weight = c["delta"], c["t_ref"], c["weight"]
    scale = stage.payload_delta(delta)

    x, g = [], []
    t_cost = 0
    s_cost = 0
    costs: list = []
    zs = [ca.SX.sym(f"z{k}", nz) for k in range(N + 1)]
    us = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
    for k in range(N):
        z, u = zs[k], us[k]
        h = z[nz - 1]  # h N / T
        dtau = h / N  # the interval in units of T
        y_next = flow([z[i] for i in range(order)], u[0], dtau, order)
        x += [z, u]
        g += [zs[k + 1] - ca.vertcat(*y_next, *stage.free_flow(z, u, dtau), h)]
        if k == 0:  # boundary rows, not fixed bounds: fatrop wants them as stage equalities
            g += [z[i] for i in range(order)]
        if order == 2:
            g += stage.path_rows(c, z, u[0], stage.free(z, u, 0)) + stage.path_rows(c, y_next, u[0], stage.free(z, u, 1))
            smooth = weight * scale**2 * (u[0] / T**2) ** 2 * (y_next[0] - z[0])  # w_x ∫ Ẍ² ds
        else:
            g += stage.path_rows(c, z, z[2], stage.free(z, u, 0))
            smooth = weight * scale**2 * (u[0] / T**3) ** 2 * h * T / N  # w_x ∫ X⃛² dt
        t_cost = t_cost + h * T / N
        s_cost = s_cost + smooth
        step = stage.costs(c, z, u, dtau, dtau * T)
        costs = step if k == 0 else [a + b for a, b in zip(costs, step)]
    x.append(zs[N])
    g += [zs[N][i] for i in range(order)]
    if order == 3:
        g += stage.path_rows(c, zs[N], zs[N][2], stage.free(zs[N], None, 0))
    f = c["time_weight"] * t_cost + s_cost
    for term in costs:
        f = f + term
    xv, gv = ca.vertcat(*x), ca.vertcat(*g)
    nlp = {"x": xv, "p": p, "f": f / T, "g": gv}  # O(1) objective
    extra = ca.Function("ocp_costs", [xv, p], [t_cost, s_cost, *costs])
    return Transcription(problem, stage, nz, nu, xv.numel(), gv.numel(), nlp, extra, {})
