"""The one trajectory type every pair planner returns.

A :class:`PairTrajectory` is the joint angle q(t) and the free tension T₂(t) (docs/model.md §6.1:
E22 then fixes T₁ = T₂ + ΔT), each a piecewise polynomial in time on the same breaks (scipy's
``PPoly`` convention, highest power first), plus the move it realizes. Planners hand over their
exact pieces; both motors' θ_i, θ̇_i, θ̈_i, τ_i, both tensions and the power are derived from the
pair model (:mod:`tsa_topp.pair.model`) at any time. T₂ may jump at a break (a bang-bang plan's
torque does) or be continuous (the jerk OCP's).

Outside [0, t_f] the joint is at rest at its start or goal, with T₂ held at its end value.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import model
from ..piecewise import PlannedMotion
from .model import SIDES, string_motion, string_torque, tension_difference
from .transition import PairTransition, angle_text

__all__ = ["PairTrajectory", "PairSamples", "CSV_COLUMNS"]

#: CSV header (unit in every name) and the PairSamples field of each column
CSV_COLUMNS = (("t_s", "t"), ("q_rad", "q"), ("qd_rad_s", "qd"), ("qdd_rad_s2", "qdd"),
               ("tension_1_N", "tension_1"), ("tension_2_N", "tension_2"),
               ("theta_1_rad", "theta_1"), ("theta_dot_1_rad_s", "theta_dot_1"), ("torque_1_Nm", "torque_1"),
               ("theta_2_rad", "theta_2"), ("theta_dot_2_rad_s", "theta_dot_2"), ("torque_2_Nm", "torque_2"),
               ("X_1_m", "X_1"), ("X_2_m", "X_2"))


@dataclass(frozen=True)
class PairSamples:
    """States and model quantities at sample times; every array has shape (M,).

    Attributes
    ----------
    t [s]; q [rad], qd [rad/s], qdd [rad/s²], qddd [rad/s³]; tension_1, tension_2 [N];
    tension_2_rate Ṫ₂ [N/s]; per string i: X_i [m], Xd_i [m/s], theta_i [rad], theta_dot_i
    [rad/s], theta_ddot_i [rad/s²], torque_i [N·m], power_i = τ_i θ̇_i [W].
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray
    tension_1: np.ndarray
    tension_2: np.ndarray
    tension_2_rate: np.ndarray
    X_1: np.ndarray
    X_2: np.ndarray
    Xd_1: np.ndarray
    Xd_2: np.ndarray
    theta_1: np.ndarray
    theta_2: np.ndarray
    theta_dot_1: np.ndarray
    theta_dot_2: np.ndarray
    theta_ddot_1: np.ndarray
    theta_ddot_2: np.ndarray
    torque_1: np.ndarray
    torque_2: np.ndarray
    power_1: np.ndarray
    power_2: np.ndarray


class PairTrajectory(PlannedMotion):
    """Rest-to-rest joint motion q(t) with the free tension T₂(t), t ∈ [0, t_f]: two channels of
    :class:`~tsa_topp.piecewise.PlannedMotion` on the same breaks.

    Parameters
    ----------
    transition : PairTransition — the move this trajectory realizes
    breaks : ndarray, shape (n+1,) — piece boundaries [s], breaks[0] = 0, strictly increasing
    q_coeffs : ndarray, shape (deg+1, n) — local polynomial coefficients of q [rad]
    tension_coeffs : ndarray, shape (deg_T+1, n) — local polynomial coefficients of T₂ [N]
    info, warm_start : keywords, as for :class:`~tsa_topp.piecewise.PlannedMotion` (the pair OCP's
        warm start is its :class:`~tsa_topp.ocp.OCPSolution`)
    """

    CHANNELS = ("q_coeffs", "tension_coeffs")
    CSV_COLUMNS, MOVE, point_text = CSV_COLUMNS, PairTransition, staticmethod(angle_text)
    q_coeffs: np.ndarray
    tension_coeffs: np.ndarray

    def derivatives(self, t, piece=None) -> tuple[np.ndarray, ...]:
        """q, q̇, q̈, q⃛ at times ``t`` (shape (M,)); at rest outside [0, t_f]. ``piece`` (shape (M,))
        selects the polynomial piece explicitly (one-sided values at breaks)."""
        return self.values("q_coeffs", t, piece)

    def tension(self, t, piece=None) -> tuple[np.ndarray, np.ndarray]:
        """T₂ [N] and Ṫ₂ [N/s] at times ``t``; held at the end values outside [0, t_f]."""
        return self.values("tension_coeffs", t, piece, orders=(0, 1))

    def samples_at(self, t, piece=None) -> PairSamples:
        """Both strings' and motors' quantities at times ``t`` (shape (M,)) from the pair model."""
        q, qd, qdd, qddd = self.derivatives(t, piece)
        T2, T2d = self.tension(t, piece)
        tr = self.transition
        pp, d = tr.params, tr.direction
        T1 = T2 + tension_difference(pp, q, qd, qdd, d)
        per = {}
        for i, (p, T) in enumerate(zip(pp.strings, (T1, T2)), 1):
            X, Xd, Xdd = string_motion(pp, i, q, qd, qdd)
            theta, theta_dot, theta_ddot = model.motor_kinematics(p, X, Xd, Xdd)
            tau = string_torque(p, X, Xd, Xdd, T, SIDES[i - 1] * d)
            per.update({f"X_{i}": X, f"Xd_{i}": Xd, f"theta_{i}": theta, f"theta_dot_{i}": theta_dot,
                        f"theta_ddot_{i}": theta_ddot, f"torque_{i}": tau, f"power_{i}": tau * theta_dot})
        return PairSamples(t=np.atleast_1d(np.asarray(t, dtype=float)), q=q, qd=qd, qdd=qdd, qddd=qddd,
                           tension_1=T1, tension_2=T2, tension_2_rate=T2d, **per)

    _samples = samples_at  # what PiecewiseMotion evaluates and samples through

    def dense(self, min_samples: int = 20000, per_piece: int = 5) -> PairSamples:
        """Samples covering every piece from its left to its right end (both one-sided values)."""
        ((_, t, _),) = self.dense_layout(min_samples, per_piece)
        return self.samples_at(t.ravel(), np.repeat(np.arange(self.breaks.size - 1), t.shape[1]))
