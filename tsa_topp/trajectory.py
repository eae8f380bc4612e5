"""The one trajectory type every planner returns.

A :class:`Trajectory` is the payload contraction X(t) as a piecewise polynomial in time (scipy's
``PPoly`` convention: on piece i, X = Σ_k c[k, i] (t − t_i)^(deg−k)), plus the transition it
realizes. Planners hand over their exact solution (the phase plane's constant-acceleration
pieces, the OCP's integrator polynomials, ruckig's jerk phases), never a resampled copy; the motor
quantities θ, θ̇, θ̈, τ, T and power are derived from the model on demand.

Outside [0, t_f] the trajectory is at rest at its start or goal.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, NamedTuple

import numpy as np

from . import model
from .checks import require_instance, require_int, require_number
from .errors import InvalidParameterError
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


class Trajectory:
    """Rest-to-rest payload motion X(t), t ∈ [0, t_f], as a piecewise polynomial.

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

    def __init__(self, transition: Transition, breaks, coeffs, info: PlanInfo | None = None,
                 warm_start: Any = None):
        require_instance("Trajectory.transition", transition, Transition)
        breaks = np.asarray(breaks, dtype=float)
        coeffs = np.atleast_2d(np.asarray(coeffs, dtype=float))
        if breaks.ndim != 1 or breaks.size < 2 or coeffs.shape[1] != breaks.size - 1:
            raise InvalidParameterError(
                f"Trajectory needs breaks of shape (n+1,) and coeffs of shape (deg+1, n); got "
                f"{breaks.shape} and {coeffs.shape}"
            )
        if not np.all(np.isfinite(breaks)) or not np.all(np.isfinite(coeffs)):
            raise InvalidParameterError("Trajectory breaks and coefficients must be finite")
        if breaks[0] != 0.0 or np.any(np.diff(breaks) <= 0.0):
            raise InvalidParameterError(
                f"Trajectory breaks must start at 0 and increase strictly (first {breaks[0]})"
            )
        self.transition = transition
        self.breaks = breaks
        self.coeffs = coeffs
        if info is not None:
            require_instance("Trajectory.info", info, PlanInfo)
        self.info: PlanInfo | None = info
        self.warm_start: Any = warm_start

    @property
    def duration(self) -> float:
        """Motion time t_f [s]."""
        return float(self.breaks[-1])

    @property
    def degree(self) -> int:
        return self.coeffs.shape[0] - 1

    # --- evaluation -------------------------------------------------------------------------
    def _derivative_coeffs(self, order: int) -> np.ndarray:
        c = self.coeffs
        for _ in range(order):
            deg = c.shape[0] - 1
            if deg == 0:
                return np.zeros((1, c.shape[1]))
            c = c[:-1] * np.arange(deg, 0, -1)[:, None]
        return c

    @staticmethod
    def _horner(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Σ_k c[k] tau^(deg−k) by Horner's rule; the rows of c broadcast against tau (a constant
        polynomial keeps the shape of its row: the dense samples of a piecewise-constant Ẍ stay
        one value per piece until the model needs them)."""
        out = c[0]
        for row in c[1:]:
            out = out * tau + row
        return out

    def derivatives(self, t, piece=None) -> tuple[np.ndarray, ...]:
        """X, Ẋ, Ẍ, X⃛ at times ``t`` (shape (M,)); rest at the ends outside [0, t_f].

        ``piece`` (shape (M,)) selects the polynomial piece explicitly, which gives one-sided
        values at breaks (the verifier samples both sides of every acceleration jump).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, 0.0, self.duration)
        if piece is None:
            piece = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0, self.breaks.size - 2)
        tau = tc - self.breaks[piece]
        out = [self._horner(self._derivative_coeffs(k)[:, piece], tau) for k in range(4)]
        outside = (t < 0.0) | (t > self.duration)
        for k in range(1, 4):
            out[k] = np.where(outside, 0.0, out[k])
        return tuple(out)

    def piece_ends(self, order: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``order``-th derivative of X at the start and at the end of every piece, each shape
        (n,) (the one-sided values at the breaks, as :meth:`derivatives` gives them)."""
        c = self._derivative_coeffs(order)
        return c[-1].copy(), self._horner(c, np.diff(self.breaks))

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

    def evaluate(self, t) -> TrajectorySamples:
        """States and model quantities at times ``t`` [s] (array_like, shape (M,)); outside
        [0, t_f] the payload is at rest at the nearer end. Non-finite times are refused."""
        try:
            t = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError):
            raise InvalidParameterError(f"Trajectory.evaluate: times must be numbers [s], got {t!r}") from None
        if not np.all(np.isfinite(t)):
            raise InvalidParameterError("Trajectory.evaluate: times must be finite [s]")
        return self.samples_at(t, *self.derivatives(t))

    def sample(self, rate_hz: float = 1000.0) -> TrajectorySamples:
        """Samples at a fixed rate from t = 0, with the last sample at or after t_f (at rest).

        Parameters
        ----------
        rate_hz : float — sample rate [Hz]; 1 kHz is the firmware loop rate.
        """
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise InvalidParameterError(f"sample rate = {rate_hz} Hz must be > 0")
        n = int(np.ceil(self.duration * rate_hz - 1e-9)) + 1
        t = np.arange(n) / rate_hz
        return self.samples_at(t, *self.derivatives(t))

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
        require_int("min_samples", min_samples, 1)
        require_int("per_piece", per_piece, 2)
        n = self.breaks.size - 1
        m = max(per_piece, 2, int(np.ceil(min_samples / n)))
        rows = n if block is None else max(1, require_int("block", block, 1) // m)
        frac = np.linspace(0.0, 1.0, m)
        coeffs = [self._derivative_coeffs(k) for k in range(4)]
        p, d = self.transition.params, self.transition.direction
        for first in range(0, n, rows):
            pieces = slice(first, min(first + rows, n))
            # one row per piece, so that each piece's coefficients broadcast along its row instead
            # of being gathered per sample; keep t inside the piece so that it is that piece's value
            start, end = self.breaks[:-1][pieces, np.newaxis], self.breaks[1:][pieces, np.newaxis]
            t = np.minimum(start + frac * (end - start), end)
            tau = t - start
            X, Xd, Xdd, Xddd = (self._horner(c[:, pieces, np.newaxis], tau) for c in coeffs)
            yield DenseBlock(t, X, Xd, Xdd, Xddd, model.motor_state(p, X, Xd, Xdd, d))

    def path(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path parameter s, ṡ, s̈ at times ``t`` (E11 inverted): s = (X − X_i)/Δ."""
        X, Xd, Xdd, _ = self.derivatives(t)
        d = self.transition.delta
        return (X - self.transition.start) / d, Xd / d, Xdd / d

    # --- export -----------------------------------------------------------------------------
    def to_csv(self, path: str | Path, rate_hz: float = 1000.0) -> int:
        """Write fixed-rate samples (t, X, Ẋ, Ẍ, θ, θ̇, τ, T) with unit-naming headers.

        Returns
        -------
        int — number of rows written.
        """
        smp = self.sample(rate_hz)
        header = ["t_s", "X_m", "Xd_m_s", "Xdd_m_s2", "theta_rad", "theta_dot_rad_s", "torque_Nm", "tension_N"]
        cols = [smp.t, smp.X, smp.Xd, smp.Xdd, smp.theta, smp.theta_dot, smp.torque, smp.tension]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in zip(*cols):
                w.writerow([f"{v:.9g}" for v in row])
        return smp.t.size

    def __repr__(self) -> str:
        tr = self.transition
        return (
            f"Trajectory({'?' if self.info is None else self.info.method}, {tr.start * 1e3:.4g} mm -> "
            f"{tr.goal * 1e3:.4g} mm, t_f = {self.duration * 1e3:.4g} ms, {self.breaks.size - 1} pieces)"
        )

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
        c = np.array(s_coeffs, dtype=float) * transition.delta
        c[-1] += transition.start
        return cls(transition, breaks, c, info)


