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

from . import loop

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
        return _VelocityRun(self, period, theta_m, X_m)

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

    def kernel_matrices(self, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(A, B[:, 0], C[0], D[0, 0]) contiguous, as :func:`.loop.filter_step` takes them."""
        A, B, C, D = self.matrices(period)
        return (np.ascontiguousarray(A, dtype=float), np.ascontiguousarray(B[:, 0], dtype=float),
                np.ascontiguousarray(C[0], dtype=float), float(D[0, 0]))

    def rest(self, period: float, y0: float) -> np.ndarray:
        """The filter state at rest at the reading y0 (steady state, v̂ = 0)."""
        A, B, _, _ = self.matrices(period)
        return np.linalg.solve(np.eye(A.shape[0]) - A, B[:, 0] * y0)

    def runner(self, period: float, y0: float) -> Callable[[float], float]:
        """A per-sample function y_k ↦ v̂_k, started at rest at the reading y0 (steady state, v̂ = 0);
        the compiled :func:`.loop.filter_step`, as the closed-loop kernel runs it."""
        A, B, C, D = self.kernel_matrices(period)
        state = self.rest(period, y0)

        def step(y: float) -> float:
            return float(loop.filter_step(A, B, C, D, state, float(y)))
        return step


class _VelocityRun:
    """Two velocity filters, one per encoder (states in [0:6] and [6:12] of :attr:`state`);
    positions pass through."""

    kind = loop.LINEAR

    def __init__(self, est: VelocityEstimator, period: float, theta_m: float, X_m: float):
        self.tables = est.kernel_matrices(period)
        ne = self.tables[1].size
        if ne > 6:
            raise InvalidParameterError(f"velocity estimator {est.label!r} has {ne} states; at most 6 are supported")
        self.state = np.zeros(loop.ESTIMATE_SIZE)
        self.state[:ne] = est.rest(period, theta_m)
        self.state[6:6 + ne] = est.rest(period, X_m)

    def correct(self, theta_m: float, X_m: float) -> tuple[float, float, float, float]:
        A, B, C, D = self.tables
        om = loop.filter_step(A, B, C, D, self.state[0:6], float(theta_m))
        v = loop.filter_step(A, B, C, D, self.state[6:12], float(X_m))
        return float(theta_m), float(om), float(X_m), float(v)

    def predict(self, torque: float) -> None:
        """No model: nothing to predict."""
