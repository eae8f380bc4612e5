"""An independent formulation of the pair's time-optimal problem, for the tests only: a direct
multiple-shooting OCP in *time* with free t_f, state (q, q̇), the two tensions as piecewise-constant
controls and q̈ from the joint equation E22, integrated by RK4 — no path parameter, no projection.
Torque and speed bounds at both ends of every interval (with that interval's tensions), T_i ≥ T_min,
T_i ≤ T_max as bounds. Solved by IPOPT from a naive guess (a cubic in time over 0.3 s, 10 N)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from tsa_topp import model
from tsa_topp.pair import PairTransition
from tsa_topp.pair.model import SIDES, string_motion, string_torque


def direct_time_ocp(tr: PairTransition, N: int, guess=None) -> tuple[float, tuple]:
    """t_f of the direct OCP on N intervals, and its solution (a guess for a finer N)."""
    pp, lim, d = tr.params, tr.limits, tr.direction
    X, U, h = ca.SX.sym("X", 2, N + 1), ca.SX.sym("U", 2, N), ca.SX.sym("h")

    def qdd(x, u):
        return (pp.pulley_radius * (u[0] - u[1]) - pp.joint_viscous * x[1] - pp.gravity_torque * ca.sin(x[0])
                - pp.joint_coulomb * d) / pp.joint_inertia

    def f(x, u):
        return ca.vertcat(x[1], qdd(x, u))

    g, lbg, ubg = [], [], []

    def rows(x, u):
        a = qdd(x, u)
        for i, (p, side) in enumerate(zip(pp.strings, lim.sides)):
            Xs, Xd, Xdd = string_motion(pp, i + 1, x[0], x[1], a)
            g.extend([string_torque(p, Xs, Xd, Xdd, u[i], SIDES[i] * d) / side.max_torque,
                      Xd / (model.jacobian(p, Xs) * side.max_speed)])
            lbg.extend([-1.0, -1.0])
            ubg.extend([1.0, 1.0])

    for k in range(N):
        x, u = X[:, k], U[:, k]
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        g.append(X[:, k + 1] - (x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)))
        lbg += [0.0, 0.0]
        ubg += [0.0, 0.0]
        rows(x, u)
        rows(X[:, k + 1], u)
    qd_lo, qd_hi = (0.0, np.inf) if d > 0 else (-np.inf, 0.0)
    lbx = np.concatenate([np.tile([-np.inf, qd_lo], N + 1), np.tile([s.min_tension for s in lim.sides], N), [1e-6]])
    ubx = np.concatenate([np.tile([np.inf, qd_hi], N + 1), np.tile(lim.max_tensions, N), [1e-2]])
    for i, v in ((0, tr.start), (1, 0.0), (2 * N, tr.goal), (2 * N + 1, 0.0)):
        lbx[i] = ubx[i] = v
    solver = ca.nlpsol("direct", "ipopt", {"x": ca.veccat(X, U, h), "f": 10.0 * N * h, "g": ca.vertcat(*g)},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 3000}})
    if guess is None:
        t = np.linspace(0.0, 1.0, N + 1)
        Xg = np.vstack([tr.start + tr.delta * (3 * t**2 - 2 * t**3), tr.delta * 6 * (t - t**2) / 0.3])
        Ug, hg = np.full((2, N), 10.0), 0.3 / N
    else:  # the coarser solution, interpolated
        Xc, Uc, hc = guess
        n0 = Uc.shape[1]
        tn, tc = np.linspace(0, 1, N + 1), (np.arange(N) + 0.5) / N
        Xg = np.vstack([np.interp(tn, np.linspace(0, 1, n0 + 1), r) for r in Xc])
        Ug = np.vstack([np.interp(tc, (np.arange(n0) + 0.5) / n0, r) for r in Uc])
        hg = hc * n0 / N
    res = solver(x0=np.concatenate([Xg.T.ravel(), Ug.T.ravel(), [hg]]), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    status = solver.stats()["return_status"]
    assert status == "Solve_Succeeded", status
    x = np.asarray(res["x"]).ravel()
    sol = (x[: 2 * (N + 1)].reshape(N + 1, 2).T, x[2 * (N + 1): -1].reshape(N, 2).T, x[-1])
    return N * float(x[-1]), sol
