r"""Logs of the simulated rig: a plan tracked on a device with hidden parameters, and what the
rig's sensors measured (docs/identification.md §5) — so that :func:`~.fit.identify` can be tested
against a known truth.

The plant is the testbed's (:class:`~tsa_topp.analysis.testbed.facts.Rig`, its unknowns as
calibrated) built from the hidden :class:`~tsa_topp.TSAParams`; the controller and its Kalman
filter keep the model they are given (the nominal one by default), as a user's firmware does before
the device is identified. The readings are the testbed's: both encoders floor-quantized after
Gaussian noise of half a count (the draw's, :class:`~tsa_topp.analysis.testbed.draws.Draws`); the
torque is the one the driver applied, with :attr:`LogSensors.torque_noise` of current-sense noise;
the load cell reads the string's tension with :attr:`LogSensors.tension_noise` and
:attr:`LogSensors.tension_resolution`.

``feedback="motor"`` runs E17 with its payload gains off (motor angle and speed only): the
excitation of a device far from the guess is then tracked in θ and the payload goes where the
string takes it, instead of the two encoders' feedback fighting over a wrong kinematics (on the
reference loop a radius or length 30 % off saturates the driver and slackens the string).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tsa_topp import InvalidParameterError, Trajectory, TSAParams
from tsa_topp.checks import require_int, require_number

from .logs import RigLog

__all__ = ["LogSensors", "FEEDBACK", "track_plan", "rig_log"]

#: "full": E17 as the rig runs it; "motor": E17 with the payload gains off (identification runs)
FEEDBACK = ("full", "motor")


@dataclass(frozen=True)
class LogSensors:
    """What the simulated rig's log adds to the testbed's encoders.

    Parameters
    ----------
    load_cell : bool — log the string tension (``tension_N``)
    tension_noise : float — std of the load cell's Gaussian noise [N]
    tension_resolution : float — its quantization step [N] (0: none)
    torque_noise : float — std of the logged torque's noise [N·m] (current sense × k_t)
    """

    load_cell: bool = True
    tension_noise: float = 0.05
    tension_resolution: float = 0.01
    torque_noise: float = 2e-5

    def __post_init__(self) -> None:
        if not isinstance(self.load_cell, bool):
            raise InvalidParameterError(f"LogSensors.load_cell = {self.load_cell!r} must be a bool")
        require_number("LogSensors.tension_noise", self.tension_noise, 0.0, unit="N")
        require_number("LogSensors.tension_resolution", self.tension_resolution, 0.0, unit="N")
        require_number("LogSensors.torque_noise", self.torque_noise, 0.0, unit="N·m")


def track_plan(moves: Sequence[Trajectory], rests: Sequence[float], true_params: TSAParams,
               controller_params: TSAParams | None = None, feedback: str = "full", seed: int = 0, rig=None):
    """Track a chain of moves on the simulated rig built from ``true_params`` (one realization).

    Parameters
    ----------
    moves, rests : the plan (:func:`~.experiments.read_plan`), each move followed by its rest [s]
    true_params : TSAParams — the hidden device the plant is built from
    controller_params : TSAParams, optional — the model of the controller, its Kalman filter and the
        moves' feedforward (default the moves' own)
    feedback : str — one of :data:`FEEDBACK`
    seed : int — the realization (draw 0 of :class:`~tsa_topp.analysis.testbed.draws.Draws` with this seed)
    rig : Rig, optional — the rig's unknowns (default :class:`~tsa_topp.analysis.testbed.facts.Rig` ())

    Returns
    -------
    list of TrackingResult, one per move (or the SimulationError where the plant left its range)
    """
    from ..testbed.controller import ReferenceGains
    from ..testbed.draws import Draws, track_chains
    from ..testbed.facts import Rig

    if feedback not in FEEDBACK:
        raise InvalidParameterError(f"feedback = {feedback!r}; valid: {', '.join(FEEDBACK)}")
    require_int("seed", seed, 0)
    if not moves:
        raise InvalidParameterError("track_plan needs at least one move")
    model_p = controller_params or moves[0].transition.params
    base = rig or Rig()
    rig = dataclasses.replace(base, params=model_p)
    if controller_params is not None:   # the feedforward of every move on the controller's model
        moves = [Trajectory(dataclasses.replace(m.transition, params=model_p), m.breaks, m.coeffs, m.info)
                 for m in moves]
    opts = rig.options(true_params)
    gains = opts["gains"] if feedback == "full" else ReferenceGains(P_X=0.0, D_X=0.0, units=rig.units, params=model_p)
    runs = track_chains({"plan": list(moves)}, {"plan": [float(r) for r in rests]}, Draws(1, seed),
                        plant=opts["plant"], sensors=opts["sensors"], gains=gains)
    return runs["plan"][0]


def rig_log(results: Sequence, sensors: LogSensors | None = None, seed: int = 0, source: str = "simulated rig") -> RigLog:
    """What the rig's sensors measured over a chain of tracked moves, one time axis from 0.

    Parameters
    ----------
    results : sequence of TrackingResult — consecutive moves of one run (:func:`track_plan`)
    sensors : LogSensors, optional
    seed : int — seed of the load cell's and the torque's noise
    source : str — the log's name

    Raises
    ------
    InvalidParameterError — a move did not run (the plant left its valid range)
    """
    s = sensors or LogSensors()
    parts = {"t": [], "theta": [], "X": [], "torque": [], "tension": []}
    offset = 0.0
    for i, res in enumerate(results):
        if not hasattr(res, "theta_meas"):
            raise InvalidParameterError(f"move {i + 1} of the simulated run did not run: {res}")
        dt = float(res.t[1] - res.t[0])
        parts["t"].append(offset + res.t)
        parts["theta"].append(res.theta_meas)
        parts["X"].append(res.X_meas)
        parts["torque"].append(res.torque)
        parts["tension"].append(res.tension)
        offset += res.t.size * dt
    data = {k: np.concatenate(v) for k, v in parts.items()}
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 24, 1]))
    torque = data["torque"] + rng.normal(0.0, s.torque_noise, data["t"].size) if s.torque_noise else data["torque"]
    tension = None
    if s.load_cell:
        tension = data["tension"] + (rng.normal(0.0, s.tension_noise, data["t"].size) if s.tension_noise else 0.0)
        if s.tension_resolution:
            tension = np.round(tension / s.tension_resolution) * s.tension_resolution
    return RigLog(data["t"], data["theta"], data["X"], torque, tension, source)
