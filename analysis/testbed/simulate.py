r"""Closed-loop simulation: a plan tracked by the 1 kHz E17 controller on the simulated testbed.

One sample k at t_k = k T_s:

1. the sensors read the plant (noise, then quantization), the firmware differences and filters them;
2. the controller computes v_k = τ*_k + g(X̂_k)·(r_k − m_k) (:mod:`tsa_topp.analysis.testbed.controller`);
3. the plant integrates over [t_k, t_{k+1}) under the torque w_k = v_{k−1} (one sample of delay,
   zero-order hold, driver saturation inside the plant).

Before t = 0 the loop has been at rest at the start for long: the first held torque w_0 is the
plan's holding torque at the start (E7 at rest; no friction term on a reference at rest: see
``rest_friction``). The record runs to t_f + ``hold`` so that settling,
overshoot and slack after the plan ends are seen.

The loop is the same for every device (:mod:`.loop`: N motor-and-string sides on one load); what a
device adds is how its plans, plant, sensors and records read (:class:`Device`: the single TSA here,
:data:`SINGLE`; the antagonistic pair in :mod:`.pair_simulate`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, Trajectory, model
from tsa_topp.checks import require_number

from . import loop
from .controller import CONTROL_PERIOD, UNIT_READINGS, ReferenceGains, ScheduledGains, Sensors
from .metrics import settling_band, tracking_metrics
from .plant import Plant, PlantConfig, PlantState, SimulationError
from .result import SIDE_FIELDS, TrackingResult

__all__ = ["TrackingResult", "Lane", "Device", "SINGLE", "DEVICES", "device_of", "track", "track_lanes", "quantizer",
           "DEFAULT_HOLD"]

DEFAULT_HOLD = 1.0  # s after the plan ends: 5 -> 30 mm runs are at rest by ~0.3 s (docs/testbed.md)


def quantizer(step: float) -> Callable[[float], float]:
    if step <= 0:
        return lambda x: x
    return lambda x: math.floor(x / step) * step


@dataclass
class Lane:
    """One run of a batch (:func:`track_lanes`): a plan on a plant, with what differs between runs.

    Parameters
    ----------
    trajectory : Trajectory or PairTrajectory; hold : float — time simulated after t_f [s]
    plant : the device's plant configuration; sensors : its sensors — the estimator must be the batch's
    initial_state, initial_command, initial_estimate — as :func:`track` (None: its defaults)
    rng : numpy Generator, optional — draws the sensor noise (default: one seeded by ``sensors.seed``)
    gain_factor, feedforward_factor : float — factors on every feedback gain and on τ* (a
        realization's last-bit perturbation; 1 = none)
    """

    trajectory: Any
    hold: float
    plant: Any
    sensors: Any
    initial_state: Any = None
    initial_command: Any = None
    initial_estimate: Any = None
    rng: Any = None
    gain_factor: float = 1.0
    feedforward_factor: float = 1.0


class Device:
    """How the loop reads one device: the single TSA (this class, :data:`SINGLE`); the pair
    overrides it (:class:`~.pair_simulate.PairDevice`). Every method is small and device-specific;
    the loop, its chaining and its draws are not."""

    sides = 1
    #: the device's plant configuration, plant, plant state and sensors
    config_class, plant_class, state_class, sensors_class = PlantConfig, Plant, PlantState, Sensors

    def default_plant(self, trajectory: Any) -> Any:
        return self.config_class(params=trajectory.transition.params)

    def default_sensors(self) -> Any:
        return self.sensors_class()

    def position_text(self, y: float) -> str:
        """A load position as the device's messages print it."""
        return f"{y * 1e3:g} mm"

    def plant(self, config: Any) -> Any:
        return self.plant_class(config)

    def rest_state(self, config: Any, trajectory: Any, offset: float = 0.0) -> PlantState:
        """At rest at the plan's start moved by ``offset`` [m], holding its load."""
        return Plant(config).rest_state(trajectory.transition.start + offset)

    def state_vector(self, s: Any) -> np.ndarray:
        return s.vector()

    def state_of(self, x: np.ndarray) -> Any:
        return self.state_class(*(float(v) for v in x))

    def side_params(self, trajectory: Any) -> list:
        return [trajectory.transition.params]

    def references(self, trajectory: Any, t: np.ndarray, feedforward: bool, rest_friction: bool,
                   period: float) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(the plan evaluated at t, refs (N, 4, n) θ*, θ̇*, X*, Ẋ* per side, τ* (N, n), τ* before
        t = 0 (N,), the torques held over the first period (N,))."""
        tr = trajectory.transition
        ref = trajectory.evaluate(t)
        rest = trajectory.evaluate(np.array([-period]))
        ff = ref.torque.copy() if feedforward else np.zeros(t.size)
        ff_prev = float(rest.torque[0]) if feedforward else 0.0
        if feedforward and not rest_friction:   # E7 on a reference at rest: sgn(θ̇*) = 0, no friction term
            ff[t >= trajectory.duration] = float(model.motor_torque(tr.params, tr.goal, 0.0, 0.0, 0.0))
            ff_prev = float(model.motor_torque(tr.params, tr.start, 0.0, 0.0, 0.0))
        held = ff_prev if feedforward else float(rest.torque[0])
        refs = np.stack([ref.theta, ref.theta_dot, ref.X, ref.Xd])[None]
        return ref, refs, ff[None], np.array([ff_prev]), np.array([held])

    def sensing(self, sensors: Sensors, trajectory: Any) -> tuple[tuple[float, float], tuple[float, float]]:
        """((motor count [rad], load count), (motor noise std [rad], load noise std))."""
        return sensors.steps, (sensors.noise_theta, sensors.noise_X)

    def start_estimate(self, sensors: Sensors, period: float, readings: np.ndarray, trajectory: Any,
                       steps: tuple[float, float]) -> Any:
        return sensors.estimator.start(period, float(readings[0]), float(readings[1]), trajectory.transition.params,
                                       steps)

    def recorded(self, lane: Lane, p: dict[str, Any], rows: np.ndarray, label: str, wall: float) -> dict[str, Any]:
        """The :class:`~.result.Record` fields of a lane's record ``rows`` (shape (n, row_size)):
        the sides' columns (:data:`~.result.SIDE_FIELDS`, shape (n,) for one side, (n, N) for N),
        the times and the run's description."""
        cols = {k: [loop.side_column(k, j) for j in range(self.sides)] for k in SIDE_FIELDS}
        return {**{k: rows[:, c[0] if self.sides == 1 else c] for k, c in cols.items()}, "t": p["t"],
                "trajectory": lane.trajectory, "plant": lane.plant, "sensors": lane.sensors, "gains": label,
                "wall_time_s": wall}

    def result(self, lane: Lane, p: dict[str, Any], rows: np.ndarray, label: str, wall: float,
               band: float | None) -> TrackingResult:
        ref, L = p["ref"], loop.LOAD_ROW
        res = TrackingResult(
            X=rows[:, L["y"]], V=rows[:, L["yd"]], X_meas=rows[:, L["y_meas"]],
            theta_meas=rows[:, loop.side_column("theta_meas", 0)], X_ref=ref.X, V_ref=ref.Xd, theta_ref=ref.theta,
            omega_ref=ref.theta_dot, torque_ff=p["ff"][0], final_command=float(p["command"][0]),
            settling_band=settling_band(lane.trajectory.transition), **self.recorded(lane, p, rows, label, wall))
        res.metrics = tracking_metrics(res, band=band)
        return res


#: The single TSA on its payload (or load spring).
SINGLE = Device()


#: The device of each kind of plan; :mod:`.pair_simulate` adds the pair's (it builds on this module).
DEVICES: dict[type, Device] = {Trajectory: SINGLE}


def device_of(trajectory: Any) -> Device:
    """The device whose plans ``trajectory`` is (:data:`DEVICES`)."""
    dev = DEVICES.get(type(trajectory))
    if dev is None:
        raise InvalidParameterError(f"the testbed tracks the plans of {', '.join(t.__name__ for t in DEVICES)} "
                                    f"(import analysis.testbed.pair_simulate for the pair's), got {type(trajectory).__name__}")
    return dev


def _gain_tables(law: Any, sides: list) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's form of a gain law on each side's string: (kind, gc (N, 8), gxs, gK)."""
    if isinstance(law, ReferenceGains):
        fpx, fdx, fpt, fdt = UNIT_READINGS[law.units]
        sc = law.scale
        gc = np.array([[sc * fpt * law.P_theta, sc * fdt * law.D_theta, sc * fpx, law.P_X, sc * fdx, law.D_X,
                        p.length, p.radius] for p in sides])
        return loop.REFERENCE_GAINS, gc, np.zeros(2), np.zeros((2, 5))
    if isinstance(law, ScheduledGains):
        return (loop.TABLE_GAINS, np.zeros((len(sides), 8)), np.asarray(law.X_grid, dtype=float),
                np.asarray(law.K, dtype=float))
    raise InvalidParameterError(f"gains must be ReferenceGains or ScheduledGains, got {type(law).__name__}")


def track_lanes(lanes: Sequence[Lane], gains: ReferenceGains | ScheduledGains | None = None,
                period: float = CONTROL_PERIOD, feedforward: bool = True, preview: int = 0,
                band: float | None = None, delay: int = 1, rest_friction: bool = False
                ) -> list[Any]:
    """Track several runs side by side in the compiled loop (:mod:`.loop`).

    Every lane is a run of :func:`track` (its options, shared by all lanes, are this function's);
    lanes share the device, the gains (the reference gains: on each side's string) and the
    estimator (kind and design), and lanes of equal record length run in one call of the kernel.
    Returns one TrackingResult (the device's record) per lane, or the SimulationError of a lane
    whose plant left its valid range (the others are unaffected).
    """
    require_number("period", period, 0.0, strict=True, unit="s")
    require_number("preview", preview, 0.0, unit="samples")
    if delay not in (0, 1):
        raise InvalidParameterError(f"delay = {delay!r} samples; supported: 0, 1")
    if not lanes:
        return []
    for ln in lanes:
        require_number("hold", ln.hold, 0.0, unit="s")
    dev = device_of(lanes[0].trajectory)
    if any(device_of(ln.trajectory) is not dev for ln in lanes):
        raise InvalidParameterError("lanes of one batch must be plans of one device")
    law = gains or ReferenceGains(params=lanes[0].trajectory.transition.params)
    gain_kind, gc, gxs, gK = _gain_tables(law, dev.side_params(lanes[0].trajectory))
    label = getattr(law, "label", None) or repr(law)
    memo: dict[tuple, Any] = {}   # lanes of one plan share its evaluation
    prepared = [_prepare(dev, ln, period, feedforward, preview, rest_friction, memo) for ln in lanes]
    kinds = {p["run"].kind for p in prepared}
    if len(kinds) != 1:
        raise InvalidParameterError("lanes of one batch must share the estimator")
    out: list[Any] = [None] * len(lanes)
    by_n: dict[int, list[int]] = {}
    for i, p in enumerate(prepared):
        by_n.setdefault(p["n"], []).append(i)
    N = dev.sides
    for n, idx in by_n.items():
        group = [prepared[i] for i in idx]
        first = group[0]["run"]
        for p in group[1:]:
            if not _same_tables(first, p["run"]):
                raise InvalidParameterError("lanes of one batch must share the estimator's design")
        m = len(group)
        plants = [p["plant"] for p in group]
        substeps = {lanes[i].plant.substeps for i in idx}
        if len(substeps) != 1:
            raise InvalidParameterError("lanes of one batch must share the plant's substeps")
        rows = np.zeros((m, n, loop.row_size(N)))
        cmd = np.zeros((m, N))
        status = np.zeros(m, dtype=np.int64)
        state = np.stack([p["state"] for p in group])
        est = np.stack([p["run"].state for p in group])
        if first.kind == loop.KALMAN:
            xs, Mt, Gt, nk, half, scd, lcd = first.tables
            FA, FB, FC, FD = np.zeros((1, 1)), np.zeros(1), np.zeros(1), 0.0
        else:
            xs, Mt, Gt, nk, half = np.zeros(2), np.zeros((2, 1, N + 1)), np.zeros((2, 1, 2 * N + 2)), 0, np.zeros(N + 1)
            scd, lcd = plants[0].side_constants, plants[0].load_constants
            FA, FB, FC, FD = first.tables
        qth, qy = group[0]["steps"]
        t0 = time.perf_counter()
        loop.run(float(period), int(delay), np.stack([p["refs"] for p in group]), np.stack([p["ff_prev"] for p in group]),
                 np.stack([p["w0"] for p in group]), np.stack([p["noise"] for p in group]), float(qth), float(qy),
                 np.stack([pl.side_constants for pl in plants]), np.stack([pl.load_constants for pl in plants]),
                 int(substeps.pop()), state, int(first.kind), est, xs, Mt, Gt, int(nk), half, scd, lcd, FA, FB, FC,
                 float(FD), int(gain_kind), gc, gxs, gK, np.array([lanes[i].gain_factor for i in idx], dtype=float),
                 rows, cmd, status)
        wall = (time.perf_counter() - t0) / m
        for j, i in enumerate(idx):
            p, ln = group[j], lanes[i]
            if status[j] != 0:
                out[i] = SimulationError(f"the simulated plant stopped: {loop.STATUS[int(status[j])]}")
                continue
            p["run"].state[:] = est[j]
            p["command"] = cmd[j]
            res = dev.result(ln, p, rows[j], label, wall, band)
            res.final_state = dev.state_of(state[j])
            res.final_estimate = p["run"]
            out[i] = res
    return out


def _same_tables(a: Any, b: Any) -> bool:
    if a is b:
        return True
    if a.kind == loop.KALMAN:
        return a.design is b.design and np.array_equal(a.tables[4], b.tables[4])
    return all(np.array_equal(x, y) for x, y in zip(a.tables, b.tables))


def _prepare(dev: Device, ln: Lane, period: float, feedforward: bool, preview: int, rest_friction: bool,
             memo: dict[tuple, Any]) -> dict[str, Any]:
    """The arrays of one lane: record length, reference, feedforward, noise, start and estimator."""
    trajectory, sens = ln.trajectory, ln.sensors
    n = int(math.ceil((trajectory.duration + ln.hold) / period - 1e-9)) + 1
    key = (id(trajectory), n)
    if key not in memo:
        t = np.arange(n) * period
        ref, refs, ff, ff_prev, held = dev.references(trajectory, t + preview * period, feedforward, rest_friction,
                                                      period)
        memo[key] = (t, ref, refs, ff, ff_prev, held, trajectory)   # the trajectory kept alive: its id stays its own
    t, ref, refs, ff, ff_prev, held, _ = memo[key]
    ff = ff * ln.feedforward_factor
    ff_prev = ff_prev * ln.feedforward_factor
    rng = ln.rng if ln.rng is not None else np.random.default_rng(sens.seed)
    steps, sigma = dev.sensing(sens, trajectory)
    N = dev.sides
    noise = np.zeros((N + 1, n))
    for c in range(N + 1):
        sd = sigma[0] if c < N else sigma[1]
        if sd > 0:
            noise[c] = rng.normal(0.0, sd, n)
    plant = dev.plant(ln.plant)
    s = dev.state_vector(ln.initial_state if ln.initial_state is not None else dev.rest_state(ln.plant, trajectory))
    # held torque: the controller has been holding the start (or the previous move's last command)
    if ln.initial_command is None:
        w0 = ff_prev.copy() if feedforward else held.copy()
    else:
        w0 = np.atleast_1d(np.asarray(ln.initial_command, dtype=float)).copy()
    run = ln.initial_estimate   # the firmware's estimator: continued, or at rest at its first readings
    if run is None:
        q = [quantizer(steps[0] if c < N else steps[1]) for c in range(N + 1)]
        readings = np.array([q[c](s[2 * c] + noise[c, 0]) for c in range(N + 1)])
        run = dev.start_estimate(sens, period, readings, trajectory, steps)
    full = np.concatenate([refs, ff[:, None, :]], axis=1)   # (N, 5, n): θ*, θ̇*, X*, Ẋ*, τ*
    return dict(n=n, t=t, ref=ref, ff=ff, refs=np.ascontiguousarray(full), ff_prev=np.ascontiguousarray(ff_prev),
                w0=np.ascontiguousarray(w0, dtype=float), noise=noise, state=s, run=run, steps=steps, plant=plant)


def track(trajectory: Trajectory, gains: ReferenceGains | ScheduledGains | None = None,
          plant: PlantConfig | None = None, sensors: Sensors | None = None, hold: float = DEFAULT_HOLD,
          period: float = CONTROL_PERIOD, feedforward: bool = True, preview: int = 0,
          band: float | None = None, initial_state: PlantState | None = None,
          delay: int = 1, initial_command: float | None = None, initial_estimate: Any = None,
          rest_friction: bool = False) -> TrackingResult:
    """Track ``trajectory`` in closed loop on the simulated testbed.

    Parameters
    ----------
    trajectory : Trajectory — the plan (any Trajectory, or another device's plan: the pair's
        PairTrajectory; it need not be feasible), tracked on its device (:func:`device_of`)
    gains : ReferenceGains or ScheduledGains, optional — :class:`ReferenceGains` (default) or a
        :class:`~tsa_topp.analysis.testbed.controller.ScheduledGains` (X [m] -> 5 SI gains)
    plant : PlantConfig, optional; sensors : Sensors, optional
    hold : float — time simulated after t_f [s]
    period : float — control period T_s [s]
    feedforward : bool — add the plan's τ* (E17); False is feedback only
    preview : int — read the plan this many samples ahead (0 = plain E17)
    band : float, optional — settling band for the metrics [m] (default of :mod:`tsa_topp.analysis.testbed.metrics`)
    initial_state : PlantState, optional — plant state at t = 0 (default: rest at the start with the
        string at its reference load), e.g. the previous run's ``final_state``
    initial_command : float, optional — the torque held over the first period [N·m] (default: the
        holding torque at the start), e.g. the previous run's ``final_command``
    delay : int — samples of computation delay, 1 (the firmware, default) or 0 (ablation: the
        command acts over the period it was computed in)
    initial_estimate : optional — the firmware's running estimator to continue (the previous run's
        ``final_estimate``); default: the sensors' estimator started at rest at the first readings
    rest_friction : bool — keep the plan's friction terms (τ_c, F_c in the move's direction) in the
        feedforward while the reference is at rest, before t = 0 and from t_f on (the testbed before
        issue 13; ablation). Default False: there τ* is E7 at rest with sgn(θ̇*) = sgn(0) = 0, the
        holding torque — a firmware does not push against friction on a reference that stands still.

    Returns
    -------
    TrackingResult, with ``metrics`` computed by :func:`tsa_topp.analysis.testbed.metrics.tracking_metrics`.

    Raises
    ------
    InvalidParameterError — negative hold, non-positive period, negative preview, delay not 0 or 1.
    tsa_topp.analysis.testbed.plant.SimulationError — the plant left its valid range.
    """
    require_number("hold", hold, 0.0, unit="s")
    dev = device_of(trajectory)
    lane = Lane(trajectory, hold, plant or dev.default_plant(trajectory), sensors or dev.default_sensors(),
                initial_state, initial_command, initial_estimate)
    res = track_lanes([lane], gains=gains, period=period, feedforward=feedforward, preview=preview, band=band,
                      delay=delay, rest_friction=rest_friction)[0]
    if isinstance(res, SimulationError):
        raise res
    return res
