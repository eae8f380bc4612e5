"""The record of one tracked plan: :class:`TrackingResult`.

Its own module so that the metrics (:mod:`.metrics`) read the result type and the simulation
(:mod:`.simulate`) writes it, without either importing the other's dependents.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["SIDE_FIELDS", "Record", "TrackingResult", "PairTrackingResult"]


#: The per-side columns every device's record has (of :data:`~.loop.SIDE_ROW`, read by
#: :meth:`~.simulate.Device.recorded`).
SIDE_FIELDS = ("theta", "omega", "theta_est", "omega_est", "X_est", "V_est", "command", "torque", "tension",
               "tension_min", "tension_max", "slack_time")


@dataclass(kw_only=True)
class Record:
    """What every device's tracked record has (docs/testbed.md §4): sample k at t[k] = k T_s [s];
    per side (shape (n,) for one side, (n, N) with column i − 1 for side i of N): theta, omega
    (true) [rad, rad/s], theta_ref, omega_ref (plan), theta_est, omega_est (the firmware's
    estimate), X_est [m], V_est [m/s], torque_ff (plan), command (computed at t_k), torque
    (applied over [t_k, t_{k+1}), after the delay and saturation) [N·m], tension (at t_k),
    tension_min, tension_max [N] and slack_time [s] (over that period at integrator resolution);
    trajectory, plant, sensors; gains : str (description); wall_time_s : float — simulation time
    on this machine; metrics (filled by :func:`~.simulate.track`); final_state — the plant at the
    end of the record (t = duration); final_command — the command(s) computed at the last sample
    [N·m] (held over the next period: what a chained run (:func:`~.draws.track_chains`) hands to the
    next move); final_estimate — the running estimator at the end (continued by the next move).
    """

    t: np.ndarray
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
    final_command: Any = math.nan
    final_estimate: Any = field(default=None, repr=False)

    @property
    def power(self) -> np.ndarray:
        """Motor mechanical power τ ω at the samples [W] (per side)."""
        return self.torque * self.omega

    @property
    def duration(self) -> float:
        """Length of the record [s]."""
        return float(self.t[-1] + (self.t[1] - self.t[0]))


@dataclass(kw_only=True)
class TrackingResult(Record):
    """Time series of one tracked plan of the single TSA (python-control style: the data and what
    was measured): the :class:`Record`, shape (n,), and the load's X, V [m, m/s] (true), X_meas [m],
    theta_meas [rad] (readings), X_ref, V_ref (plan); trajectory : Trajectory; plant : PlantConfig;
    sensors : Sensors; final_state : PlantState; final_command : float; settling_band [m] (of the
    metrics).
    """

    X: np.ndarray
    V: np.ndarray
    X_meas: np.ndarray
    theta_meas: np.ndarray
    X_ref: np.ndarray
    V_ref: np.ndarray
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


@dataclass(kw_only=True)
class PairTrackingResult(Record):
    """Time series of one tracked move of the antagonistic pair (:mod:`.pair_simulate`): the
    :class:`Record` on two sides, shape (n, 2), and the joint's q [rad], qd [rad/s] (true), q_ref,
    qd_ref (plan), q_meas [rad] (reading); final_command : (float, float).
    """

    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    q_meas: np.ndarray
    final_command: tuple[float, float] = (math.nan, math.nan)
