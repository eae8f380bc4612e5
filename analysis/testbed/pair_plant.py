r"""The simulated antagonistic pair (docs/testbed.md §8): two motors, two compliant strings, the joint.

Each side is the single rig of :mod:`.plant` — the same motor (inertia, viscous and sticking
Coulomb friction, driver saturation) and the same tension-only series-elastic string (E10 stiffness,
structural damping ζ_s, slack when it would have to push, the reaction torque from its own
potential) — evaluated by :meth:`.plant.Plant.string` itself, never a second copy of the string law.
What the pair adds is the geometry E20 and the joint (E22 with the joint's friction that sticks):

    X_i = X⁰ + e_i ρ q,  V_i = e_i ρ q̇           (e₁ = +1, e₂ = −1; E20)
    I ω̇_i = u_i,sat − b_θ ω_i − R_i − F_θ,i        (each motor, R_i the string's reaction)
    I_q q̈ = ρ (T₁ − T₂) − b_q q̇ − G₀ sin q − F_q    (the joint; F_q Coulomb τ_cq with stiction)

States ``(θ₁, ω₁, θ₂, ω₂, q, q̇)`` [rad, rad/s]. Inputs: the two motor torques [N·m].

Side ``i`` as a single plant (:meth:`PairPlantConfig.side`): the string's own parameters with the
joint reflected onto it — payload mass I_q/ρ², viscous b_q/ρ², Coulomb τ_cq/ρ — which is what its
structural damper c_s = 2 ζ_s sqrt(m / C) sees, and the single rig's reference load T_ref = m g with
that mass (I_q g/ρ² = 20.1 N on the reference pair, the single rig's m g: the strings are the single
rig's, whose rigid kinematics hold at that load). The unknowns ζ_s, the stiffness scale, the Coulomb
scale (on τ_c, and on τ_cq at the joint) and the stiction ratio are the single rig's as settled in
docs/testbed.md §6 — nothing is re-tuned for the pair.

Integration: the velocity Verlet of :mod:`.plant` with the implicit (Moreau) friction in the kicks
(:func:`.physics.kick`) for both motors and the joint, ``substeps`` per control period.
The energy ½ΣIω_i² + ½I_q q̇² − G₀ cos q + ΣV_s,i − Σu_i θ_i is conserved to O(h²) without
friction, damping or saturation (tested).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

from scipy.optimize import brentq

from tsa_topp import TSAParams, model
from tsa_topp.checks import require_instance, require_number
from tsa_topp.pair import PairParams
from tsa_topp.pair.model import SIDES

from . import physics
from .plant import (DEFAULT_COULOMB_SCALE, DEFAULT_DAMPING_RATIO, DEFAULT_STICTION_RATIO, DEFAULT_STIFFNESS_SCALE,
                    Plant, PlantConfig, SimulationError)

__all__ = ["PairPlantConfig", "PairPlantState", "PairPlant", "PairStepStats", "side_params"]


def side_params(pp: PairParams, i: int) -> TSAParams:
    """String ``i`` (1 or 2) as a single TSA: its string and motor, the joint reflected onto it
    (mass I_q/ρ² [kg], viscous b_q/ρ² [N·s/m], Coulomb τ_cq/ρ [N])."""
    rho = pp.pulley_radius
    return dataclasses.replace(pp.strings[i - 1], mass=pp.joint_inertia / rho**2,
                               payload_viscous=pp.joint_viscous / rho**2, payload_coulomb=pp.joint_coulomb / rho)


@dataclass(frozen=True)
class PairPlantConfig:
    """The simulated pair, each non-ideal piece switchable (the single rig's :class:`.plant.PlantConfig`
    per side).

    Parameters
    ----------
    params : PairParams — identified parameters (docs/model.md §6.1)
    stiffness_scale, damping_ratio, stiction_ratio, coulomb_scale : float — the rig's unknowns
        (defaults: the single rig's calibrated values); the Coulomb scale and stiction ratio apply to
        both motors and the joint
    friction : bool — Coulomb friction with stiction on both motors and the joint
    viscous : bool — viscous friction b_θ (motors), b_q (joint)
    max_torque : float — driver saturation of each motor [N·m] (math.inf: off)
    substeps : int — integrator steps per control period
    reaction : str — the strings' reaction torque (:data:`.plant.REACTIONS`)
    """

    params: PairParams = field(default_factory=PairParams)
    stiffness_scale: float = DEFAULT_STIFFNESS_SCALE
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    friction: bool = True
    stiction_ratio: float = DEFAULT_STICTION_RATIO
    viscous: bool = True
    max_torque: float = 50e-3
    substeps: int = 4
    coulomb_scale: float = DEFAULT_COULOMB_SCALE
    reaction: str = "potential"

    def __post_init__(self) -> None:
        require_instance("PairPlantConfig.params", self.params, PairParams)
        self.side(1)  # the single plant's checks on every shared number

    def side(self, i: int) -> PlantConfig:
        """Side ``i`` as the single rig's plant configuration (see the module docstring)."""
        # every field the two configurations share, by name: a new plant option reaches both sides
        shared = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "params"}
        return PlantConfig(params=side_params(self.params, i), **shared)

    def ideal(self) -> "PairPlantConfig":
        """The same pair without friction, damping or saturation (energy checks)."""
        return dataclasses.replace(self, damping_ratio=0.0, friction=False, stiction_ratio=1.0, viscous=False,
                                   max_torque=math.inf)


@dataclass
class PairPlantState:
    """Motor angles θ₁, θ₂ [rad], speeds ω₁, ω₂ [rad/s], joint angle q [rad] and speed q̇ [rad/s]."""

    theta_1: float
    omega_1: float
    theta_2: float
    omega_2: float
    q: float
    qd: float

    def copy(self) -> "PairPlantState":
        return dataclasses.replace(self)


@dataclass
class PairStepStats:
    """One control period at substep resolution: per side tension extremes [N], slack time [s], the
    applied torques [N·m] and the tensions at the start of the period [N]."""

    tension_min: tuple[float, float]
    tension_max: tuple[float, float]
    slack_time: tuple[float, float]
    torque: tuple[float, float]
    tension_start: tuple[float, float]


class PairPlant:
    """Continuous-time pair integrated between control samples.

    Parameters
    ----------
    config : PairPlantConfig
    """

    def __init__(self, config: PairPlantConfig | None = None):
        self.config = c = config or PairPlantConfig()
        pp = c.params
        self._sides = (Plant(c.side(1)), Plant(c.side(2)))
        self._pp = pp
        self._rho, self._x0 = pp.pulley_radius, pp.rest_contraction
        self._iq = pp.joint_inertia
        self._bq = pp.joint_viscous if c.viscous else 0.0
        self._fq = c.coulomb_scale * pp.joint_coulomb if c.friction else 0.0
        self._g0 = pp.gravity_torque

    @property
    def sides(self) -> tuple[Plant, Plant]:
        """The two single-rig plants whose strings and motors this pair is made of."""
        return self._sides

    def contraction(self, i: int, q: float) -> float:
        """X_i of E20 [m]."""
        return self._x0 + SIDES[i - 1] * self._rho * q

    def strings(self, s: PairPlantState) -> tuple[float, float, float, float]:
        """(T₁ [N], R₁ [N·m], T₂ [N], R₂ [N·m]): each string's tension and reaction on its motor."""
        rho, x0 = self._rho, self._x0
        T1, _, R1 = self._sides[0].string(s.theta_1, x0 + rho * s.q, s.omega_1, rho * s.qd)
        T2, _, R2 = self._sides[1].string(s.theta_2, x0 - rho * s.q, s.omega_2, -rho * s.qd)
        return T1, R1, T2, R2

    def energy(self, s: PairPlantState, torques: tuple[float, float] = (0.0, 0.0)) -> float:
        """½ΣIω_i² + ½I_q q̇² − G₀ cos q + ΣV_s,i − Σu_i θ_i for constant inputs u_i [J]."""
        e = 0.5 * self._iq * s.qd**2 - self._g0 * math.cos(s.q)
        for i, (pl, th, om) in enumerate(zip(self._sides, (s.theta_1, s.theta_2), (s.omega_1, s.omega_2)), 1):
            e += (0.5 * pl.config.params.inertia * om**2 + pl.potential(th, self.contraction(i, s.q))
                  - torques[i - 1] * th)
        return e

    def rest_state(self, q: float, tensions: tuple[float, float]) -> PairPlantState:
        """Rest at q [rad] with the strings stretched to the tensions (T₁, T₂) [N] (each > 0).

        Each θ_i solves X_k(θ) + C(θ) (T_ref − T_i) = X_i (the elastic stretch e = C T_i), by bracketing."""
        th = []
        for i, (pl, T) in enumerate(zip(self._sides, tensions), 1):
            require_number(f"tension_{i}", T, 0.0, strict=True, unit="N")
            p, k, tref = pl.config.params, pl.config.stiffness_scale, pl.config.t_ref
            X = self.contraction(i, q)

            def gap(theta: float) -> float:
                return (float(model.x_of_theta(p, theta)) + float(model.compliance(p, theta)) / k * (tref - T) - X)

            t0 = float(model.theta_of_x(p, X))
            lo, hi = 0.5 * t0, 1.5 * t0
            th_max = 0.99 * p.length / p.radius
            hi = min(hi, th_max)
            if gap(lo) * gap(hi) > 0:
                raise SimulationError(f"no motor angle stretches string {i} to {T:.4g} N at q = {q:.4g} rad")
            th.append(brentq(gap, lo, hi, xtol=1e-14, rtol=1e-15))
        return PairPlantState(th[0], 0.0, th[1], 0.0, float(q), 0.0)

    def accelerations(self, s: PairPlantState, u: tuple[float, float]) -> tuple[float, float, float]:
        """Friction-free accelerations (ω̇₁, ω̇₂ [rad/s²], q̈ [rad/s²]) at inputs u [N·m] (no saturation;
        the viscous terms as configured): the model the pair's Kalman filter predicts with."""
        T1, R1, T2, R2 = self.strings(s)
        a, b = self._sides
        return ((u[0] - a.motor_viscous * s.omega_1 - R1) / a.config.params.inertia,
                (u[1] - b.motor_viscous * s.omega_2 - R2) / b.config.params.inertia,
                (self._rho * (T1 - T2) - self._bq * s.qd - self._g0 * math.sin(s.q)) / self._iq)

    def step(self, s: PairPlantState, u: tuple[float, float], period: float) -> PairStepStats:
        """Advance ``s`` in place by ``period`` [s] under the held torques u = (u₁, u₂) [N·m]."""
        c = self.config
        sat = c.max_torque
        u1, u2 = (max(-sat, min(sat, float(v))) for v in u)
        n = c.substeps
        h = period / n
        hh = 0.5 * h
        kick = physics.kick
        p1, p2 = self._sides[0].config.params, self._sides[1].config.params
        st = c.stiction_ratio
        I1, I2, b1, b2 = p1.inertia, p2.inertia, self._sides[0].motor_viscous, self._sides[1].motor_viscous
        f1, f2 = self._sides[0].motor_coulomb / I1, self._sides[1].motor_coulomb / I2
        iq, bq, fq, g0, rho = self._iq, self._bq, self._fq / self._iq, self._g0, self._rho
        th1, om1, th2, om2, q, qd = s.theta_1, s.omega_1, s.theta_2, s.omega_2, s.q, s.qd
        T1, R1, T2, R2 = self.strings(s)
        t_start = (T1, T2)
        lo1, hi1, lo2, hi2 = T1, T1, T2, T2
        slack1 = slack2 = 0.0
        for _ in range(n):
            om1 = kick(om1, (u1 - b1 * om1 - R1) / I1, hh, f1, f1 * st)
            om2 = kick(om2, (u2 - b2 * om2 - R2) / I2, hh, f2, f2 * st)
            qd = kick(qd, (rho * (T1 - T2) - bq * qd - g0 * math.sin(q)) / iq, hh, fq, fq * st)
            th1 += h * om1
            th2 += h * om2
            q += h * qd
            T1, R1, T2, R2 = self.strings(PairPlantState(th1, om1, th2, om2, q, qd))
            om1 = kick(om1, (u1 - b1 * om1 - R1) / I1, hh, f1, f1 * st)
            om2 = kick(om2, (u2 - b2 * om2 - R2) / I2, hh, f2, f2 * st)
            qd = kick(qd, (rho * (T1 - T2) - bq * qd - g0 * math.sin(q)) / iq, hh, fq, fq * st)
            lo1, hi1, lo2, hi2 = min(lo1, T1), max(hi1, T1), min(lo2, T2), max(hi2, T2)
            if T1 == 0.0:
                slack1 += h
            if T2 == 0.0:
                slack2 += h
        if not all(math.isfinite(v) for v in (th1, om1, th2, om2, q, qd)):
            raise SimulationError(f"non-finite pair state θ₁={th1}, ω₁={om1}, θ₂={th2}, ω₂={om2}, q={q}, q̇={qd}")
        s.theta_1, s.omega_1, s.theta_2, s.omega_2, s.q, s.qd = th1, om1, th2, om2, q, qd
        return PairStepStats((lo1, lo2), (hi1, hi2), (slack1, slack2), (u1, u2), t_start)
