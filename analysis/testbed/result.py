"""The record of one tracked plan: :class:`TrackingResult`.

Its own module so that the metrics (:mod:`.metrics`) read the result type and the simulation
(:mod:`.simulate`) writes it, without either importing the other's dependents.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tsa_topp import Trajectory

from .controller import Sensors
from .plant import PlantConfig, PlantState

__all__ = ["Record", "TrackingResult", "PairTrackingResult"]


class Record:
    """What every device's tracked record has beside its arrays: the sample times ``t`` [s], the
    applied ``torque`` [N·m] and motor speed ``omega`` [rad/s] (shape (n,) for one side, (n, N) for
    N sides; docs/testbed.md §4)."""

    t: np.ndarray
    torque: np.ndarray
    omega: np.ndarray

    @property
    def power(self) -> np.ndarray:
        """Motor mechanical power τ ω at the samples [W] (per side)."""
        return self.torque * self.omega

    @property
    def duration(self) -> float:
        """Length of the record [s]."""
        return float(self.t[-1] + (self.t[1] - self.t[0]))


@dataclass
class TrackingResult(Record):
    """Time series of one tracked plan (python-control style: the data and what was measured).

    All arrays have shape (n,), sample k at t[k] = k T_s; plant quantities are the true states at
    t[k]; ``torque`` is what the motor applied on [t_k, t_{k+1}) (after the delay and saturation),
    ``tension_min``/``tension_max``/``slack_time`` are over that period at integrator resolution.

    Attributes
    ----------
    t [s]; X [m], V [m/s], theta [rad], omega [rad/s] (true); X_meas [m], theta_meas [rad]
    (readings), X_est [m], theta_est [rad], V_est [m/s], omega_est [rad/s] (the firmware's estimate); X_ref [m], V_ref [m/s], theta_ref [rad],
    omega_ref [rad/s], torque_ff [N·m] (plan); command [N·m] (computed at t_k); torque [N·m];
    tension [N] (at t_k); tension_min, tension_max [N]; slack_time [s]; power [W] = torque · ω.
    trajectory : Trajectory; plant : PlantConfig; sensors : Sensors; gains : str (description);
    wall_time_s : float — simulation time on this machine; metrics : TrackingMetrics (filled by
    :func:`track`); final_state : PlantState — the plant at the end of the record (t = duration);
    final_command : float — the command computed at the last sample [N·m] (held over the next
    period: what a chained run (:func:`~.draws.track_chains`) hands to the next move); final_estimate — the firmware's
    running estimator at the end of the record (continued by the next move of a sequence).
    """

    t: np.ndarray
    X: np.ndarray
    V: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    X_meas: np.ndarray
    theta_meas: np.ndarray
    V_est: np.ndarray
    omega_est: np.ndarray
    X_est: np.ndarray
    theta_est: np.ndarray
    X_ref: np.ndarray
    V_ref: np.ndarray
    theta_ref: np.ndarray
    omega_ref: np.ndarray
    torque_ff: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    tension: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    slack_time: np.ndarray
    trajectory: Trajectory = field(repr=False)
    plant: PlantConfig = field(repr=False)
    sensors: Sensors = field(repr=False)
    gains: str = ""
    wall_time_s: float = 0.0
    metrics: Any = None
    final_state: PlantState | None = field(default=None, repr=False)
    final_command: float = math.nan
    final_estimate: Any = field(default=None, repr=False)
    settling_band: float | None = None

    def slack_intervals(self) -> list[tuple[float, float]]:
        """Merged [start, end) control periods that contained slack (T = 0) [s]."""
        out: list[tuple[float, float]] = []
        dt = self.t[1] - self.t[0]
        for k in np.flatnonzero(self.slack_time > 0):
            a, b = float(self.t[k]), float(self.t[k] + dt)
            if out and abs(out[-1][1] - a) < 1e-12:
                out[-1] = (out[-1][0], b)
            else:
                out.append((a, b))
        return out


@dataclass
class PairTrackingResult(Record):
    """Time series of one tracked move of the antagonistic pair (:mod:`.pair_simulate`): the record of
    :class:`TrackingResult` on two sides, the load being the joint; sample k at t[k] = k T_s.

    Attributes
    ----------
    t [s]; q [rad], qd [rad/s] (true), q_ref, qd_ref [rad, rad/s] (plan), q_meas [rad] (joint reading);
    per side, shape (n, 2) with column i − 1 for side i: theta, omega (true), theta_ref, omega_ref,
    theta_est, omega_est, X_est [m], V_est [m/s], torque_ff, command, torque (applied over
    [t_k, t_{k+1})) [N·m], tension (at t_k), tension_min, tension_max [N], slack_time [s];
    trajectory, plant, sensors, gains (label), wall_time_s, metrics, final_state, final_command
    (the commands of the last sample), final_estimate (the running estimator).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    q_meas: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    theta_ref: np.ndarray
    omega_ref: np.ndarray
    theta_est: np.ndarray
    omega_est: np.ndarray
    X_est: np.ndarray
    V_est: np.ndarray
    torque_ff: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    tension: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    slack_time: np.ndarray
    trajectory: Any = field(repr=False)
    plant: Any = field(repr=False)
    sensors: Any = field(repr=False)
    gains: str = ""
    wall_time_s: float = 0.0
    metrics: Any = None
    final_state: Any = field(default=None, repr=False)
    final_command: tuple[float, float] = (math.nan, math.nan)
    final_estimate: Any = field(default=None, repr=False)
