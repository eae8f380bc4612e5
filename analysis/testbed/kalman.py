r"""A firmware-grade state estimator: the disturbance-augmented steady-state Kalman filter.

What a 1 kHz firmware engineer with two encoders reaches for first (docs/testbed.md §2): a
model-based observer that fuses the motor encoder and the linear encoder through a model of the
series-elastic string, so that neither velocity is a finite difference of one quantized reading.

Design model (stated, as the firmware would hold it)
----------------------------------------------------
- **Plant:** the frictionless testbed plant of :mod:`.plant` with the *identified* parameters
  (those the planner and controller use: stiffness scale 1), a string damping ratio
  ``damping_ratio`` (default: the testbed's ζ_s) and the driver saturation of the rig; linearized
  at rest over a grid of contractions (:func:`tsa_topp.analysis.testbed.linear.linearize_plant`) and
  sampled with a zero-order hold at the control period — the same discrete plant the stability
  analysis judges (:func:`~tsa_topp.analysis.testbed.linear.discrete_plant`).
- **Disturbance states:** two random walks, a torque d_τ on the motor (I ω̇ += d_τ) and a force
  d_F on the payload (m V̇ += d_F). They take up what the model leaves out — Coulomb friction and
  stiction, the reaction-torque mismatch, a wrong stiffness — so that none of it biases the
  position and velocity estimates (without them friction biases the payload estimate by a
  fraction of a millimetre: the ablation ``disturbances=False``). They are estimated, not fed back:
  the controller is E17 as published, on the estimate.
- **Noise:** measurement noise is the quantization of each encoder, variance q²/12 (q = 2π/4096 rad,
  18 µm); the encoder count is read at the centre of its cell (+q/2), as firmware does with a floor
  count. Process noise enters only the disturbance increments, with per-sample standard deviations
  a fixed fraction ``disturbance_noise`` of the identified Coulomb levels (σ_dτ = α τ_c,
  σ_dF = α F_c; the reference rig's levels if the design parameters have none): friction is the largest thing the model leaves out, so its level sets the scale;
  α trades how fast the disturbance estimate follows a change (a friction reversal is 2 τ_c) against
  how much encoder noise reaches the velocity estimates (and through D_X the torque). α is one of the
  estimator's unknowns in the calibration (docs/testbed.md §6), not tuned on any comparison.
- **Left out:** friction (as a model; it is a disturbance), the load cell (fusing it made the
  estimate sensitive to the damping mismatch in the prototype), quantization as anything but white
  noise, the slack of the string in the gains (the prediction below keeps it).

Filter (current-estimator form, gains scheduled over X)
-------------------------------------------------------
The steady-state Kalman gain of the augmented discrete plant (:func:`control.dlqe` on
(Φ, G, C, Q, R); current form M = P Cᵀ (C P Cᵀ + R)⁻¹ from its a-priori covariance P) is tabulated
over :data:`SCHEDULE_MM` and interpolated linearly in the predicted X. Once per sample k:

    correct:  x̂_k = ξ_k + M(ξ_X) (y_k − C ξ_k)          y = (θ reading, X reading) + q/2
    predict:  ξ_{k+1} = x̂_k + Γ(X̂_k) f(x̂_k, sat(w_k))

with f the frictionless nonlinear plant model (string slack included) plus the disturbance
estimates, w_k the torque applied over the coming period (the previous command: one sample of
delay) and Γ = ∫₀ᵀ e^{A τ} dτ of the augmented linear model (:func:`~.linear.zoh_pair`): at rest this
is exactly the linear filter the gain was designed for, so the linearized loop of
:mod:`.stability` is the loop that runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams
from tsa_topp.checks import require_number

from . import loop, physics
from .plant import DEFAULT_DAMPING_RATIO, Plant, PlantConfig, SimulationError

__all__ = ["KalmanEstimator", "KalmanDesign", "schedule", "steady_state_gain", "SCHEDULE_MM", "ENCODER_COUNTS", "LINEAR_RESOLUTION",
           "DEFAULT_DISTURBANCE_NOISE"]

#: The rig's encoders (docs/testbed.md): motor counts per revolution, payload resolution [m].
ENCODER_COUNTS = 4096
LINEAR_RESOLUTION = 18e-6
#: α of the default filter (docs/testbed.md §6: chosen from the admissible set).
DEFAULT_DISTURBANCE_NOISE = 0.01
#: Contractions the gains are designed at [mm] (interpolated in between, held beyond the ends).
SCHEDULE_MM = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0, 12.0, 14.0, 17.0, 20.0, 23.0, 26.0,
               30.0, 34.0, 38.0, 42.0, 46.0, 50.7)


@dataclass(frozen=True)
class KalmanEstimator:
    """Disturbance-augmented steady-state Kalman filter (see the module docstring).

    Parameters
    ----------
    disturbance_noise : float — α: per-sample std of the disturbance increments as a fraction of
        the design parameters' Coulomb levels (σ_dτ = α τ_c [N·m], σ_dF = α F_c [N]); > 0
    theta_noise : float — motor-encoder measurement std [rad] (default q/√12, q = 2π/4096)
    X_noise : float — linear-encoder measurement std [m] (default 18 µm/√12)
    damping_ratio : float or None — string damping ratio of the design model (None: the testbed's
        default ζ_s, :data:`~tsa_topp.analysis.testbed.plant.DEFAULT_DAMPING_RATIO`)
    disturbances : bool — with the two disturbance states (False: ablation)
    """

    disturbance_noise: float = DEFAULT_DISTURBANCE_NOISE
    theta_noise: float = 2.0 * math.pi / ENCODER_COUNTS / math.sqrt(12.0)
    X_noise: float = LINEAR_RESOLUTION / math.sqrt(12.0)
    damping_ratio: float | None = None
    disturbances: bool = True

    kind = "kalman"

    def __post_init__(self) -> None:
        if self.damping_ratio is not None:
            require_number("KalmanEstimator.damping_ratio", self.damping_ratio, 0.0)
        for name in ("disturbance_noise", "theta_noise", "X_noise"):
            require_number(f"KalmanEstimator.{name}", getattr(self, name), 0.0, strict=True)
        if not isinstance(self.disturbances, bool):
            raise InvalidParameterError(f"KalmanEstimator.disturbances = {self.disturbances!r} must be True or False")

    @property
    def label(self) -> str:
        parts = [f"α={self.disturbance_noise:g}"]
        if self.damping_ratio is not None:
            parts.append(f"design ζ_s={self.damping_ratio:g}")
        if not self.disturbances:
            parts.append("no disturbance states")
        return f"Kalman filter ({'; '.join(parts)})"

    def design(self, params: TSAParams, period: float) -> "KalmanDesign":
        """The gain schedule for the design parameters ``params`` at the period [s] (cached)."""
        return _design(self, params, float(period))

    # --- the estimator interface shared with VelocityEstimator --------------------------------
    def start(self, period: float, theta_m: float, X_m: float, params: TSAParams,
              steps: tuple[float, float] = (0.0, 0.0)) -> "_KalmanRun":
        """A running filter at rest at the readings (θ_m [rad], X_m [m]); ``steps`` are the encoders'
        count sizes (q_θ [rad], q_X [m]; 0 = ideal), whose half is added to each reading."""
        return self.design(params, period).start((theta_m, X_m), steps)

    def loop_matrices(self, X0: float, period: float, params: TSAParams):
        """(A, B, C, D) of the filter as it runs at X₀ [m], linearized: inputs (θ reading, X reading,
        applied torque w), outputs (θ̂, ω̂, X̂, V̂); shapes (6, 6), (6, 3), (4, 6), (4, 3)."""
        return self.design(params, period).loop_matrices(X0)

    def loop_initial(self, theta_m: float, X_m: float, period: float) -> np.ndarray:
        """The state of :meth:`loop_matrices` that :meth:`start` begins in at the readings (deviations):
        the prediction at the readings, at rest, no disturbance."""
        x = np.zeros(6 if self.disturbances else 4)
        x[0], x[2] = theta_m, X_m
        return x


def _augment(A: np.ndarray, B: np.ndarray, inertias: tuple[float, ...], disturbances: bool):
    """Continuous (A, B) of (θ_1, ω_1, …, y, ẏ[, d_1, …, d_N, d_y]): side j's disturbance torque enters
    ω̇_j by 1/I_j, the load's ÿ by 1/M (``inertias`` = (I_1, …, I_N, M))."""
    if not disturbances:
        return A, B
    m, k = A.shape[0], len(inertias)
    Aa = np.zeros((m + k, m + k))
    Aa[:m, :m] = A
    for j, inertia in enumerate(inertias):
        Aa[2 * j + 1, m + j] = 1.0 / inertia
    return Aa, np.vstack([B, np.zeros((k, B.shape[1]))])


@dataclass(frozen=True)
class KalmanDesign:
    """The gain schedule of one :class:`KalmanEstimator` for one set of design parameters.

    One design type for every device (the pair's filter, :mod:`.pair_kalman`, is one too): states
    (θ_1, ω_1, …, θ_N, ω_N, y, ẏ[, one disturbance per side and the load]), readings the motor
    angles and the load's y, scheduled over y.

    Attributes
    ----------
    X_grid : ndarray, shape (K,) — design points of the load coordinate y (contractions [m]; the
        pair's joint angles [rad])
    gains : ndarray, shape (K, n, N + 1) — current-estimator gains M (single: n = 6 with
        disturbances, else 4)
    gammas : ndarray, shape (K, n, n) — Γ = ∫₀ᵀ e^{Aτ}dτ of the augmented model
    A, B : ndarray, shapes (K, n, n), (K, n, N) — the continuous augmented model at each point
    poles : ndarray, shape (K, n) — estimator poles eig(Φ − L C) from ``ct.dlqe``
    plant : Plant or PairPlant — the frictionless design plant the prediction runs
    max_torque : float — the driver saturation the prediction applies [N·m]
    period : float [s]
    """

    X_grid: np.ndarray
    gains: np.ndarray
    gammas: np.ndarray
    A: np.ndarray
    B: np.ndarray
    poles: np.ndarray
    plant: Plant
    max_torque: float
    period: float

    @property
    def n(self) -> int:
        return self.gains.shape[1]

    def at(self, X: float) -> tuple[np.ndarray, np.ndarray]:
        """(M, Γ) interpolated linearly at X [m] (held beyond the grid), as the filter runs them."""
        xs = self.X_grid
        i = int(np.clip(np.searchsorted(xs, X, side="right") - 1, 0, xs.size - 2))
        w = float(np.clip((X - xs[i]) / (xs[i + 1] - xs[i]), 0.0, 1.0))
        return ((1 - w) * self.gains[i] + w * self.gains[i + 1],
                (1 - w) * self.gammas[i] + w * self.gammas[i + 1])

    def start(self, readings: tuple[float, ...], steps: tuple[float, ...]) -> "_KalmanRun":
        """A running filter at rest at the readings (each motor angle [rad], then y) whose counts are
        ``steps`` (motor [rad], load; 0 = ideal; half a count is added to each reading)."""
        return _KalmanRun(self, readings, steps)

    def loop_matrices(self, X0: float):
        """See :meth:`KalmanEstimator.loop_matrices`."""
        from .linear import linear_AB

        M, G = self.at(X0)
        p = self.plant.config.params
        Aa, Ba = _augment(*linear_AB(float(X0), self.plant.config), (p.inertia, p.mass), self.n == 6)
        n = self.n
        Phi = np.eye(n) + G @ Aa          # the prediction x̂ + Γ f(x̂) linearized at rest
        Bd = G @ Ba
        C = np.zeros((2, n))
        C[0, 0] = C[1, 2] = 1.0
        IMC = np.eye(n) - M @ C
        # state ξ (the prediction for this sample): x̂ = (I − M C) ξ + M y; ξ⁺ = Φ x̂ + Bd w
        A = Phi @ IMC
        B = np.hstack([Phi @ M, Bd])
        Cout = IMC[:4]
        D = np.hstack([M[:4], np.zeros((4, 1))])
        return A, B, Cout, D


def steady_state_gain(Phi: np.ndarray, G: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The filter's gain: ``ct.dlqe`` on the discrete (Φ, G, C, Q, R), in current-estimator form
    M = P Cᵀ (C P Cᵀ + R)⁻¹ from its a-priori covariance P; returns (M (n, p), poles eig(Φ − L C)).
    One definition for the single rig's filter and the pair's (:mod:`.pair_kalman`)."""
    import control as ct

    _, P, E = ct.dlqe(Phi, G, C, Q, R)
    return P @ C.T @ np.linalg.inv(C @ P @ C.T + R), E


def schedule(est: KalmanEstimator, plant: Any, points: np.ndarray, linear: Callable[[float], tuple],
             levels: tuple[float, ...], noises: tuple[float, ...], period: float) -> KalmanDesign:
    """The gain schedule of ``est``'s settings on a frictionless design plant of N sides (the single
    TSA's and the pair's filter are this one design).

    Parameters
    ----------
    plant : Plant or PairPlant — the design plant; points : (K,) — design points of the load's y
    linear : y -> (A (2N + 2, 2N + 2), B (2N + 2, N)) — the continuous plant at rest at y
    levels : (N + 1,) — the Coulomb levels that scale the disturbance increments (σ = α level)
    noises : (N + 1,) — measurement noise std of each reading (motor angles, then y)
    """
    from .linear import zoh_pair

    N = plant.side_constants.shape[0]
    inertias = tuple(float(v) for v in plant.side_constants[:, physics.SC.I]) + (
        float(plant.load_constants[physics.LC.M]),)
    Q = np.diag([(est.disturbance_noise * c) ** 2 for c in levels])
    R = np.diag([v**2 for v in noises])
    out: list[list[np.ndarray]] = [[], [], [], [], []]
    for y in points:
        Aa, Ba = _augment(*linear(float(y)), inertias, est.disturbances)
        n = Aa.shape[0]
        Phi, Gam = zoh_pair(Aa, period)
        C = np.zeros((N + 1, n))
        G = np.zeros((n, N + 1))
        for k, inertia in enumerate(inertias):
            C[k, 2 * k] = 1.0
            if est.disturbances:
                G[2 * N + 2 + k, k] = 1.0
            else:  # no disturbance states: the same increments as accelerations on each ω and on ẏ
                G[2 * k + 1, k] = period / inertia
        M, E = steady_state_gain(Phi, G, C, Q, R)
        for lst, v in zip(out, (M, Gam, Aa, Ba, E)):
            lst.append(v)
    M, Gam, A, B, E = (np.array(v) for v in out)
    return KalmanDesign(np.asarray(points, dtype=float), M, Gam, A, B, E, plant, float(plant.side_constants[0, physics.SC.SAT]),
                        float(period))


@lru_cache(maxsize=64)
def _design(est: KalmanEstimator, params: TSAParams, period: float) -> KalmanDesign:
    from .linear import linear_AB

    zeta = DEFAULT_DAMPING_RATIO if est.damping_ratio is None else est.damping_ratio
    cfg = PlantConfig(params=params, damping_ratio=zeta, friction=False, stiffness_scale=1.0, reaction="potential")
    plant = Plant(cfg)
    xs = np.array([x for x in SCHEDULE_MM if x * 1e-3 <= params.max_contraction + 1e-12]) * 1e-3
    if params.has_load_spring:   # only where the compliant string can hold the spring's load at rest
        xs = np.array([x for x in xs if _holds(plant, float(x))])
        if xs.size < 2:
            raise SimulationError(f"the string holds the load spring at rest at {xs.size} of the design contractions")
    ref = TSAParams()   # a frictionless design model still needs a disturbance scale: the reference rig's
    levels = (params.motor_coulomb or ref.motor_coulomb, params.payload_coulomb or ref.payload_coulomb)
    return schedule(est, plant, xs, lambda X: linear_AB(X, cfg), levels, (est.theta_noise, est.X_noise), period)


def _holds(plant: Plant, X: float) -> bool:
    try:
        plant.rest_state(X)
    except SimulationError:
        return False
    return True


class _KalmanRun:
    """The filter running sample by sample: its state vector (ξ, then the last x̂; layout of
    :data:`.loop.ESTIMATE_SIZE`) and the compiled correct/predict of :mod:`.loop`, which the
    closed-loop kernel runs on the same tables (:attr:`tables`)."""

    kind = loop.KALMAN

    def __init__(self, design: KalmanDesign, readings: tuple[float, ...], steps: tuple[float, ...]):
        self.design = design
        n = self.n = design.n
        scd, lcd = design.plant.side_constants, design.plant.load_constants
        self.sides = N = scd.shape[0]
        half = np.array([0.5 * (steps[0] if c < N else steps[-1]) for c in range(N + 1)])
        self.tables = (np.ascontiguousarray(design.X_grid), np.ascontiguousarray(design.gains),
                       np.ascontiguousarray(design.gammas[:, :, :2 * N + 2]), n, half, scd, lcd)
        self.state = np.zeros(loop.ESTIMATE_SIZE)
        self.state[0:2 * N + 1:2] = np.asarray(readings, dtype=float) + half
        self.state[n:2 * n] = self.state[:n]

    def correct(self, *readings: float) -> tuple[float, ...]:
        """x̂_k from the readings (each motor angle [rad], then y); returns its first 2N + 2 entries
        (θ̂_1, ω̂_1, …, ŷ, ẏ̂): for the single TSA (θ̂ [rad], ω̂ [rad/s], X̂ [m], V̂ [m/s])."""
        xs, Mt, _, n, half, _, _ = self.tables
        xh = np.zeros(loop.ESTIMATE_SIZE)
        loop.kalman_correct(xs, Mt, n, half, self.state, np.array(readings, dtype=float), xh)
        self.state[n:2 * n] = xh[:n]
        return tuple(float(v) for v in xh[:2 * self.sides + 2])

    def predict(self, *torques: float) -> None:
        """ξ_{k+1} from x̂_k under the torques applied over the coming period [N·m] (one per motor)."""
        xs, _, Gt, n, _, scd, lcd = self.tables
        if not loop.kalman_predict(xs, Gt, n, scd, lcd, self.state[n:2 * n], np.array(torques, dtype=float),
                                   self.state, np.zeros(self.sides), np.zeros(2 * self.sides + 2)):
            raise SimulationError("the estimator's model twisted the string beyond its length")

    @property
    def disturbance(self) -> tuple[float, ...]:
        """Current disturbance estimates (on each motor [N·m], then on the load: d_F [N] or the
        joint's [N·m]); zeros without disturbance states."""
        m, N = 2 * self.sides + 2, self.sides
        if self.n == m:
            return (0.0,) * (N + 1)
        return tuple(float(v) for v in self.state[self.n + m:2 * self.n])
