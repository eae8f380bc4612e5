"""The one trajectory type every planner returns.

A :class:`Trajectory` is the payload contraction X(t) as a piecewise polynomial in time (scipy's
``PPoly`` convention: on piece i, X = Σ_k c[k, i] (t − t_i)^(deg−k)), plus the transition it
realizes. Planners hand over their exact solution (the phase plane's constant-acceleration
pieces, the OCP's integrator polynomials, ruckig's jerk phases), never a resampled copy; the motor
quantities θ, θ̇, θ̈, τ, T and power are derived from the model on demand.

Outside [0, t_f] the trajectory is at rest at its start or goal.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator, NamedTuple

import numpy as np

from . import model
from .checks import require_number
from .piecewise import PlannedMotion, derivative, horner
from .plan_info import PlanInfo
from .transition import Transition

__all__ = ["Trajectory", "TrajectorySamples", "DenseBlock"]


@dataclass(frozen=True)
class TrajectorySamples:
    """States and model quantities at sample times; every array has shape (M,).

    Attributes
    ----------
    t [s]; X [m], Xd [m/s], Xdd [m/s²], Xddd [m/s³]; theta [rad], theta_dot [rad/s],
    theta_ddot [rad/s²]; torque τ [N·m]; tension T [N]; power τ θ̇ [W].
    """

    t: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    Xdd: np.ndarray
    Xddd: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    torque: np.ndarray
    tension: np.ndarray
    power: np.ndarray


class DenseBlock(NamedTuple):
    """The dense samples of consecutive whole pieces (:meth:`Trajectory.dense_blocks`), unflattened.

    Every array has one row per piece and one column per sample of the piece, shape (pieces, m),
    or one column only where the value is constant along a piece (a piecewise-constant Ẍ or X⃛):
    broadcast it against ``t``. Flattened in C order they are in time order, as :meth:`dense`.

    Attributes
    ----------
    t [s]; X [m], Xd [m/s], Xdd [m/s²], Xddd [m/s³]; state : model.MotorState — θ, θ̇, θ̈, T, τ
    """

    t: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    Xdd: np.ndarray
    Xddd: np.ndarray
    state: model.MotorState


class Trajectory(PlannedMotion):
    """Rest-to-rest payload motion X(t), t ∈ [0, t_f], as a piecewise polynomial (one channel of
    :class:`~tsa_topp.piecewise.PlannedMotion`).

    Parameters
    ----------
    transition : Transition — the move this trajectory realizes
    breaks : ndarray, shape (n+1,) — piece boundaries [s], breaks[0] = 0, strictly increasing
    coeffs : ndarray, shape (deg+1, n) — local polynomial coefficients of X [m], highest power first
    info : PlanInfo, optional — the planner's report (None: not planned)
    warm_start : optional — what a later solve of the same planner can start from (the OCP's
        :class:`~tsa_topp.ocp.OCPSolution`); None for the other planners

    Attributes
    ----------
    info : PlanInfo or None; warm_start : object or None — as given (a planner sets them on the
        trajectory it returns)
    """

    CHANNELS = ("coeffs",)
    CSV_COLUMNS = (("t_s", "t"), ("X_m", "X"), ("Xd_m_s", "Xd"), ("Xdd_m_s2", "Xdd"), ("theta_rad", "theta"),
                   ("theta_dot_rad_s", "theta_dot"), ("torque_Nm", "torque"), ("tension_N", "tension"))
    MOVE = Transition
    coeffs: np.ndarray

    def __init__(self, transition: Transition, breaks, coeffs, info: PlanInfo | None = None,
                 warm_start: Any = None):
        super().__init__(transition, breaks, coeffs, info=info, warm_start=warm_start)

    @staticmethod
    def point_text(y: float) -> str:
        return f"{y * 1e3:.4g} mm"

    # --- evaluation -------------------------------------------------------------------------
    def derivatives(self, t, piece=None) -> tuple[np.ndarray, ...]:
        """X, Ẋ, Ẍ, X⃛ at times ``t`` (shape (M,)); rest at the ends outside [0, t_f].

        ``piece`` (shape (M,)) selects the polynomial piece explicitly, which gives one-sided
        values at breaks (the verifier samples both sides of every acceleration jump).
        """
        return self.values("coeffs", t, piece)

    def samples_at(self, t, X, Xd, Xdd, Xddd, state: model.MotorState | None = None) -> TrajectorySamples:
        """Samples at times ``t`` from the payload states there (arrays of one shape or broadcast
        against ``t``) and their motor side (computed here in one pass if not given:
        :func:`~tsa_topp.model.motor_state`)."""
        if state is None:
            state = model.motor_state(self.transition.params, X, Xd, Xdd, self.transition.direction)

        def flat(v):
            v = np.asarray(v)
            return (v if v.shape == t.shape else np.broadcast_to(v, t.shape).copy()).ravel()

        t, X, Xd, Xdd, Xddd, theta, theta_dot, theta_ddot, torque, T = map(flat, (
            t, X, Xd, Xdd, Xddd, state.theta, state.theta_dot, state.theta_ddot, state.torque, state.tension))
        return TrajectorySamples(
            t=t, X=X, Xd=Xd, Xdd=Xdd, Xddd=Xddd, theta=theta, theta_dot=theta_dot, theta_ddot=theta_ddot,
            torque=torque, tension=T, power=torque * theta_dot,
        )

    def _samples(self, t, piece=None) -> TrajectorySamples:
        return self.samples_at(t, *self.derivatives(t, piece))

    def dense(self, min_samples: int = 20000, per_piece: int = 5) -> TrajectorySamples:
        """Samples covering every piece from its left to its right end (both one-sided values).

        Parameters
        ----------
        min_samples : int — lower bound on the total sample count
        per_piece : int — lower bound on the samples in each piece (≥ 2)
        """
        (block,) = self.dense_blocks(min_samples, per_piece, block=None)
        return self.samples_at(*block)

    def dense_blocks(self, min_samples: int = 20000, per_piece: int = 5,
                     block: int | None = 4096) -> Iterator[DenseBlock]:
        """The samples of :meth:`dense` with their model state, in time order, as consecutive
        blocks of whole pieces of about ``block`` samples each (all pieces in one with None).

        For reductions over the samples (the verifier). Small blocks keep a call's memory small:
        glibc hands freed memory above its trim threshold back to the system, so a call whose
        arrays add up to megabytes (11 arrays of 20k samples, and the model's temporaries) faults
        all of it in again on the next call, and that costs more than the arithmetic.

        Parameters
        ----------
        min_samples, per_piece : int — as for :meth:`dense`
        block : int or None — samples per block (≥ 1; a block holds at least one piece)
        """
        coeffs = [derivative(self.coeffs, k) for k in range(4)]
        p, d = self.transition.params, self.transition.direction
        for pieces, t, tau in self.dense_layout(min_samples, per_piece, block):
            # each piece's coefficients broadcast along its row instead of being gathered per sample
            X, Xd, Xdd, Xddd = (horner(c[:, pieces, np.newaxis], tau) for c in coeffs)
            yield DenseBlock(t, X, Xd, Xdd, Xddd, model.motor_state(p, X, Xd, Xdd, d))

    @classmethod
    def min_jerk(cls, transition: Transition, duration: float, method: str = "min-jerk") -> "Trajectory":
        """The minimum-jerk rest-to-rest quintic X = X_i + Δ (10τ³ − 15τ⁴ + 6τ⁵), τ = t / duration
        [s] (not time-optimal: the slow plans of the rig facts and the identification's moves)."""
        require_number("duration", duration, 0.0, strict=True, unit="s")
        d = float(duration)
        c = np.array([6.0 / d**5, -15.0 / d**4, 10.0 / d**3, 0.0, 0.0, 0.0]) * transition.delta
        c[-1] += transition.start
        return cls(transition, [0.0, d], c[:, None], PlanInfo(method))

    @classmethod
    def from_path_pieces(cls, transition: Transition, breaks, s_coeffs, info: PlanInfo | None = None) -> "Trajectory":
        """Build from piecewise polynomials of the path parameter s(t) (E11: X = X_i + Δ s)."""
        return super().from_path_pieces(transition, breaks, s_coeffs, info=info)


