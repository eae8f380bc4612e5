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

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import model
from ..checks import require_instance, require_int
from ..errors import InvalidParameterError
from ..plan_info import PlanInfo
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


def _derivative(c: np.ndarray, order: int) -> np.ndarray:
    for _ in range(order):
        deg = c.shape[0] - 1
        if deg == 0:
            return np.zeros((1, c.shape[1]))
        c = c[:-1] * np.arange(deg, 0, -1)[:, None]
    return c


def _horner(c: np.ndarray, piece: np.ndarray, tau: np.ndarray) -> np.ndarray:
    out = np.zeros_like(tau)
    for row in c:
        out = out * tau + row[piece]
    return out


def _check_pieces(name: str, coeffs, n: int) -> np.ndarray:
    c = np.atleast_2d(np.asarray(coeffs, dtype=float))
    if c.ndim != 2 or c.shape[1] != n:
        raise InvalidParameterError(f"PairTrajectory {name} must have shape (deg+1, {n}); got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise InvalidParameterError(f"PairTrajectory {name} must be finite")
    return c


class PairTrajectory:
    """Rest-to-rest joint motion q(t) with the free tension T₂(t), t ∈ [0, t_f].

    Parameters
    ----------
    transition : PairTransition — the move this trajectory realizes
    breaks : ndarray, shape (n+1,) — piece boundaries [s], breaks[0] = 0, strictly increasing
    q_coeffs : ndarray, shape (deg+1, n) — local polynomial coefficients of q [rad]
    tension_coeffs : ndarray, shape (deg_T+1, n) — local polynomial coefficients of T₂ [N]
    info : PlanInfo, optional — the planner's report (None: not planned)
    warm_start : optional — what a later solve of the same planner can start from (the pair OCP's
        :class:`~tsa_topp.ocp.OCPSolution`); None for the other planners
    """

    def __init__(self, transition: PairTransition, breaks, q_coeffs, tension_coeffs,
                 info: PlanInfo | None = None, warm_start: Any = None):
        require_instance("PairTrajectory.transition", transition, PairTransition)
        breaks = np.asarray(breaks, dtype=float)
        if breaks.ndim != 1 or breaks.size < 2 or not np.all(np.isfinite(breaks)):
            raise InvalidParameterError(f"PairTrajectory breaks must be finite, of shape (n+1,); got {breaks.shape}")
        if breaks[0] != 0.0 or np.any(np.diff(breaks) <= 0.0):
            raise InvalidParameterError(f"PairTrajectory breaks must start at 0 and increase strictly (first {breaks[0]})")
        self.transition = transition
        self.breaks = breaks
        self.q_coeffs = _check_pieces("q_coeffs", q_coeffs, breaks.size - 1)
        self.tension_coeffs = _check_pieces("tension_coeffs", tension_coeffs, breaks.size - 1)
        if info is not None:
            require_instance("PairTrajectory.info", info, PlanInfo)
        self.info: PlanInfo | None = info
        self.warm_start: Any = warm_start

    @property
    def duration(self) -> float:
        """Motion time t_f [s]."""
        return float(self.breaks[-1])

    @property
    def degree(self) -> int:
        return self.q_coeffs.shape[0] - 1

    def _locate(self, t, piece):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, 0.0, self.duration)
        if piece is None:
            piece = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0, self.breaks.size - 2)
        return t, piece, tc - self.breaks[piece]

    def derivatives(self, t, piece=None) -> tuple[np.ndarray, ...]:
        """q, q̇, q̈, q⃛ at times ``t`` (shape (M,)); at rest outside [0, t_f]. ``piece`` (shape (M,))
        selects the polynomial piece explicitly (one-sided values at breaks)."""
        t, piece, tau = self._locate(t, piece)
        out = [_horner(_derivative(self.q_coeffs, k), piece, tau) for k in range(4)]
        outside = (t < 0.0) | (t > self.duration)
        return tuple([out[0]] + [np.where(outside, 0.0, v) for v in out[1:]])

    def tension(self, t, piece=None) -> tuple[np.ndarray, np.ndarray]:
        """T₂ [N] and Ṫ₂ [N/s] at times ``t``; held at the end values outside [0, t_f]."""
        t, piece, tau = self._locate(t, piece)
        T2 = _horner(self.tension_coeffs, piece, tau)
        rate = _horner(_derivative(self.tension_coeffs, 1), piece, tau)
        return T2, np.where((t < 0.0) | (t > self.duration), 0.0, rate)

    def samples_at(self, t, piece=None) -> PairSamples:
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

    def evaluate(self, t) -> PairSamples:
        """States and model quantities at times ``t`` [s] (array_like); non-finite times are refused."""
        try:
            t = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError):
            raise InvalidParameterError(f"PairTrajectory.evaluate: times must be numbers [s], got {t!r}") from None
        if not np.all(np.isfinite(t)):
            raise InvalidParameterError("PairTrajectory.evaluate: times must be finite [s]")
        return self.samples_at(t)

    def sample(self, rate_hz: float = 1000.0) -> PairSamples:
        """Samples at a fixed rate from t = 0, the last at or after t_f (at rest) [Hz]."""
        if not (isinstance(rate_hz, (int, float)) and np.isfinite(rate_hz) and rate_hz > 0):
            raise InvalidParameterError(f"sample rate = {rate_hz} Hz must be > 0")
        n = int(np.ceil(self.duration * rate_hz - 1e-9)) + 1
        return self.samples_at(np.arange(n) / rate_hz)

    def dense(self, min_samples: int = 20000, per_piece: int = 5) -> PairSamples:
        """Samples covering every piece from its left to its right end (both one-sided values)."""
        require_int("min_samples", min_samples, 1)
        require_int("per_piece", per_piece, 2)
        n = self.breaks.size - 1
        m = max(per_piece, 2, int(np.ceil(min_samples / n)))
        h = np.diff(self.breaks)
        piece = np.repeat(np.arange(n), m)
        t = np.minimum(self.breaks[piece] + np.tile(np.linspace(0.0, 1.0, m), n) * h[piece], self.breaks[piece + 1])
        return self.samples_at(t, piece)

    def path(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path parameter s = (q − q_i)/Δq, ṡ, s̈ at times ``t``."""
        q, qd, qdd, _ = self.derivatives(t)
        tr = self.transition
        return (q - tr.start) / tr.delta, qd / tr.delta, qdd / tr.delta

    def to_csv(self, path: str | Path, rate_hz: float = 1000.0) -> int:
        """Write fixed-rate samples (:data:`CSV_COLUMNS`, unit in every header); returns the row count."""
        smp = self.sample(rate_hz)
        cols = [getattr(smp, f) for _, f in CSV_COLUMNS]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([h for h, _ in CSV_COLUMNS])
            for row in zip(*cols):
                w.writerow([f"{v:.9g}" for v in row])
        return smp.t.size

    def __repr__(self) -> str:
        tr = self.transition
        return (f"PairTrajectory({'?' if self.info is None else self.info.method}, {angle_text(tr.start)} -> {angle_text(tr.goal)}, "
                f"t_f = {self.duration * 1e3:.4g} ms, {self.breaks.size - 1} pieces)")

    @classmethod
    def from_path_pieces(cls, transition: PairTransition, breaks, s_coeffs, tension_coeffs,
                         info: PlanInfo | None = None) -> "PairTrajectory":
        """Build from pieces of the path parameter s(t) (q = q_i + Δq s) and of T₂(t)."""
        c = np.array(s_coeffs, dtype=float) * transition.delta
        c[-1] += transition.start
        return cls(transition, breaks, c, tension_coeffs, info)
