r"""The 1 kHz tracking controller of docs/model.md §5.1 (E17), its sensors and a python-control gain schedule.

Control law, on quantized measurements, once per sample k:

    u_k = τ*_k + g(X̂_k) · (r_k − m_k),   r = [θ*, θ̇*, X*, Ẋ*, τ*_{k−1}],  m = [θ̂, ω̂, X̂, V̂, u_{k−1}]

with the feedforward τ* and the desired state from the plan (:meth:`Trajectory.evaluate`, E2–E8),
and g the SI gain vector in plant order (θ, ω, X, V, previous command). u_k takes effect one sample
later (one sample of computation delay) and is held for one period (zero-order hold).

Gain units of E17 (decided here; evidence in docs/testbed.md)
-----------------------------------------------------------------------
:class:`ReferenceGains` reads P_X = 30, D_X = 5, P_θ = 0.3, D_θ = 0.15 by default as
``units="mNm-Jm"``: X in mm, θ in rad, velocities per second, torque in mN·m, and J in m/rad
(J = r · f(X/L) carries the unit of r; firmware holding r in metres gets m/rad). In SI:

    τ [N·m] = P_X J X̃ + D_X J Ẋ̃ + 1e-3 P_θ θ̃ + 1e-3 D_θ θ̇̃        (J in m/rad, X̃ in m)

Why (docs/testbed.md: "its velocity was filtered, or the units differ"): the rig was stable over the
stroke with these gains and did not chatter at the torque limit. In the "consistent" reading
(``"mm-mNm"``, J in mm/rad: the J·P_X, J·D_X terms 1000× larger) one count of the 18 µm encoder
differenced at 1 kHz commands ~48 mN·m at 30 mm; tracking a slow plan the torque ripples by
~25 mN·m RMS and touches the 50 mN·m saturation, and the loop is stable only for string damping
ζ_s in about [0.25, 0.62] at the identified stiffness. No velocity filter a microcontroller would
run rescues it: every one tested (M-sample difference, 1st/2nd-order low-pass, α–β observer)
narrows that window or empties it, because the D_X loop's bandwidth (~700 rad/s) sits near the
Nyquist frequency and any lag destabilizes the string mode. The per-tick reading (``"tick"``:
velocities per 1 ms) is unstable even as an ideal continuous loop beyond ~8 mm (no damping left for
the non-collocated P_X). Every N·m reading is unstable. ``"mNm-Jm"`` is stable for every
ζ_s in [0, 2] over [1 mm, 0.3 L] and its torque ripple is ~0.2 mN·m: so the units differ, and
this is the reading kept. Its cost, shown and not hidden: the payload terms are weak, so the loop
is mostly a motor-side PD (P_θ/D_θ ≈ 2 s⁻¹) around the feedforward; tracking errors of fast plans
decay slowly and stiction can hold the payload outside a 2 % settling band (the friction dead band
(τ_c + J F_c)/(k_θ/J + k_X), :func:`tsa_topp.analysis.testbed.calibration.friction_deadband`, is 1.5 mm at 5 mm
and 5.4 mm at 30 mm; the 5 → 30 mm plans end held 1.1–1.2 mm above the goal). The other readings stay selectable
(``units=...``) for ablation.

Velocity estimate: the raw backward difference by default (:class:`~tsa_topp.analysis.testbed.estimators.VelocityEstimator`,
``Sensors.velocity``); with the chosen reading one count is worth ~0.05 mN·m, nothing to filter.

Sensors (:class:`Sensors`)
--------------------------
Motor encoder 1024 CPT in quadrature (4096 counts/rev), linear encoder 18 µm, both floor-quantized;
velocities by ``velocity`` (a :class:`~tsa_topp.analysis.testbed.estimators.VelocityEstimator`, the same on both
encoders) or, when that is None, the legacy ``velocity_cutoff_hz``: the backward difference through
a first-order IIR low-pass (None = raw difference). Gaussian position noise before quantization: off
by default, seedable.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams, model
from tsa_topp.checks import require_number

from .estimators import VelocityEstimator

__all__ = [
    "CONTROL_PERIOD", "ReferenceGains", "ScheduledGains", "Sensors", "UNIT_READINGS",
    "DEFAULT_VELOCITY_CUTOFF_HZ", "DEFAULT_UNITS",
]

CONTROL_PERIOD = 1e-3  # s, the 1 kHz firmware loop

#: Velocity-filter cutoff [Hz] chosen with the linearized analysis (tsa_topp.analysis.testbed.stability).
DEFAULT_VELOCITY_CUTOFF_HZ: float | None = None

#: Readings of the E17 gain units: factors (on J·P_X, J·D_X, P_θ, D_θ) that turn the published
#: numbers into SI gains. X is in mm and θ in rad in all but "SI"; the readings differ in the
#: torque unit (mN·m or N·m), the unit of J (mm/rad, or m/rad: J = r · f(X/L) carries the unit of
#: r, so firmware holding r in metres gets m/rad whatever unit X has) and the time base of the
#: velocities (per second, or per 1 ms control tick: Ẋ in mm/ms, θ̇ in rad/ms).
#: factor(J·P_X) = τ-unit · J-unit · 1e3 (X mm), factor(J·D_X) = that · time base,
#: factor(P_θ) = τ-unit, factor(D_θ) = τ-unit · time base.
UNIT_READINGS = {
    "mNm-Jm": (1.0, 1.0, 1e-3, 1e-3),           # J in m/rad: the default (docs/testbed.md)
    "mm-mNm": (1e3, 1e3, 1e-3, 1e-3),           # J in mm/rad: the "consistent" reading
    "tick": (1e3, 1.0, 1e-3, 1e-6),             # mm-mNm with velocities per control tick
    "mNm-Jm-tick": (1.0, 1e-3, 1e-3, 1e-6),
    "mm-Nm": (1e6, 1e6, 1.0, 1.0),              # τ in N·m, J in mm/rad
    "Nm-Jmm-tick": (1e6, 1e3, 1.0, 1e-3),
    "Nm-Jm": (1e3, 1e3, 1.0, 1.0),
    "Nm-Jm-tick": (1e3, 1.0, 1.0, 1e-3),
    "SI": (1.0, 1.0, 1.0, 1.0),                 # everything SI (X in m)
}

#: The reading :class:`ReferenceGains` uses unless told otherwise.
DEFAULT_UNITS = "mNm-Jm"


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


@dataclass(frozen=True)
class Sensors:
    """Quantized position sensors and the firmware's velocity estimate.

    Parameters
    ----------
    counts_per_rev : int — motor encoder counts per revolution (4096 = 1024 CPT ×4); 0 = ideal
    linear_resolution : float — payload encoder resolution [m] (18 µm); 0 = ideal
    velocity_cutoff_hz : float or None — first-order low-pass on the differenced counts [Hz];
        None = raw backward difference (used only when ``velocity`` is None)
    noise_theta, noise_X : float — std of Gaussian position noise [rad], [m] (0 = off)
    seed : int or None — noise generator seed
    """

    counts_per_rev: int = 4096
    linear_resolution: float = 18e-6
    velocity_cutoff_hz: float | None = DEFAULT_VELOCITY_CUTOFF_HZ
    noise_theta: float = 0.0
    noise_X: float = 0.0
    seed: int | None = 0
    velocity: VelocityEstimator | None = None

    def __post_init__(self) -> None:
        for name in ("counts_per_rev", "linear_resolution", "noise_theta", "noise_X"):
            require_number(f"Sensors.{name}", getattr(self, name), 0.0)
        if self.velocity_cutoff_hz is not None:  # None: the raw difference
            require_number("velocity_cutoff_hz", self.velocity_cutoff_hz, 0.0, strict=True, unit="Hz")

    @property
    def theta_step(self) -> float:
        """Motor angle per count [rad] (0 = ideal)."""
        return 2.0 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0

    @property
    def estimator(self) -> VelocityEstimator:
        """The velocity estimator run on both encoders (``velocity``, else from ``velocity_cutoff_hz``)."""
        if self.velocity is not None:
            return self.velocity
        if self.velocity_cutoff_hz is None:
            return VelocityEstimator()
        return VelocityEstimator("lowpass1", self.velocity_cutoff_hz)

    def filter_coefficient(self, period: float = CONTROL_PERIOD) -> float:
        """a of the IIR low-pass (1 = raw difference)."""
        if self.velocity_cutoff_hz is None:
            return 1.0
        return 1.0 - math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * period)

    def ideal(self) -> "Sensors":
        """Same velocity filter, no quantization, no noise."""
        return Sensors(0, 0.0, self.velocity_cutoff_hz, 0.0, 0.0, self.seed, self.velocity)
