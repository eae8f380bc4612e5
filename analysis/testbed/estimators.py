r"""Velocity estimators a 1 kHz microcontroller would run on a quantized encoder (docs/testbed.md).

(The model-based state estimator, the disturbance-augmented Kalman filter, is :mod:`.kalman`; both
kinds offer the same two methods to the loop: :meth:`VelocityEstimator.start`, a running estimate
of (θ, ω, X, V) from the two readings, and :meth:`VelocityEstimator.loop_matrices`, that estimate
as a linear system for :mod:`.stability`.)

Every estimator here is a linear discrete filter from the position reading y_k to the velocity
estimate v̂_k, written once as a state-space system

    x_{k+1} = A x_k + B y_k,        v̂_k = C x_k + D y_k                    (T_s = control period)

and used twice from that one definition: the nonlinear simulation runs it sample by sample
(:meth:`VelocityEstimator.runner`) and the linearized loop of :mod:`tsa_topp.analysis.testbed.stability` includes
its dynamics (:meth:`VelocityEstimator.matrices`), so what is analysed is what is simulated.

Kinds (``kind``):

- ``"difference"`` — raw backward difference v̂_k = (y_k − y_{k−1}) / T_s (one count of the 18 µm
  encoder = 18 mm/s);
- ``"average"`` — position difference over M samples, v̂_k = (y_k − y_{k−M}) / (M T_s): the moving
  average of M raw differences, resolution 1/M of a count per sample, (M − 1)/2 samples of lag;
- ``"lowpass1"`` — raw difference through a first-order IIR low-pass at ``cutoff_hz``,
  v̂_k = v̂_{k−1} + a (Δy_k / T_s − v̂_{k−1}), a = 1 − exp(−2π f_c T_s);
- ``"lowpass2"`` — raw difference through a second-order Butterworth low-pass at ``cutoff_hz``
  (``scipy.signal.butter``, bilinear transform);
- ``"alpha-beta"`` — the α–β tracking observer (a steady-state Kalman filter of a constant-velocity
  model): predict p⁻ = p + T_s v, correct with r = y_k − p⁻: p = p⁻ + α r, v = v + (β / T_s) r.
  ``alpha``, ``beta`` default to the critically damped pair for the bandwidth ``cutoff_hz``
  (both observer poles at z = exp(−2π f_c T_s)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from tsa_topp import InvalidParameterError
from tsa_topp.checks import require_number

__all__ = ["VelocityEstimator", "ESTIMATOR_KINDS"]

ESTIMATOR_KINDS = ("difference", "average", "lowpass1", "lowpass2", "alpha-beta")


def _series(first: tuple, second: tuple) -> tuple:
    """State-space of ``second`` fed by the output of ``first`` (both (A, B, C, D), SISO)."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = A1
    A[n1:, :n1] = B2 @ C1
    A[n1:, n1:] = A2
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    return A, B, C, D2 @ D1


@dataclass(frozen=True)
class VelocityEstimator:
    """A linear velocity estimate from quantized positions (see the module docstring).

    Parameters
    ----------
    kind : str — one of :data:`ESTIMATOR_KINDS`
    cutoff_hz : float or None — cutoff [Hz] of the low-passes, bandwidth of the α–β observer
    samples : int — M of ``"average"`` (M = 1 is the raw difference)
    alpha, beta : float or None — α–β gains (None: critically damped at ``cutoff_hz``)
    """

    kind: str = "difference"
    cutoff_hz: float | None = None
    samples: int = 1
    alpha: float | None = None
    beta: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ESTIMATOR_KINDS:
            raise InvalidParameterError(f"velocity estimator {self.kind!r}; valid: {', '.join(ESTIMATOR_KINDS)}")
        if self.cutoff_hz is not None:
            require_number("cutoff_hz", self.cutoff_hz, 0.0, strict=True, unit="Hz")
        needs_fc = self.kind in ("lowpass1", "lowpass2") or (self.kind == "alpha-beta" and self.alpha is None)
        if needs_fc and not (self.cutoff_hz is not None and self.cutoff_hz > 0):
            raise InvalidParameterError(f"velocity estimator {self.kind!r} needs cutoff_hz > 0, got {self.cutoff_hz}")
        if not (isinstance(self.samples, int) and self.samples >= 1):
            raise InvalidParameterError(f"velocity estimator samples = {self.samples!r} must be an int >= 1")

    @property
    def label(self) -> str:
        if self.kind == "difference":
            return "raw difference"
        if self.kind == "average":
            return f"difference over {self.samples} samples"
        if self.kind == "alpha-beta" and self.alpha is not None:
            return f"alpha-beta observer (a={self.alpha:g}, b={self.beta:g})"
        return f"{self.kind} {self.cutoff_hz:g} Hz"

    def _alpha_beta(self, period: float) -> tuple[float, float]:
        if self.alpha is not None:
            return self.alpha, (self.beta if self.beta is not None else self.alpha**2 / (2.0 - self.alpha))
        # characteristic polynomial of the α–β error dynamics: z² − (2 − α − β) z + (1 − α);
        # a double root at ρ gives α = 1 − ρ², β = (1 − ρ)²
        rho = math.exp(-2.0 * math.pi * self.cutoff_hz * period)
        return 1.0 - rho * rho, (1.0 - rho) ** 2

    def matrices(self, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the filter y → v̂ at the period T_s [s]; shapes (n, n), (n, 1), (1, n), (1, 1)."""
        q = 1.0 / period
        if self.kind == "difference" or (self.kind == "average" and self.samples == 1):
            return np.zeros((1, 1)), np.ones((1, 1)), np.array([[-q]]), np.array([[q]])
        if self.kind == "average":
            M = self.samples                      # states y_{k−1} … y_{k−M} (a shift register)
            A = np.eye(M, k=-1)
            B = np.zeros((M, 1))
            B[0, 0] = 1.0
            C = np.zeros((1, M))
            C[0, -1] = -q / M
            return A, B, C, np.array([[q / M]])
        if self.kind == "alpha-beta":
            a, b = self._alpha_beta(period)
            # state (p_{k−1}, v_{k−1}); p⁻ = p + T v, r = y − p⁻
            P = np.array([[1.0, period], [0.0, 1.0]])
            K = np.array([[a], [b * q]])
            A = P - K @ np.array([[1.0, period]])
            return A, K, A[1:2, :], K[1:2, :]
        diff = (np.zeros((1, 1)), np.ones((1, 1)), np.array([[-q]]), np.array([[q]]))
        if self.kind == "lowpass1":
            a = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * period)
            lp = (np.array([[1.0 - a]]), np.array([[a]]), np.array([[1.0 - a]]), np.array([[a]]))
            return _series(diff, lp)
        from scipy import signal  # lowpass2

        b, a = signal.butter(2, self.cutoff_hz, fs=1.0 / period)
        A2, B2, C2, D2 = signal.tf2ss(b, a)
        return _series(diff, (A2, B2, C2, D2))

    # --- the estimator interface shared with KalmanEstimator ----------------------------------
    def start(self, period: float, theta_m: float, X_m: float, params=None,
              steps: tuple[float, float] = (0.0, 0.0)) -> "_VelocityRun":
        """A running estimate at rest at the readings: positions are the readings themselves,
        velocities this filter on each (``params`` and ``steps`` are not used: no model)."""
        return _VelocityRun(self.runner(period, theta_m), self.runner(period, X_m))

    def loop_matrices(self, X0: float, period: float, params=None):
        """(A, B, C, D) of the estimate as a linear system: inputs (θ reading, X reading, applied
        torque w), outputs (θ̂, ω̂, X̂, V̂) — one copy of the filter per encoder."""
        Ae, Be, Ce, De = self.matrices(period)
        n = Ae.shape[0]
        A = np.zeros((2 * n, 2 * n))
        A[:n, :n] = A[n:, n:] = Ae
        B = np.zeros((2 * n, 3))
        B[:n, 0:1] = Be
        B[n:, 1:2] = Be
        C = np.zeros((4, 2 * n))
        C[1, :n] = Ce[0]
        C[3, n:] = Ce[0]
        D = np.zeros((4, 3))
        D[0, 0] = D[2, 1] = 1.0
        D[1, 0] = D[3, 1] = De[0, 0]
        return A, B, C, D

    def loop_initial(self, theta_m: float, X_m: float, period: float) -> np.ndarray:
        """The state of :meth:`loop_matrices` that :meth:`start` begins in at the readings (deviations)."""
        Ae, Be, _, _ = self.matrices(period)
        rest = np.linalg.solve(np.eye(Ae.shape[0]) - Ae, Be[:, 0])
        return np.concatenate([rest * theta_m, rest * X_m])

    def runner(self, period: float, y0: float) -> Callable[[float], float]:
        """A per-sample function y_k ↦ v̂_k, started at rest at the reading y0 (steady state, v̂ = 0).

        Plain Python floats: it runs once per 1 kHz sample in the simulation loop.
        """
        q = 1.0 / period
        if self.kind == "difference" or (self.kind == "average" and self.samples == 1):
            last = [y0]

            def diff(y: float) -> float:
                v = (y - last[0]) * q
                last[0] = y
                return v
            return diff
        if self.kind == "average":             # a ring buffer, not the dense shift matrix
            M, buf, pos = self.samples, [y0] * self.samples, [0]
            qm = q / M

            def average(y: float) -> float:
                i = pos[0]
                v = (y - buf[i]) * qm              # buf[i] holds y_{k−M}
                buf[i] = y
                pos[0] = (i + 1) % M
                return v
            return average
        A, B, C, D = self.matrices(period)
        x0 = np.linalg.solve(np.eye(A.shape[0]) - A, B[:, 0] * y0)   # rest at y0
        Al, Bl, Cl, Dl = A.tolist(), B[:, 0].tolist(), C[0].tolist(), float(D[0, 0])
        n = len(Bl)
        state = x0.tolist()
        rng = range(n)

        def step(y: float) -> float:
            x = state
            v = Dl * y
            for i in rng:
                v += Cl[i] * x[i]
            new = [Bl[i] * y + sum(Al[i][j] * x[j] for j in rng) for i in rng]
            state[:] = new
            return v
        return step


class _VelocityRun:
    """Two velocity filters, one per encoder; positions pass through."""

    def __init__(self, theta: Callable[[float], float], X: Callable[[float], float]):
        self._th, self._x = theta, X

    def correct(self, theta_m: float, X_m: float) -> tuple[float, float, float, float]:
        return theta_m, self._th(theta_m), X_m, self._x(X_m)

    def predict(self, torque: float) -> None:
        """No model: nothing to predict."""
