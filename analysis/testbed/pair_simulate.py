r"""The antagonistic pair tracked in closed loop at 1 kHz (docs/testbed.md §8).

The loop, its chaining and its draws are the single device's (:mod:`.loop`, :func:`~.simulate.track_lanes`,
:func:`~.draws.track_chains`, :func:`~.draws.track_draws`), and so are the record and the metrics
(:mod:`.result`, :mod:`.metrics`). What is the pair's own is here, :class:`PairDevice`:

- sensing: an encoder on each motor (4096 counts/rev) and one on the joint whose count is 18 µm / ρ
  (at each string what the single rig's linear encoder resolves), no load cells; both contractions
  come from the joint through E20, X̂_i = X⁰ + e_i ρ q̂, V̂_i = e_i ρ q̂̇ (e₁ = +1, e₂ = −1);
- the estimate: the single rig's Kalman filter designed on the pair (:mod:`.pair_kalman`);
- control: E17 on each motor with its own string's J and plan (:class:`~tsa_topp.pair.PairTrajectory`);
  while the reference is at rest, E21 at rest with every friction sign 0 and the least co-contraction
  that holds the joint (T₁ − T₂ = G₀ sin q / ρ, the lower at T_min), the run starting at rest there.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tsa_topp import InvalidParameterError
from tsa_topp.checks import require_number
from tsa_topp.pair import PairParams, PairTrajectory
from tsa_topp.pair.model import SIDES, string_torque, tension_difference

from . import loop
from .controller import CONTROL_PERIOD, DEFAULT_ESTIMATOR, DEFAULT_UNITS, ReferenceGains
from .kalman import ENCODER_COUNTS, KalmanEstimator, LINEAR_RESOLUTION
from .metrics import PairTrackingMetrics, pair_metrics
from .pair_kalman import design_pair_kalman
from .pair_plant import PairPlant, PairPlantConfig, PairPlantState
from .result import PairTrackingResult
from .simulate import DEFAULT_HOLD, DEVICES, Device, Lane, track

__all__ = ["PairSensors", "PairTrackingResult", "PairTrackingMetrics", "PairDevice", "PAIR", "track_pair",
           "pair_metrics", "pair_rig", "REFERENCE_PAIR_MOVES_DEG"]

#: The reference pair's moves (spec §5.3): −45° → +45° and back [deg].
REFERENCE_PAIR_MOVES_DEG = ((-45.0, 45.0), (45.0, -45.0))


@dataclass(frozen=True)
class PairSensors:
    """Both motor encoders, the joint encoder and the firmware's estimate.

    Parameters
    ----------
    counts_per_rev : int — counts per revolution of each motor encoder (0 = ideal)
    joint_step : float or None — joint encoder count [rad]; None: 18 µm / ρ (see the module docstring); 0 = ideal
    estimator : KalmanEstimator — the settings of the pair's Kalman filter (:mod:`.pair_kalman`)
    encoder_noise : float — std of Gaussian position noise before quantization [counts of each encoder] (0 = off)
    seed : int or None — noise generator seed
    """

    counts_per_rev: int = ENCODER_COUNTS
    joint_step: float | None = None
    estimator: KalmanEstimator = DEFAULT_ESTIMATOR
    encoder_noise: float = 0.0
    seed: int | None = 0

    def __post_init__(self) -> None:
        require_number("PairSensors.counts_per_rev", self.counts_per_rev, 0.0)
        require_number("PairSensors.encoder_noise", self.encoder_noise, 0.0, unit="counts")
        if self.joint_step is not None:
            require_number("PairSensors.joint_step", self.joint_step, 0.0, unit="rad")
        if not isinstance(self.estimator, KalmanEstimator):
            raise InvalidParameterError(f"PairSensors.estimator must be a KalmanEstimator (the pair's filter), "
                                        f"got {type(self.estimator).__name__}")

    @property
    def theta_step(self) -> float:
        """Motor angle per count [rad] (0 = ideal)."""
        return 2.0 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0

    def joint_count(self, pp: PairParams) -> float:
        """The joint encoder's count [rad] on the pair ``pp``."""
        return LINEAR_RESOLUTION / pp.pulley_radius if self.joint_step is None else float(self.joint_step)

    def noisy(self, counts: float) -> "PairSensors":
        """These sensors with position noise of ``counts`` counts (a realization's, :class:`~.draws.Draws`)."""
        return dataclasses.replace(self, encoder_noise=float(counts))


def _rest(traj: PairTrajectory, q: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """((τ₁, τ₂) [N·m], (T₁, T₂) [N]) holding the joint at rest at q with every friction sign 0 and
    the least co-contraction (the lower tension at its T_min), as the plans choose their free tension."""
    tr = traj.transition
    pp = tr.params
    D = float(tension_difference(pp, q, 0.0, 0.0, 0.0))   # T₁ − T₂ at rest: G₀ sin q / ρ
    T2 = max(tr.limits.side_2.min_tension, tr.limits.side_1.min_tension - D)
    T1 = T2 + D
    taus = tuple(float(string_torque(p, pp.rest_contraction + e * pp.pulley_radius * q, 0.0, 0.0, T, 0.0))
                 for p, e, T in zip(pp.strings, SIDES, (T1, T2)))
    return taus, (T1, T2)


class PairDevice(Device):
    """The pair as the loop reads it (:class:`~.simulate.Device`): two sides on the joint, readings
    (θ₁, θ₂, q), the pair's Kalman filter, the joint's record."""

    sides = 2
    config_class, plant_class, state_class, sensors_class = PairPlantConfig, PairPlant, PairPlantState, PairSensors

    def rest_state(self, config: PairPlantConfig, trajectory: PairTrajectory, offset: float = 0.0) -> PairPlantState:
        """At rest at the plan's start moved by ``offset`` [m] of string (offset / ρ of joint), with the
        least co-contraction that holds the joint there."""
        q = trajectory.transition.start + offset / trajectory.transition.params.pulley_radius
        return PairPlant(config).rest_state(q, _rest(trajectory, q)[1])

    def position_text(self, y: float) -> str:
        return f"{y:g} rad"

    def side_params(self, trajectory: PairTrajectory) -> list:
        return list(trajectory.transition.params.strings)

    def references(self, trajectory: PairTrajectory, t: np.ndarray, feedforward: bool, rest_friction: bool,
                   period: float) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        tr = trajectory.transition
        ref = trajectory.evaluate(t)
        ff = np.stack([ref.torque_1, ref.torque_2]) if feedforward else np.zeros((2, t.size))
        start = np.array(_rest(trajectory, tr.start)[0])
        if feedforward:   # E21 at rest with every friction sign 0 (the holding torques)
            ff[:, t >= trajectory.duration] = np.array(_rest(trajectory, tr.goal)[0])[:, None]
        refs = np.stack([np.stack([getattr(ref, f"{k}_{i}") for k in ("theta", "theta_dot", "X", "Xd")])
                         for i in (1, 2)])
        return ref, refs, ff, start if feedforward else np.zeros(2), start

    def sensing(self, sensors: PairSensors, trajectory: PairTrajectory):
        steps = (sensors.theta_step, sensors.joint_count(trajectory.transition.params))
        return steps, (sensors.encoder_noise * steps[0], sensors.encoder_noise * steps[1])

    def start_estimate(self, sensors: PairSensors, period: float, readings: np.ndarray, trajectory: PairTrajectory,
                       steps: tuple[float, float]) -> Any:
        design = design_pair_kalman(sensors.estimator, trajectory.transition.params, float(period), steps[1])
        return design.start(tuple(float(v) for v in readings), steps)

    def result(self, lane: Lane, p: dict[str, Any], rows: np.ndarray, label: str, wall: float,
               band: float | None) -> PairTrackingResult:
        ref, L = p["ref"], loop.LOAD_ROW
        res = PairTrackingResult(
            q=rows[:, L["y"]], qd=rows[:, L["yd"]], q_ref=ref.q, qd_ref=ref.qd, q_meas=rows[:, L["y_meas"]],
            theta_ref=np.column_stack([ref.theta_1, ref.theta_2]),
            omega_ref=np.column_stack([ref.theta_dot_1, ref.theta_dot_2]), torque_ff=p["ff"].T.copy(),
            final_command=(float(p["command"][0]), float(p["command"][1])), **self.recorded(lane, p, rows, label, wall))
        res.metrics = pair_metrics(res, band=band)
        return res


#: The antagonistic pair.
PAIR = PairDevice()
DEVICES[PairTrajectory] = PAIR


def pair_rig(rig: Any, params: PairParams | None = None) -> dict[str, Any]:
    """Keyword arguments of :func:`track_pair` that run the single rig's unknowns (a :class:`~.facts.Rig`:
    gain reading, estimator, ζ_s, stiffness, Coulomb scale, stiction, reaction) on the pair ``params``."""
    plant = PairPlantConfig(params=params or PairParams(), **rig.plant().options())  # the rig's plant options
    return {"plant": plant, "sensors": PairSensors(estimator=rig.sensors().estimator), "units": rig.units}


def track_pair(trajectory: PairTrajectory, plant: PairPlantConfig | None = None, sensors: PairSensors | None = None,
               units: str = DEFAULT_UNITS, hold: float = DEFAULT_HOLD, period: float = CONTROL_PERIOD,
               band: float | None = None, initial_state: PairPlantState | None = None,
               initial_command: tuple[float, float] | None = None, initial_estimate: Any = None) -> PairTrackingResult:
    """Track a pair plan in closed loop on the simulated pair: :func:`~.simulate.track` with the
    reference gains in ``units``.

    Parameters
    ----------
    trajectory : PairTrajectory — the plan (its params are the controller's and the estimator's model)
    plant : PairPlantConfig, optional — default: the single rig's default unknowns on the plan's pair
    sensors : PairSensors, optional; units : str — reading of the E17 gains (:data:`~.controller.UNIT_READINGS`)
    hold : float — time simulated after t_f [s]; period : float [s]; band : float, optional — settling band [rad]
    initial_state, initial_command, initial_estimate — continue a previous run (chains: :func:`~.draws.track_pair_sequence`)

    Returns
    -------
    PairTrackingResult, with ``metrics`` (:func:`pair_metrics`).

    Raises
    ------
    InvalidParameterError — negative hold, non-positive period, unknown gain units.
    tsa_topp.analysis.testbed.plant.SimulationError — the plant left its valid range.
    """
    return track(trajectory, ReferenceGains(units=units), plant, sensors, hold, period, band=band,
                 initial_state=initial_state, initial_command=initial_command, initial_estimate=initial_estimate)
