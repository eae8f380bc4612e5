r"""The 1 kHz tracking controller of docs/model.md §5.1 (E17), its sensors and a python-control gain schedule.

Control law, on quantized measurements, once per sample k:

    u_k = τ*_k + g(X̂_k) · (r_k − m_k),   r = [θ*, θ̇*, X*, Ẋ*, τ*_{k−1}],  m = [θ̂, ω̂, X̂, V̂, u_{k−1}]

with the feedforward τ* and the desired state from the plan (:meth:`Trajectory.evaluate`, E2–E8),
and g the SI gain vector in plant order (θ, ω, X, V, previous command). u_k takes effect one sample
later (one sample of computation delay) and is held for one period (zero-order hold).

Gain units of E17 and the state estimate (settled in docs/testbed.md §6)
--------------------------------------------------------------------------
:class:`ReferenceGains` reads P_X = 30, D_X = 5, P_θ = 0.3, D_θ = 0.15 by default as
``units="mm-mNm"``, the consistent reading: X in mm, θ in rad, velocities per second, torque in mN·m
and J in mm/rad. In SI:

    τ [N·m] = 1e3 P_X J X̃ + 1e3 D_X J Ẋ̃ + 1e-3 P_θ θ̃ + 1e-3 D_θ θ̇̃        (J in m/rad, X̃ in m)

and the controller acts on the firmware's state estimate (θ̂, ω̂, X̂, V̂) — by default the
disturbance-augmented steady-state Kalman filter of :mod:`.kalman`, which fuses both encoders
through a model of the string. Both were chosen by a stated rule from the configurations of the
rig's unknowns (gain reading × estimator × string damping × stiffness × friction) that meet the four
facts the source gives about its rig: stable over the stroke, no chatter, close tracking of a slow
plan, every move settled (docs/testbed.md §6; ``tsa-topp calibrate``). With the raw difference of the
18 µm encoder this reading chatters (one count at 1 kHz is ~48 mN·m through J·D_X at 30 mm); the
model-free filters that quiet it lag enough to destabilize the string mode; the Kalman filter does
neither. The reading that used to be the default, ``"mNm-Jm"`` (J in m/rad: the payload terms 1000×
weaker), is quiet but tracks a slow plan only to ~0.6 mm and leaves the payload held by stiction far
outside the settling band (it fails F3 and F4). Every reading stays selectable (``units=...``) for
ablation.

Sensors (:class:`Sensors`)
--------------------------
Motor encoder 1024 CPT in quadrature (4096 counts/rev), linear encoder 18 µm, both floor-quantized;
the estimate by ``estimator`` (a :class:`~.kalman.KalmanEstimator` or a velocity filter on both
encoders, :class:`~.estimators.VelocityEstimator`, whose positions are the readings themselves).
Gaussian position noise before quantization: off by default, seedable.
"""
from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams, model
from tsa_topp.checks import require_number

from .estimators import VelocityEstimator
from .kalman import KalmanEstimator
from .plant import CONTROL_PERIOD

__all__ = [
    "CONTROL_PERIOD", "ReferenceGains", "ScheduledGains", "Sensors", "UNIT_READINGS",
    "DEFAULT_UNITS", "DEFAULT_ESTIMATOR", "Estimator",
]


#: Readings of the E17 gain units: factors (on J·P_X, J·D_X, P_θ, D_θ) that turn the published
#: numbers into SI gains. X is in mm and θ in rad in all but "SI"; the readings differ in the
#: torque unit (mN·m or N·m), the unit of J (mm/rad, or m/rad: J = r · f(X/L) carries the unit of
#: r, so firmware holding r in metres gets m/rad whatever unit X has) and the time base of the
#: velocities (per second, or per 1 ms control tick: Ẋ in mm/ms, θ̇ in rad/ms).
#: factor(J·P_X) = τ-unit · J-unit · 1e3 (X mm), factor(J·D_X) = that · time base,
#: factor(P_θ) = τ-unit, factor(D_θ) = τ-unit · time base.
UNIT_READINGS = {
    "mNm-Jm": (1.0, 1.0, 1e-3, 1e-3),           # J in m/rad (the default before issue 13)
    "mm-mNm": (1e3, 1e3, 1e-3, 1e-3),           # J in mm/rad: the consistent reading, the default
    "tick": (1e3, 1.0, 1e-3, 1e-6),             # mm-mNm with velocities per control tick
    "mNm-Jm-tick": (1.0, 1e-3, 1e-3, 1e-6),
    "mm-Nm": (1e6, 1e6, 1.0, 1.0),              # τ in N·m, J in mm/rad
    "Nm-Jmm-tick": (1e6, 1e3, 1.0, 1e-3),
    "Nm-Jm": (1e3, 1e3, 1.0, 1.0),
    "Nm-Jm-tick": (1e3, 1.0, 1.0, 1e-3),
    "SI": (1.0, 1.0, 1.0, 1.0),                 # everything SI (X in m)
}

#: The reading :class:`ReferenceGains` uses unless told otherwise.
DEFAULT_UNITS = "mm-mNm"


@dataclass(frozen=True)
class ReferenceGains:
    """E17 with the reference gains, state-dependent through J(X̂).

    Parameters
    ----------
    P_X, D_X, P_theta, D_theta : float — the published gains, read in ``units``
    units : str — a key of :data:`UNIT_READINGS` (default :data:`DEFAULT_UNITS`)
    scale : float — common factor on all four gains (1 = reference; used by the stability tests)
    params : TSAParams — for J(X)
    """

    P_X: float = 30.0
    D_X: float = 5.0
    P_theta: float = 0.3
    D_theta: float = 0.15
    units: str = DEFAULT_UNITS
    scale: float = 1.0
    params: TSAParams = field(default_factory=TSAParams)

    def __post_init__(self) -> None:
        if self.units not in UNIT_READINGS:
            raise InvalidParameterError(f"gain units {self.units!r}; valid: {', '.join(UNIT_READINGS)}")

    @property
    def label(self) -> str:
        return f"reference E17 ({self.units}, x{self.scale:g})"

    def __call__(self, X: float) -> tuple[float, float, float, float, float]:
        """SI gains (θ [N·m/rad], ω [N·m·s/rad], X [N·m/m], V [N·m·s/m], previous command [-]) at X [m]."""
        fpx, fdx, fpt, fdt = UNIT_READINGS[self.units]
        J = float(model.jacobian(self.params, max(X, 1e-6)))
        s = self.scale
        return (s * fpt * self.P_theta, s * fdt * self.D_theta, s * fpx * J * self.P_X,
                s * fdx * J * self.D_X, 0.0)


@dataclass(frozen=True)
class ScheduledGains:
    """Gains tabulated over contraction and interpolated linearly in the measured X̂.

    Parameters
    ----------
    X_grid : ndarray, shape (n,) — contractions [m], increasing
    K : ndarray, shape (n, 5) — SI gains in plant order (θ, ω, X, V, previous command)
    label : str — how they were designed
    """

    X_grid: np.ndarray
    K: np.ndarray
    label: str = "schedule"

    def __post_init__(self) -> None:
        xs, K = np.asarray(self.X_grid, dtype=float), np.asarray(self.K, dtype=float)
        if xs.ndim != 1 or xs.size < 2 or np.any(np.diff(xs) <= 0) or K.shape != (xs.size, 5):
            raise InvalidParameterError(
                f"ScheduledGains needs increasing X_grid (n >= 2,) and K (n, 5); got {xs.shape}, {K.shape}")
        # plain lists: this is evaluated once per 1 kHz sample in pure Python
        object.__setattr__(self, "_xs", xs.tolist())
        object.__setattr__(self, "_rows", K.tolist())

    def __call__(self, X: float) -> tuple[float, ...]:
        xs, rows = self._xs, self._rows
        i = min(max(bisect.bisect_right(xs, X) - 1, 0), len(xs) - 2)
        w = min(max((X - xs[i]) / (xs[i + 1] - xs[i]), 0.0), 1.0)
        a, b = rows[i], rows[i + 1]
        return tuple((1.0 - w) * a[j] + w * b[j] for j in range(5))


#: What a state estimator offers the loop (both kinds: :class:`~.estimators.VelocityEstimator`,
#: :class:`~.kalman.KalmanEstimator`): ``start(period, θ_m, X_m, params, steps)`` returns a running
#: estimate with ``correct(θ_m, X_m) -> (θ̂, ω̂, X̂, V̂)`` and ``predict(torque)``;
#: ``loop_matrices(X0, period, params)`` is the same estimate as a linear system.
Estimator = VelocityEstimator | KalmanEstimator

#: The estimator the firmware runs unless told otherwise (docs/testbed.md §6).
DEFAULT_ESTIMATOR: Estimator = KalmanEstimator()


@dataclass(frozen=True)
class Sensors:
    """Quantized position sensors and the firmware's state estimate.

    Parameters
    ----------
    counts_per_rev : int — motor encoder counts per revolution (4096 = 1024 CPT ×4); 0 = ideal
    linear_resolution : float — payload encoder resolution [m] (18 µm); 0 = ideal
    estimator : VelocityEstimator or KalmanEstimator — what the firmware computes (θ̂, ω̂, X̂, V̂)
        from the two readings (default :data:`DEFAULT_ESTIMATOR`)
    noise_theta, noise_X : float — std of Gaussian position noise [rad], [m] (0 = off)
    seed : int or None — noise generator seed
    """

    counts_per_rev: int = 4096
    linear_resolution: float = 18e-6
    estimator: Estimator = DEFAULT_ESTIMATOR
    noise_theta: float = 0.0
    noise_X: float = 0.0
    seed: int | None = 0

    def __post_init__(self) -> None:
        for name in ("counts_per_rev", "linear_resolution", "noise_theta", "noise_X"):
            require_number(f"Sensors.{name}", getattr(self, name), 0.0)
        if not isinstance(self.estimator, (VelocityEstimator, KalmanEstimator)):
            raise InvalidParameterError(
                f"Sensors.estimator must be a VelocityEstimator or a KalmanEstimator, got {type(self.estimator).__name__}")

    @property
    def theta_step(self) -> float:
        """Motor angle per count [rad] (0 = ideal)."""
        return 2.0 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0

    @property
    def steps(self) -> tuple[float, float]:
        """Count sizes (motor [rad], payload [m]) the readings are quantized to (0 = ideal)."""
        return self.theta_step, self.linear_resolution

    def noisy(self, counts: float) -> "Sensors":
        """These sensors with position noise of ``counts`` counts of each encoder (a realization's,
        :class:`~.draws.Draws`)."""
        return dataclasses.replace(self, noise_theta=counts * self.theta_step, noise_X=counts * self.linear_resolution)

    def ideal(self) -> "Sensors":
        """Same estimator, no quantization, no noise."""
        return Sensors(0, 0.0, self.estimator, 0.0, 0.0, self.seed)
