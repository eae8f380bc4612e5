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
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, Trajectory, model
from tsa_topp.checks import require_number

from . import loop, physics
from .controller import CONTROL_PERIOD, UNIT_READINGS, ReferenceGains, ScheduledGains, Sensors
from .metrics import settling_band, tracking_metrics
from .plant import Plant, PlantConfig, PlantState, SimulationError
from .result import TrackingResult

__all__ = ["TrackingResult", "Lane", "track", "track_lanes", "quantizer", "track_sequence", "sequence_holds", "DEFAULT_HOLD"]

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
    trajectory : Trajectory; hold : float — time simulated after t_f [s]
    plant : PlantConfig; sensors : Sensors — noise levels; the estimator must be the batch's
    initial_state, initial_command, initial_estimate — as :func:`track` (None: its defaults)
    rng : numpy Generator, optional — draws the sensor noise (default: one seeded by ``sensors.seed``)
    gain_factor, feedforward_factor : float — factors on every feedback gain and on τ* (a
        realization's last-bit perturbation; 1 = none)
    """

    trajectory: Trajectory
    hold: float
    plant: PlantConfig
    sensors: Sensors
    initial_state: PlantState | None = None
    initial_command: float | None = None
    initial_estimate: Any = None
    rng: Any = None
    gain_factor: float = 1.0
    feedforward_factor: float = 1.0


def _gain_tables(law: Any) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's form of a gain law: (kind, gc (8,), gxs, gK)."""
    if isinstance(law, ReferenceGains):
        fpx, fdx, fpt, fdt = UNIT_READINGS[law.units]
        sc, p = law.scale, law.params
        gc = np.array([sc * fpt * law.P_theta, sc * fdt * law.D_theta, sc * fpx, law.P_X, sc * fdx, law.D_X,
                       p.length, p.radius])
        return loop.REFERENCE_GAINS, gc, np.zeros(2), np.zeros((2, 5))
    if isinstance(law, ScheduledGains):
        return loop.TABLE_GAINS, np.zeros(8), np.asarray(law.X_grid, dtype=float), np.asarray(law.K, dtype=float)
    raise InvalidParameterError(f"gains must be ReferenceGains or ScheduledGains, got {type(law).__name__}")


def track_lanes(lanes: Sequence[Lane], gains: ReferenceGains | ScheduledGains | None = None,
                period: float = CONTROL_PERIOD, feedforward: bool = True, preview: int = 0,
                band: float | None = None, delay: int = 1, rest_friction: bool = False
                ) -> list[TrackingResult | SimulationError]:
    """Track several runs side by side in the compiled loop (:mod:`.loop`).

    Every lane is a run of :func:`track` (its options, shared by all lanes, are this function's);
    lanes share the gains and the estimator (kind and design), and lanes of equal record length
    run in one call of the kernel. Returns one TrackingResult per lane, or the SimulationError of a
    lane whose plant left its valid range (the others are unaffected).
    """
    require_number("period", period, 0.0, strict=True, unit="s")
    require_number("preview", preview, 0.0, unit="samples")
    if delay not in (0, 1):
        raise InvalidParameterError(f"delay = {delay!r} samples; supported: 0, 1")
    if not lanes:
        return []
    for ln in lanes:
        require_number("hold", ln.hold, 0.0, unit="s")
    law = gains or ReferenceGains(params=lanes[0].trajectory.transition.params)
    gain_kind, gc, gxs, gK = _gain_tables(law)
    label = getattr(law, "label", None) or repr(law)
    memo: dict[tuple, Any] = {}   # lanes of one plan share its evaluation
    prepared = [_prepare(ln, period, feedforward, preview, rest_friction, memo) for ln in lanes]
    kinds = {p["run"].kind for p in prepared}
    if len(kinds) != 1:
        raise InvalidParameterError("lanes of one batch must share the estimator")
    out: list[TrackingResult | SimulationError | None] = [None] * len(lanes)
    by_n: dict[int, list[int]] = {}
    for i, p in enumerate(prepared):
        by_n.setdefault(p["n"], []).append(i)
    for n, idx in by_n.items():
        group = [prepared[i] for i in idx]
        first = group[0]["run"]
        for p in group[1:]:
            if not _same_tables(first, p["run"]):
                raise InvalidParameterError("lanes of one batch must share the estimator's design")
        m = len(group)
        refs = np.stack([p["refs"] for p in group])
        noise = np.stack([p["noise"] for p in group])
        pcs = np.stack([physics.constants(lanes[i].plant) for i in idx])
        state = np.array([[p["state"].theta, p["state"].omega, p["state"].X, p["state"].V] for p in group])
        est = np.stack([p["run"].state for p in group])
        ff_prev0 = np.array([p["ff_prev"] for p in group])
        w0 = np.array([p["w0"] for p in group])
        gfac = np.array([lanes[i].gain_factor for i in idx], dtype=float)
        rows = np.zeros((m, n, 16))
        cmd = np.zeros(m)
        status = np.zeros(m, dtype=np.int64)
        substeps = {lanes[i].plant.substeps for i in idx}
        if len(substeps) != 1:
            raise InvalidParameterError("lanes of one batch must share PlantConfig.substeps")
        if first.kind == loop.KALMAN:
            xs, Mt, Gt, nk, half, pcd = first.tables
            FA, FB, FC, FD = np.zeros((1, 1)), np.zeros(1), np.zeros(1), 0.0
        else:
            xs, Mt, Gt, nk, half, pcd = np.zeros(2), np.zeros((2, 1, 2)), np.zeros((2, 1, 4)), 0, np.zeros(2), \
                np.zeros(physics.PC.SIZE)
            FA, FB, FC, FD = first.tables
        qth, qx = group[0]["steps"]
        t0 = time.perf_counter()
        loop.run(float(period), int(delay), refs, ff_prev0, w0, noise, float(qth), float(qx), pcs, int(substeps.pop()),
                 state, int(first.kind), est, xs, Mt, Gt, int(nk), half, pcd, FA, FB, FC, float(FD),
                 int(gain_kind), gc, gxs, gK, gfac, rows, cmd, status)
        wall = (time.perf_counter() - t0) / m
        for j, i in enumerate(idx):
            p, ln = group[j], lanes[i]
            if status[j] != 0:
                out[i] = SimulationError(f"the simulated plant stopped: {loop.STATUS[int(status[j])]}")
                continue
            p["run"].state[:] = est[j]
            out[i] = _result(ln, p, rows[j], state[j], float(cmd[j]), law, label, wall, band)
    return out  # type: ignore[return-value]


def _same_tables(a: Any, b: Any) -> bool:
    if a is b:
        return True
    if a.kind == loop.KALMAN:
        return a.design is b.design and np.array_equal(a.tables[4], b.tables[4])
    return all(np.array_equal(x, y) for x, y in zip(a.tables, b.tables))


def _prepare(ln: Lane, period: float, feedforward: bool, preview: int, rest_friction: bool,
             memo: dict[tuple, Any]) -> dict[str, Any]:
    """The arrays of one lane: record length, reference, feedforward, noise, start and estimator."""
    trajectory, sens = ln.trajectory, ln.sensors
    tr = trajectory.transition
    n = int(math.ceil((trajectory.duration + ln.hold) / period - 1e-9)) + 1
    key = (id(trajectory), n)
    if key not in memo:
        t = np.arange(n) * period
        ref = trajectory.evaluate(t + preview * period)
        rest = trajectory.evaluate(np.array([-period]))
        ff = ref.torque.copy() if feedforward else np.zeros(n)
        ff_prev = float(rest.torque[0]) if feedforward else 0.0
        if feedforward and not rest_friction:   # E7 on a reference at rest: sgn(θ̇*) = 0, no friction term
            ff[t + preview * period >= trajectory.duration] = float(model.motor_torque(tr.params, tr.goal, 0.0, 0.0, 0.0))
            ff_prev = float(model.motor_torque(tr.params, tr.start, 0.0, 0.0, 0.0))
        memo[key] = (t, ref, rest, ff, ff_prev, trajectory)   # the trajectory kept alive: its id stays its own
    t, ref, rest, ff, ff_prev, _ = memo[key]
    ff = ff * ln.feedforward_factor
    ff_prev *= ln.feedforward_factor
    rng = ln.rng if ln.rng is not None else np.random.default_rng(sens.seed)
    nth = rng.normal(0.0, sens.noise_theta, n) if sens.noise_theta > 0 else np.zeros(n)
    nx = rng.normal(0.0, sens.noise_X, n) if sens.noise_X > 0 else np.zeros(n)
    qth, qx = quantizer(sens.theta_step), quantizer(sens.linear_resolution)
    s = ln.initial_state.copy() if ln.initial_state is not None else Plant(ln.plant).rest_state(tr.start)
    # held torque: the controller has been holding the start (or the previous move's last command)
    w0 = (ff_prev if feedforward else float(rest.torque[0])) if ln.initial_command is None else float(ln.initial_command)
    run = ln.initial_estimate   # the firmware's estimator: continued, or at rest at its first readings
    if run is None:
        run = sens.estimator.start(period, qth(s.theta + nth[0]), qx(s.X + nx[0]), tr.params, sens.steps)
    refs = np.stack([ref.theta, ref.theta_dot, ref.X, ref.Xd, ff])
    return dict(n=n, t=t, ref=ref, ff=ff, refs=np.ascontiguousarray(refs), ff_prev=ff_prev, w0=w0,
                noise=np.ascontiguousarray(np.stack([nth, nx])), state=s, run=run, steps=sens.steps)


def _result(ln: Lane, p: dict[str, Any], rows: np.ndarray, state: np.ndarray, command: float, law: Any,
            label: str, wall: float, band: float | None) -> TrackingResult:
    c, ref, R = rows.T, p["ref"], loop.ROW
    res = TrackingResult(
        t=p["t"], X=c[R["X"]], V=c[R["V"]], theta=c[R["theta"]], omega=c[R["omega"]], X_meas=c[R["X_meas"]],
        theta_meas=c[R["theta_meas"]], V_est=c[R["V_est"]], omega_est=c[R["omega_est"]], X_est=c[R["X_est"]],
        theta_est=c[R["theta_est"]], X_ref=ref.X, V_ref=ref.Xd, theta_ref=ref.theta, omega_ref=ref.theta_dot,
        torque_ff=p["ff"], command=c[R["command"]], torque=c[R["torque"]], tension=c[R["tension"]],
        tension_min=c[R["tension_min"]], tension_max=c[R["tension_max"]], slack_time=c[R["slack_time"]],
        trajectory=ln.trajectory, plant=ln.plant, sensors=ln.sensors, gains=label, wall_time_s=wall,
    )
    res.final_state = PlantState(*(float(v) for v in state))
    res.final_command = command
    res.final_estimate = p["run"]
    res.settling_band = settling_band(ln.trajectory.transition)
    res.metrics = tracking_metrics(res, band=band)
    return res


def track(trajectory: Trajectory, gains: ReferenceGains | ScheduledGains | None = None,
          plant: PlantConfig | None = None, sensors: Sensors | None = None, hold: float = DEFAULT_HOLD,
          period: float = CONTROL_PERIOD, feedforward: bool = True, preview: int = 0,
          band: float | None = None, initial_state: PlantState | None = None,
          delay: int = 1, initial_command: float | None = None, initial_estimate: Any = None,
          rest_friction: bool = False) -> TrackingResult:
    """Track ``trajectory`` in closed loop on the simulated testbed.

    Parameters
    ----------
    trajectory : Trajectory — the plan (any Trajectory; it need not be feasible)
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
    tr = trajectory.transition
    lane = Lane(trajectory, hold, plant or PlantConfig(params=tr.params), sensors or Sensors(),
                initial_state, initial_command, initial_estimate)
    res = track_lanes([lane], gains=gains, period=period, feedforward=feedforward, preview=preview, band=band,
                      delay=delay, rest_friction=rest_friction)[0]
    if isinstance(res, SimulationError):
        raise res
    return res


def sequence_holds(who: str, trajs: Sequence[Any], holds: float | Sequence[float]) -> list[float]:
    """The hold after each plan of a chained run [s] (one value for all, or one per plan).

    Raises InvalidParameterError for an empty sequence or a ``holds`` of the wrong length."""
    if not trajs:
        raise InvalidParameterError(f"{who} needs at least one trajectory")
    hs = [float(holds)] * len(trajs) if np.ndim(holds) == 0 else [float(h) for h in holds]
    if len(hs) != len(trajs):
        raise InvalidParameterError(f"holds has {len(hs)} values for {len(trajs)} trajectories")
    return hs


def track_sequence(trajectories: Sequence[Trajectory], holds: float | Sequence[float] = DEFAULT_HOLD,
                   initial_state: PlantState | None = None, **options: Any) -> list[TrackingResult]:
    """Track a chain of plans as one continuous run of the testbed.

    Move i + 1 starts from move i's ``final_state``, with its last command held and the firmware's
    estimator running on, so nothing is reset between moves: an overshoot, a stretched string or a
    payload held off target by stiction is where the next move begins.

    Parameters
    ----------
    trajectories : sequence of Trajectory — each should start where the previous one ends
    holds : float or sequence of float — time simulated after each plan [s] (one value for all, or
        one per plan)
    initial_state : PlantState, optional — plant state at the start of the first move
    **options — passed to every :func:`track` call (gains, plant, sensors, period, band, …)

    Returns
    -------
    list of TrackingResult — one per plan, each with its own time axis from 0 and its own metrics

    Raises
    ------
    InvalidParameterError — an empty sequence, a ``holds`` of the wrong length, or a plan that does
        not start where the previous one ends (more than 1 µm apart).
    """
    trajs = list(trajectories)
    hs = sequence_holds("track_sequence", trajs, holds)
    for i in range(1, len(trajs)):
        a, b = trajs[i - 1].transition.goal, trajs[i].transition.start
        if abs(a - b) > 1e-6:
            raise InvalidParameterError(
                f"trajectory {i + 1} starts at {b * 1e3:g} mm but trajectory {i} ends at {a * 1e3:g} mm")
    out: list[TrackingResult] = []
    state, command, estimate = initial_state, None, None
    for traj, h in zip(trajs, hs):
        res = track(traj, hold=h, initial_state=state, initial_command=command, initial_estimate=estimate,
                    **options)
        out.append(res)
        state, command, estimate = res.final_state, res.final_command, res.final_estimate
    return out
