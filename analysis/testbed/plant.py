r"""The simulated TSA testbed: motor, compliant tension-only string, payload (docs/testbed.md).

Richer than the planning model on purpose: it contains what the planner leaves out, each piece
switchable through :class:`PlantConfig` for ablation.

The load is the weight m g and, where ``TSAParams.load_stiffness`` k_L > 0 (the spring-return
joint of :mod:`tsa_topp.devices.spring_return`), a linear load spring: F_L(X) = m g + k_L (X − X_L),
the planning model's :func:`tsa_topp.model.load_force`.

States ``(θ, ω, X, V)``: motor angle [rad] and speed [rad/s], payload contraction [m] and its rate
[m/s]. The input is the motor torque u [N·m] (current-driven motor: the ESCON current loop is taken
as ideal, its bandwidth being far above the 1 kHz control rate).

String (tension-only series-elastic element)
--------------------------------------------
The motor angle fixes the contraction the *unloaded* string would have,

    X_u(θ) = X_k(θ) + C(θ) T_ref,        X_k(θ) = L − sqrt(L² − θ² r²)    (E2)

with C(θ) the compliance of E10 and T_ref the stated reference load (default m g). The stretch
e = X_u(θ) − X gives the elastic tension T_e = e / C(θ) and the stored energy
V_s = e² / (2 C(θ)); a structural damper in parallel adds c_s ė, c_s = 2 ζ_s sqrt(m / C(θ))
(ζ_s: damping ratio of the payload on the string). The string only pulls:

    T = max(0, T_e + c_s ė)  if e > 0,   else T = 0 (slack: motor and payload decoupled)

so re-engagement is continuous in the elastic part and needs no special event. With T_ref = m g the
rigid kinematics hold exactly at rest under the payload: X = X_k(θ) where T = m g. Under a load
spring the load at rest F_L(X) varies with X, so no T_ref makes every rest exact: T_ref is then the
load at rest at the middle of the operating range (17.9 N on the reference spring-return joint, whose
rests span 8–20.6 N on its reference move), the string stretched by C (F_L − T_ref) off the rigid
kinematics elsewhere (a compliant string cannot reach its larger contractions at all with T_ref = 0,
the weight of a joint without gravity).

Reaction torque from the plant's own potential (so that its energy balances)
----------------------------------------------------------------------------
Virtual work on V_s and on the damper gives the torque the string exerts on the motor,

    R = X_u′(θ) T − ½ C′(θ) T_e²,        X_u′ = J_k(θ) + C′(θ) T_ref,  J_k = θ r² / sqrt(L² − θ² r²)

Relation to E7: at T = T_ref (= m g, the resting load) R = (J_k + ½ C′ T) T, which is E7's string
term with J at the rigid geometry; elsewhere R − (J_k + ½ C′ T) T = −C′ T (T − T_ref) (and E7 takes J
at the payload's X, which differs from X_k(θ) by the stretch C (T − T_ref)). The planner keeps E7;
the difference is model error the controller absorbs: zero at rest, about +0.9 mN·m at T = 5 N and
−9.6 mN·m at T = 40 N at θ = 110 rad (25 mm), i.e. largest in the accelerating phase of a fast plan.
``reaction="E7"`` (ablation) puts E7's term (J_k + ½ C′ T) T on the motor at every tension instead,
so the plant's reaction is the planner's model and no longer conserves energy; docs/testbed.md shows
how much the mismatch matters.

Motor and payload
-----------------
    I ω̇ = u_sat − b_θ ω − R − F_θ,        m V̇ = T − m g − k_L (X − X_L) − b_X V − F_X

u_sat = clip(u, ±τ_sat) (driver saturation, default 50 mN·m). F_θ, F_X are Coulomb friction with
stiction, treated implicitly (a set-valued law, Moreau time stepping): in each velocity update a body
whose friction-free velocity change could be cancelled by its friction force stops *exactly*, so
friction holds still whenever the other forces are within its break-away level (τ_c, F_c, times
``stiction_ratio`` while stuck), and slides with −τ_c sgn ω, −F_c sgn V otherwise.

Integration: fixed-step velocity Verlet (kick–drift–kick) with the implicit friction in the kicks,
``substeps`` steps per control period. Second order without friction, energy-conserving to O(h²)
(tests measure it); the step is small against the fastest mode (ω h ≈ 0.04 at 1 mm, 4 substeps) and
the tests show halving it does not change a tracked response. Tension is clamped, never divided by,
so slack never produces NaN.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from tsa_topp import MIN_CONTRACTION, InvalidParameterError, TSAParams, TSAToppError, model
from tsa_topp.checks import require_instance, require_number

from . import physics

__all__ = ["PlantConfig", "PlantOptions", "PlantState", "StateVector", "Plant", "PlantStepStats", "SimulationError",
           "DEFAULT_DAMPING_RATIO", "DEFAULT_STICTION_RATIO", "DEFAULT_COULOMB_SCALE", "DEFAULT_STIFFNESS_SCALE",
           "REACTIONS", "CONTROL_PERIOD"]

#: How the string's reaction torque on the motor is computed (``PlantConfig.reaction``):
#: "potential" — from the plant's own stored energy (the default: its energy balances);
#: "E7" — E7's string term (J_k + ½ C′ T) T at every tension (ablation: the planner's model).
REACTIONS = ("potential", "E7")

#: The period the plant is commanded at [s]: the 1 kHz firmware loop (re-exported by :mod:`.controller`).
CONTROL_PERIOD = 1e-3

#: The default rig's unknowns (docs/testbed.md §6: chosen by the stated rule from the configurations
#: that meet the four rig facts; ``tsa-topp calibrate`` recomputes them): string damping ratio ζ_s,
#: break-away / sliding friction, true / identified Coulomb friction and string stiffness.
DEFAULT_DAMPING_RATIO = 0.5
DEFAULT_STICTION_RATIO = 1.0
DEFAULT_COULOMB_SCALE = 1.0
DEFAULT_STIFFNESS_SCALE = 1.0


class SimulationError(TSAToppError):
    """The simulated plant left its valid range (string fully twisted) or got a non-finite state."""


@dataclass(frozen=True, kw_only=True)
class PlantOptions:
    """What every simulated side is besides its parameters, each non-ideal piece switchable: the
    options of the single rig's :class:`PlantConfig` and of the pair's (on both of its sides).

    Parameters
    ----------
    stiffness_scale : float — multiplies the stiffness 1/C(θ) of E10 (1 = as identified)
    damping_ratio : float — structural string damping ζ_s (0 switches it off; default: the calibrated value)
    friction : bool — Coulomb friction with stiction on motor and payload (τ_c, F_c)
    stiction_ratio : float — break-away level / sliding level (≥ 1; 1 = no separate stiction peak)
    viscous : bool — viscous friction b_θ, b_X
    max_torque : float — driver saturation τ_sat [N·m] (math.inf switches it off)
    substeps : int — integrator steps per control period
    coulomb_scale : float — multiplies both Coulomb levels τ_c, F_c of ``params`` in the plant only
        (the planner and controller keep the identified values; default: the calibrated value, docs/testbed.md §6)
    reaction : str — one of :data:`REACTIONS`: the reaction torque from the plant's potential
        (default) or E7's at every tension (ablation)
    """

    stiffness_scale: float = DEFAULT_STIFFNESS_SCALE
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    friction: bool = True
    stiction_ratio: float = DEFAULT_STICTION_RATIO
    viscous: bool = True
    max_torque: float = 50e-3
    substeps: int = 4
    coulomb_scale: float = DEFAULT_COULOMB_SCALE
    reaction: str = "potential"

    def options(self) -> dict[str, object]:
        """The options by name (a side of the pair is a :class:`PlantConfig` with the pair's)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(PlantOptions)}


@dataclass(frozen=True)
class PlantConfig(PlantOptions):
    """The simulated testbed: the string and payload of ``params`` with the :class:`PlantOptions`
    (keywords).

    Parameters
    ----------
    params : TSAParams — identified parameters (docs/model.md §1.3)
    reference_load : float or None — T_ref [N], the load at which the string sits at the rigid
        kinematics; None means the payload weight m g (under a load spring: :attr:`t_ref`)
    """

    params: TSAParams = field(default_factory=TSAParams)
    reference_load: float | None = None

    def __post_init__(self) -> None:
        require_instance("PlantConfig.params", self.params, TSAParams)
        require_number("PlantConfig.stiffness_scale", self.stiffness_scale, 0.0, strict=True)
        require_number("PlantConfig.damping_ratio", self.damping_ratio, 0.0)
        require_number("PlantConfig.stiction_ratio", self.stiction_ratio, 1.0)
        require_number("PlantConfig.coulomb_scale", self.coulomb_scale, 0.0)
        if self.reaction not in REACTIONS:
            raise InvalidParameterError(f"PlantConfig.reaction = {self.reaction!r}; valid: {', '.join(REACTIONS)}")
        require_number("PlantConfig.max_torque", self.max_torque, 0.0, strict=True, unit="N·m",
                       allow_inf=True)  # inf: no saturation
        if self.reference_load is not None:  # None: m g
            require_number("PlantConfig.reference_load", self.reference_load, 0.0, unit="N")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise InvalidParameterError(f"PlantConfig.substeps = {self.substeps!r} must be an int >= 1")

    @property
    def t_ref(self) -> float:
        """Reference load T_ref [N]: ``reference_load``, else the weight m g, or under a load spring the
        load at rest F_L(X) at the middle of the operating range [MIN_CONTRACTION, 0.3 L] (module docstring)."""
        p = self.params
        if self.reference_load is not None:
            return self.reference_load
        if not p.has_load_spring:
            return p.mass * p.gravity
        return float(model.load_force(p, 0.5 * (MIN_CONTRACTION + p.max_contraction)))

    def ideal(self) -> "PlantConfig":
        """The same string without friction, damping or saturation (energy checks)."""
        return dataclasses.replace(self, damping_ratio=0.0, friction=False, stiction_ratio=1.0, viscous=False,
                                   max_torque=math.inf, coulomb_scale=DEFAULT_COULOMB_SCALE)


class StateVector:
    """A plant state (a dataclass) whose fields, in order, are the state vector of :mod:`.physics`:
    the single rig's and the pair's."""

    def copy(self):
        return dataclasses.replace(self)

    def vector(self) -> np.ndarray:
        """The fields in order (the single rig's (θ, ω, X, V)): the state vector of :mod:`.physics`."""
        return np.array([getattr(self, f.name) for f in dataclasses.fields(self)])


@dataclass
class PlantState(StateVector):
    """Motor angle θ [rad], speed ω [rad/s], payload contraction X [m], rate V [m/s]."""

    theta: float
    omega: float
    X: float
    V: float


@dataclass
class PlantStepStats:
    """What happened inside one control period (substep resolution).

    Attributes: tension_min, tension_max [N]; slack_time [s] (time with T = 0); applied torque [N·m];
    tension_start [N] (at the start of the period).
    """

    tension_min: float
    tension_max: float
    slack_time: float
    torque: float
    tension_start: float


class Plant:
    """Continuous-time TSA testbed integrated between control samples: one side of
    :mod:`.physics` pulling the payload.

    Parameters
    ----------
    config : PlantConfig
    """

    sides = 1

    def __init__(self, config: PlantConfig | None = None):
        self.config = c = config or PlantConfig()
        p = self._p = c.params
        #: the vectors the compiled arithmetic takes: the side (1, SC.SIZE) and the load (LC.SIZE,)
        self.side_constants = physics.side_constants(c, p.mass)[None, :]
        self.load_constants = physics.load_constants(c, p.mass, p.payload_viscous, p.payload_coulomb,
                                                     weight=p.mass * p.gravity, spring=p.load_stiffness,
                                                     spring_free=p.load_free_contraction)
        #: effective viscous and Coulomb levels of the motor (0 where switched off) [N·m·s/rad], [N·m]
        self.motor_viscous = float(self.side_constants[0, physics.SC.B_TH])
        self.motor_coulomb = float(self.side_constants[0, physics.SC.TAU_C])
        self._last: tuple | None = None  # (state, T, R) at the end of the last step

    # --- string -------------------------------------------------------------------------------
    def string(self, theta: float, X: float, omega: float = 0.0, V: float = 0.0) -> tuple[float, float, float]:
        """Tension T [N], elastic tension T_e [N] and reaction torque R on the motor [N·m].

        See the module docstring for the equations (:func:`.physics.string` computes them); T = T_e
        = R = 0 when slack.
        """
        T, te, R, ok = physics.string(self.side_constants, 0, float(theta), float(X), float(omega), float(V))
        if not ok:  # beyond 99.5 % of the string length twisted: out of any valid range
            raise SimulationError(f"motor angle θ = {theta:.4g} rad twists the string beyond its length")
        return T, te, R

    def potential(self, theta: float, X: float) -> float:
        """Stored string energy V_s = e² / (2 C) for e > 0, else 0 [J]."""
        p = self._p
        C = model.compliance(p, theta) / self.config.stiffness_scale
        e = model.x_of_theta(p, theta) + C * self.config.t_ref - X
        return float(e * e / (2.0 * C)) if e > 0 else 0.0

    def energy(self, s: PlantState, torque: float = 0.0) -> float:
        """Total energy ½Iω² + ½mV² + m g X + ½k_L (X − X_L)² + V_s − u θ for a constant input u [J]."""
        p = self._p
        return (0.5 * p.inertia * s.omega**2 + 0.5 * p.mass * s.V**2 + p.mass * p.gravity * s.X
                + 0.5 * p.load_stiffness * (s.X - p.load_free_contraction) ** 2
                + self.potential(s.theta, s.X) - torque * s.theta)

    def angle_at(self, X: float, T: float) -> float:
        """The motor angle whose string, at contraction X [m], holds the elastic tension T [N] > 0:
        X_k(θ) + C(θ) (T_ref − T) = X (bracketed); θ_k(X) exactly where T = T_ref."""
        c, p = self.config, self._p
        t0 = float(model.theta_of_x(p, X))
        if T == c.t_ref:
            return t0
        require_number("tension", T, 0.0, strict=True, unit="N")

        def gap(theta: float) -> float:
            return float(model.x_of_theta(p, theta)) + float(model.compliance(p, theta)) / c.stiffness_scale * (
                c.t_ref - T) - X

        # the stretch C (T − T_ref) moves θ off θ_k(X) towards more twist (T > T_ref) or less: widen from θ_k
        top = 0.99 * p.length / p.radius
        for k in range(1, 41):
            other = min(t0 * (1.0 + 0.025 * k), top) if T > c.t_ref else t0 * (1.0 - 0.024 * k)
            if gap(other) * gap(t0) <= 0:
                return float(brentq(gap, *sorted((t0, other)), xtol=1e-14, rtol=1e-15))
        raise SimulationError(f"no motor angle stretches the string to {T:.4g} N at X = {X * 1e3:.4g} mm")

    def rest_state(self, X: float) -> PlantState:
        """Rest at contraction X with the string holding the load at rest F_L(X) (θ = θ_k(X) for a payload)."""
        return PlantState(self.angle_at(X, float(model.load_force(self._p, X))), 0.0, float(X), 0.0)

    def holding_torque(self, X: float) -> float:
        """Motor torque holding the load at rest at X without friction [N·m] (= R at T = F_L(X))."""
        s = self.rest_state(X)
        return self.string(s.theta, s.X)[2]

    def accelerations(self, s: PlantState, u: float) -> tuple[float, float, float]:
        """Friction-free accelerations (ω̇ [rad/s²], V̇ [m/s²]) and tension T [N] at input u [N·m]."""
        x, d = s.vector(), np.zeros(4)
        if not physics.derivative(self.side_constants, self.load_constants, 1, x, np.array([float(u)]), d):
            raise SimulationError(f"motor angle θ = {s.theta:.4g} rad twists the string beyond its length")
        return float(d[1]), float(d[3]), self.string(s.theta, s.X, s.omega, s.V)[0]

    # --- integration --------------------------------------------------------------------------
    def step(self, s: PlantState, u: float, period: float) -> PlantStepStats:
        """Advance ``s`` in place by ``period`` [s] under the held torque u [N·m] (:func:`.physics.step`)."""
        key = (s.theta, s.omega, s.X, s.V)
        if self._last is not None and self._last[0] == key:  # the state this method left: reuse its forces
            T, R = self._last[1], self._last[2]
        else:
            T, _, R = self.string(s.theta, s.X, s.omega, s.V)
        x, Ta, Ra, stats = np.array(key), np.array([T]), np.array([R]), np.zeros((1, 4))
        status = physics.step(self.side_constants, self.load_constants, 1, self.config.substeps, x, Ta, Ra,
                              np.array([float(u)]), float(period), stats)
        th, om, X, V = (float(v) for v in x)
        if status == 1:
            raise SimulationError(f"motor angle θ = {th:.4g} rad twists the string beyond its length")
        if status == 2:
            raise SimulationError(f"non-finite plant state θ={th}, ω={om}, X={X}, V={V}")
        s.theta, s.omega, s.X, s.V = th, om, X, V
        self._last = ((th, om, X, V), float(Ta[0]), float(Ra[0]))
        tmin, tmax, slack, u_sat = (float(v) for v in stats[0])
        return PlantStepStats(tmin, tmax, slack, u_sat, T)
