r"""The simulated antagonistic pair (docs/testbed.md §8): two motor-and-string sides on one joint.

Each side is the single rig's side of :mod:`.physics` (motor, sticking friction, saturation, the
tension-only series-elastic string with its reaction from its own potential), the same compiled
arithmetic; the pair adds its load, the joint (E20, E22 with the joint's friction that sticks):

    X_i = X⁰ + e_i ρ q,  V_i = e_i ρ q̇           (e₁ = +1, e₂ = −1; E20)
    I_q q̈ = ρ (T₁ − T₂) − G₀ sin q − b_q q̇ − F_q    (F_q Coulomb τ_cq with stiction)

States ``(θ₁, ω₁, θ₂, ω₂, q, q̇)``, inputs the two motor torques. Side ``i`` is the single rig's plant
with the joint reflected onto its string (:meth:`PairPlantConfig.side`: mass I_q/ρ², viscous b_q/ρ²,
Coulomb τ_cq/ρ — what its damper c_s = 2 ζ_s sqrt(m / C) sees — and T_ref = m g = I_q g/ρ² = 20.1 N on
the reference pair, the single rig's: its strings are the single rig's). The unknowns are the single
rig's of docs/testbed.md §6: nothing is re-tuned for the pair.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from tsa_topp import TSAParams
from tsa_topp.checks import require_instance
from tsa_topp.pair import PairParams
from tsa_topp.pair.model import string_motion

from . import physics
from .plant import Plant, PlantConfig, PlantOptions, SimulationError, StateVector

__all__ = ["PairPlantConfig", "PairPlantState", "PairPlant", "side_params"]


def side_params(pp: PairParams, i: int) -> TSAParams:
    """String ``i`` (1 or 2) as a single TSA: its string and motor, the joint reflected onto it
    (mass I_q/ρ² [kg], viscous b_q/ρ² [N·s/m], Coulomb τ_cq/ρ [N])."""
    rho = pp.pulley_radius
    return dataclasses.replace(pp.strings[i - 1], mass=pp.joint_inertia / rho**2,
                               payload_viscous=pp.joint_viscous / rho**2, payload_coulomb=pp.joint_coulomb / rho)


@dataclass(frozen=True)
class PairPlantConfig(PlantOptions):
    """The simulated pair: the single rig's :class:`.plant.PlantOptions` (keywords, the single rig's
    defaults) on every side, the Coulomb scale and stiction ratio on both motors and the joint.

    Parameters
    ----------
    params : PairParams — identified parameters (docs/model.md §6.1)
    """

    params: PairParams = field(default_factory=PairParams)

    def __post_init__(self) -> None:
        require_instance("PairPlantConfig.params", self.params, PairParams)
        self.side(1)  # the single plant's checks on every shared number

    def side(self, i: int) -> PlantConfig:
        """Side ``i`` as the single rig's plant configuration (see the module docstring)."""
        return PlantConfig(params=side_params(self.params, i), **self.options())

    def ideal(self) -> "PairPlantConfig":
        """The same pair without friction, damping or saturation (energy checks)."""
        return dataclasses.replace(self, damping_ratio=0.0, friction=False, stiction_ratio=1.0, viscous=False,
                                   max_torque=math.inf)


@dataclass
class PairPlantState(StateVector):
    """Motor angles θ₁, θ₂ [rad], speeds ω₁, ω₂ [rad/s], joint angle q [rad] and speed q̇ [rad/s]: in
    this order the state vector of :mod:`.physics`."""

    theta_1: float
    omega_1: float
    theta_2: float
    omega_2: float
    q: float
    qd: float


class PairPlant:
    """Continuous-time pair integrated between control samples (:func:`.physics.step` on two sides).

    Parameters
    ----------
    config : PairPlantConfig
    """

    sides = 2

    def __init__(self, config: PairPlantConfig | None = None):
        self.config = c = config or PairPlantConfig()
        pp = self.params = c.params
        #: the two single-rig plants whose strings and motors this pair is made of
        self.side_plants = (Plant(c.side(1)), Plant(c.side(2)))
        self.side_constants = np.vstack([s.side_constants for s in self.side_plants])
        self.load_constants = physics.load_constants(c, pp.joint_inertia, pp.joint_viscous, pp.joint_coulomb,
                                                     gravity_torque=pp.gravity_torque, rho=pp.pulley_radius,
                                                     x0=pp.rest_contraction)

    def contraction(self, i: int, q: float) -> float:
        """X_i of E20 [m]."""
        return string_motion(self.params, i, q, 0.0, 0.0)[0]

    def strings(self, s: PairPlantState) -> tuple[float, float, float, float]:
        """(T₁ [N], R₁ [N·m], T₂ [N], R₂ [N·m]): each string's tension and reaction on its motor."""
        T, R = np.zeros(2), np.zeros(2)
        if not physics.strings(self.side_constants, self.load_constants, 2, s.vector(), T, R):
            raise SimulationError(f"a motor angle of {s} twists its string beyond its length")
        return float(T[0]), float(R[0]), float(T[1]), float(R[1])

    def energy(self, s: PairPlantState, torques: tuple[float, float] = (0.0, 0.0)) -> float:
        """½ΣIω_i² + ½I_q q̇² − G₀ cos q + ΣV_s,i − Σu_i θ_i for constant inputs u_i [J]."""
        e = 0.5 * self.params.joint_inertia * s.qd**2 - self.params.gravity_torque * math.cos(s.q)
        for i, (pl, th, om) in enumerate(zip(self.side_plants, (s.theta_1, s.theta_2), (s.omega_1, s.omega_2)), 1):
            e += (0.5 * pl.config.params.inertia * om**2 + pl.potential(th, self.contraction(i, s.q))
                  - torques[i - 1] * th)
        return e

    def rest_state(self, q: float, tensions: tuple[float, float]) -> PairPlantState:
        """Rest at q [rad] with the strings stretched to the tensions (T₁, T₂) [N] (each > 0)."""
        th = [pl.angle_at(self.contraction(i, q), T) for i, (pl, T) in enumerate(zip(self.side_plants, tensions), 1)]
        return PairPlantState(th[0], 0.0, th[1], 0.0, float(q), 0.0)

    def accelerations(self, s: PairPlantState, u: tuple[float, float]) -> tuple[float, float, float]:
        """Friction-free accelerations (ω̇₁, ω̇₂, q̈ [rad/s²]) at inputs u [N·m] (no saturation; the
        viscous terms as configured): the model the pair's Kalman filter predicts with."""
        d = np.zeros(6)
        if not physics.derivative(self.side_constants, self.load_constants, 2, s.vector(), np.asarray(u, float), d):
            raise SimulationError(f"a motor angle of {s} twists its string beyond its length")
        return float(d[1]), float(d[3]), float(d[5])

    def step(self, s: PairPlantState, u: tuple[float, float], period: float) -> np.ndarray:
        """Advance ``s`` in place by ``period`` [s] under the held torques u = (u₁, u₂) [N·m]; returns
        per side (rows) T_min, T_max [N], slack time [s] and the applied torque [N·m] over the period."""
        T1, R1, T2, R2 = self.strings(s)
        x, T, R, st = s.vector(), np.array([T1, T2]), np.array([R1, R2]), np.zeros((2, 4))
        status = physics.step(self.side_constants, self.load_constants, 2, self.config.substeps, x, T, R,
                              np.asarray(u, dtype=float), float(period), st)
        if status != 0:
            raise SimulationError(f"the simulated pair stopped: status {status} at {x}")
        s.theta_1, s.omega_1, s.theta_2, s.omega_2, s.q, s.qd = (float(v) for v in x)
        return st
