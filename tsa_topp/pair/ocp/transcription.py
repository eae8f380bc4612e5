r"""The pair's stage of the multiple-shooting transcription (:mod:`tsa_topp.ocp.transcription` writes
the layout, the chain on s, the rest-to-rest rows, the costs and the solvers once): the free tension
T₂ in units of 10 N (``ocp``: T₂ ≥ 0 at both ends of every interval, two controls; ``ocp-jerk``: a
state T₂ ≥ 0 with its rate Ṫ₂ T_ref as control), the pair's rows and its costs w_T ∫Ṫ₂² dt, w_c ∫T₂ dt.

Path rows, normalized by their bound (margins enter through the bounds): τ₁/τ_n,1, τ₂/τ_n,2 ∈
[−(1−ε), 1−ε]; T_i/T_min,i ∈ [1+ε, (1−ε) T_max,i/T_min,i]; speed ṡ T_ref − (1−ε) θ̇_n,i J_i
T_ref/(ρ|Δq|) ≤ 0 — E20–E22 from :func:`tsa_topp.pair.model.motor_torques` on CasADi symbols, the
verifier's own model.
"""
from __future__ import annotations

import math

from ... import model
from ...ocp.transcription import Stage
from ..model import motor_torques, string_motion

__all__ = ["PairStage", "TENSION_SCALE"]

TENSION_SCALE = 10.0  # N


class PairStage(Stage):
    """The pair's rows (both motors and strings), its free tension and its two cost terms."""

    parameters = ("tension_rate_weight", "cocontraction_weight")
    rows = 6  # per evaluation point: torque_1, torque_2, tension_1, tension_2, speed_1, speed_2

    def __init__(self, problem) -> None:
        super().__init__(problem)
        jerk = problem.order == 3
        self.state_bounds = ([0.0], [math.inf]) if jerk else ([], [])
        self.control_bounds = ([-math.inf], [math.inf]) if jerk else ([0.0, 0.0], [math.inf, math.inf])

    def row_bounds(self, margin: float) -> tuple[list, list]:
        lim = self.problem.limits
        t_hi = [(1.0 - margin) * t / s.min_tension for t, s in zip(lim.max_tensions, lim.sides)]
        return [-(1.0 - margin)] * 2 + [1.0 + margin] * 2 + [-math.inf] * 2, [1.0 - margin] * 2 + t_hi + [0.0] * 2

    def path_rows(self, c: dict, y, acc, free: list) -> list:
        pp, lim, T, delta = self.problem.params, self.problem.limits, c["t_ref"], c["delta"]
        t2 = TENSION_SCALE * free[0]
        q, qd, qdd = c["start"] + y[0] * delta, delta * y[1] / T, delta * acc / T**2
        tau1, tau2, T1 = motor_torques(pp, q, qd, qdd, t2, c["direction"])
        out = [tau1 / lim.side_1.max_torque, tau2 / lim.side_2.max_torque,
               T1 / lim.side_1.min_tension, t2 / lim.side_2.min_tension]
        for i, (par, side) in enumerate(zip(pp.strings, lim.sides), 1):
            X = string_motion(pp, i, q, 0.0, 0.0)[0]
            out.append(y[1] - (1.0 - c["margin"]) * side.max_speed * model.jacobian(par, X) * T
                       / (pp.pulley_radius * (delta * c["direction"])))
        return out

    def payload_delta(self, delta):
        return self.problem.params.pulley_radius * delta

    def free(self, z, u, end: int) -> list:
        return [z[3]] if self.problem.order == 3 else [u[1 + end]]

    def free_flow(self, z, u, dtau) -> list:
        return [z[3] + u[1] * dtau] if self.problem.order == 3 else []

    def costs(self, c: dict, z, u, dtau, dt) -> list:
        w_T, w_c, Ts = c["tension_rate_weight"], c["cocontraction_weight"], TENSION_SCALE
        if self.problem.order == 2:
            return [0, w_c * Ts * 0.5 * (u[1] + u[2]) * dt]
        return [w_T * (Ts * u[1] / c["t_ref"]) ** 2 * dt, w_c * Ts * (z[3] + 0.5 * u[1] * dtau) * dt]
