r"""The single rig's Kalman filter generalized to the pair: one filter on both motors and the joint.

The filter is the one of :mod:`.kalman` — the same settings (:class:`~.kalman.KalmanEstimator`:
α, encoder noise, design damping, with or without disturbance states), the same design (the
frictionless testbed plant with the identified parameters and the rig's string damping, linearized
at rest, sampled with a ZOH, steady-state gain of ``ct.dlqe`` in current-estimator form
M = P Cᵀ (C P Cᵀ + R)⁻¹, scheduled and interpolated) and the same run (correct with the readings
at the centre of their counts, predict with the nonlinear plant model plus the disturbance
estimates, ξ⁺ = x̂ + Γ f(x̂, sat w)) — on the pair's plant (:class:`.pair_plant.PairPlant`):

- states (θ₁, ω₁, θ₂, ω₂, q, q̇) and three random-walk disturbances d_τ1, d_τ2 on the motors and
  d_q on the joint (process noise α τ_c,1, α τ_c,2, α τ_cq per sample: the Coulomb levels, as on
  the single rig);
- readings (θ₁, θ₂, q): both motor encoders and the joint encoder, noise q²/12 of each count;
- linearized at rest (central differences of the frictionless pair plant, both strings at the
  least co-contraction that holds the joint: the lower at 5 N) at 15 joint angles over the
  range, interpolated linearly in the predicted q.

Why one filter on the pair and not one single-rig filter per side: a side's filter would model its
string carrying the joint alone, but the joint is held by both strings — its mode is √2 faster
than that model's, which is the "string stiffer than identified" that makes the single rig's loop
unstable (docs/testbed.md §6); a prototype run that way rang at the torque limit from the first
sample (docs/testbed.md §8).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from tsa_topp.pair import PairParams

from .kalman import KalmanEstimator, steady_state_gain
from .linear import zoh_pair
from .plant import DEFAULT_DAMPING_RATIO
from .pair_plant import PairPlant, PairPlantConfig, PairPlantState

__all__ = ["PairKalmanDesign", "design_pair_kalman", "PairKalmanRun", "DESIGN_ANGLES", "DESIGN_LOWER_TENSION"]

#: joint angles the gains are designed at (this many, evenly over 98 % of the admissible range)
DESIGN_ANGLES = 15
#: the lower string's tension at the design rest states [N] (the reference T_min)
DESIGN_LOWER_TENSION = 5.0


@dataclass(frozen=True)
class PairKalmanDesign:
    """The gain schedule over q of one :class:`~.kalman.KalmanEstimator`'s settings on one pair.

    Attributes
    ----------
    q_grid : ndarray (K,) [rad]; gains : ndarray (K, n, 3); gammas : ndarray (K, n, n);
    poles : ndarray (K, n) — eig(Φ − L C); plant : PairPlant (frictionless design plant);
    max_torque [N·m]; steps : (q_θ [rad], q_θ [rad], q_q [rad]) the counts the readings are centred in
    """

    q_grid: np.ndarray
    gains: np.ndarray
    gammas: np.ndarray
    poles: np.ndarray
    plant: PairPlant
    max_torque: float
    steps: tuple[float, float, float]

    @property
    def n(self) -> int:
        return self.gains.shape[1]

    def at(self, q: float) -> tuple[np.ndarray, np.ndarray]:
        """(M, Γ) interpolated linearly at q [rad] (held beyond the grid)."""
        xs = self.q_grid
        i = int(np.clip(np.searchsorted(xs, q, side="right") - 1, 0, xs.size - 2))
        w = float(np.clip((q - xs[i]) / (xs[i + 1] - xs[i]), 0.0, 1.0))
        return (1 - w) * self.gains[i] + w * self.gains[i + 1], (1 - w) * self.gammas[i] + w * self.gammas[i + 1]

    def start(self, readings: tuple[float, float, float]) -> "PairKalmanRun":
        """A running filter at rest at the readings (θ₁, θ₂, q) [rad]."""
        return PairKalmanRun(self, readings)


def _f(plant: PairPlant, x: np.ndarray, u: tuple[float, float]) -> np.ndarray:
    s = PairPlantState(*x[:6])
    a1, a2, aq = plant.accelerations(s, u)
    return np.array([x[1], a1, x[3], a2, x[5], aq])


def _linear(plant: PairPlant, q0: float) -> np.ndarray:
    """Continuous A (6, 6) of the frictionless pair at rest at q0, by central differences."""
    pp = plant.config.params
    D = pp.gravity_torque * math.sin(q0) / pp.pulley_radius          # T₁ − T₂ at rest
    T2 = max(DESIGN_LOWER_TENSION, DESIGN_LOWER_TENSION - D)
    s = plant.rest_state(q0, (T2 + D, T2))
    x0 = np.array([s.theta_1, 0.0, s.theta_2, 0.0, s.q, 0.0])
    _, R1, _, R2 = plant.strings(s)
    u0 = (R1, R2)
    steps = (1e-6, 1e-4, 1e-6, 1e-4, 1e-8, 1e-6)
    A = np.zeros((6, 6))
    for j, h in enumerate(steps):
        e = np.zeros(6)
        e[j] = h
        A[:, j] = (_f(plant, x0 + e, u0) - _f(plant, x0 - e, u0)) / (2 * h)
    return A


@lru_cache(maxsize=16)
def design_pair_kalman(est: KalmanEstimator, pp: PairParams, period: float, theta_step: float,
                       joint_step: float) -> PairKalmanDesign:
    """The pair filter of ``est``'s settings on the identified pair ``pp`` (cached).

    Parameters
    ----------
    est : KalmanEstimator — α, θ noise, design damping, disturbance states (its X noise is replaced
        by the joint encoder's, ``joint_step``² / 12)
    pp : PairParams; period : float [s]; theta_step, joint_step : float — counts [rad] (0: ideal)
    """
    zeta = DEFAULT_DAMPING_RATIO if est.damping_ratio is None else est.damping_ratio
    plant = PairPlant(PairPlantConfig(params=pp, damping_ratio=zeta, friction=False, stiffness_scale=1.0))
    lo, hi = pp.angle_range
    mid, half = 0.5 * (lo + hi), 0.49 * (hi - lo)
    qs = np.linspace(mid - half, mid + half, DESIGN_ANGLES)
    p1, p2 = pp.strings
    inertias = (p1.inertia, p2.inertia, pp.joint_inertia)
    ref = PairParams()  # a frictionless design model still needs a disturbance scale: the reference pair's
    levels = (p1.motor_coulomb or ref.tsa_1.motor_coulomb, p2.motor_coulomb or ref.tsa_2.motor_coulomb,
              pp.joint_coulomb or ref.joint_coulomb)
    Q = np.diag([(est.disturbance_noise * c) ** 2 for c in levels])
    jn = joint_step / math.sqrt(12.0) if joint_step > 0 else est.X_noise / pp.pulley_radius
    R = np.diag([est.theta_noise**2, est.theta_noise**2, jn**2])
    gains, gammas, poles = [], [], []
    for q0 in qs:
        A = _linear(plant, float(q0))
        if est.disturbances:
            Aa = np.zeros((9, 9))
            Aa[:6, :6] = A
            for k, (row, inertia) in enumerate(zip((1, 3, 5), inertias)):
                Aa[row, 6 + k] = 1.0 / inertia
            G = np.zeros((9, 3))
            G[6, 0] = G[7, 1] = G[8, 2] = 1.0
        else:  # no disturbance states: the same increments as accelerations on ω₁, ω₂, q̇
            Aa = A
            G = np.zeros((6, 3))
            for k, (row, inertia) in enumerate(zip((1, 3, 5), inertias)):
                G[row, k] = period / inertia
        n = Aa.shape[0]
        Phi, Gam = zoh_pair(Aa, period)
        C = np.zeros((3, n))
        C[0, 0] = C[1, 2] = C[2, 4] = 1.0
        M, E = steady_state_gain(Phi, G, C, Q, R)
        gains.append(M)
        gammas.append(Gam)
        poles.append(E)
    return PairKalmanDesign(qs, np.array(gains), np.array(gammas), np.array(poles), plant,
                            plant.config.max_torque, (theta_step, theta_step, joint_step))


class PairKalmanRun:
    """The pair filter running sample by sample."""

    def __init__(self, design: PairKalmanDesign, readings: tuple[float, float, float]):
        self._d = design
        self._half = 0.5 * np.array(design.steps)
        n = design.n
        y = np.asarray(readings, dtype=float) + self._half
        self.xi = np.zeros(n)
        self.xi[[0, 2, 4]] = y
        self.xh = self.xi.copy()
        pp = design.plant.config.params
        self._inv = np.array([1.0 / pp.tsa_1.inertia, 1.0 / pp.tsa_2.inertia, 1.0 / pp.joint_inertia])

    def correct(self, readings: tuple[float, float, float]) -> np.ndarray:
        """x̂_k from the readings (θ₁, θ₂, q) [rad]: (θ₁, ω₁, θ₂, ω₂, q, q̇[, d_τ1, d_τ2, d_q])."""
        M, _ = self._d.at(self.xi[4])
        r = np.asarray(readings, dtype=float) + self._half - self.xi[[0, 2, 4]]
        self.xh = self.xi + M @ r
        return self.xh

    def predict(self, torques: tuple[float, float]) -> None:
        """ξ_{k+1} from x̂_k under the torques applied over the coming period [N·m]."""
        xh, sat = self.xh, self._d.max_torque
        u = (max(-sat, min(sat, torques[0])), max(-sat, min(sat, torques[1])))
        a = np.array(self._d.plant.accelerations(PairPlantState(*xh[:6]), u))
        if xh.size == 9:
            a = a + xh[6:] * self._inv
        f = np.array([xh[1], a[0], xh[3], a[1], xh[5], a[2]])
        _, G = self._d.at(xh[4])
        self.xi = xh + G[:, :6] @ f

    @property
    def disturbance(self) -> tuple[float, float, float]:
        """(d_τ1 [N·m], d_τ2 [N·m], d_q [N·m]); zeros without disturbance states."""
        return tuple(self.xh[6:]) if self.xh.size == 9 else (0.0, 0.0, 0.0)
