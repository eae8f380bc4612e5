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
from typing import Any, Callable, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, Trajectory, model
from tsa_topp.checks import require_number

from .controller import CONTROL_PERIOD, ReferenceGains, Sensors
from .metrics import tracking_metrics
from .plant import Plant, PlantConfig, PlantState
from .result import TrackingResult

__all__ = ["TrackingResult", "track", "track_sequence", "sequence_holds", "DEFAULT_HOLD"]

DEFAULT_HOLD = 1.0  # s after the plan ends: 5 -> 30 mm runs are at rest by ~0.3 s (docs/testbed.md)


def _quantizer(step: float) -> Callable[[float], float]:
    if step <= 0:
        return lambda x: x
    return lambda x: math.floor(x / step) * step


def track(trajectory: Trajectory, gains: Callable[[float], Sequence[float]] | None = None,
          plant: PlantConfig | None = None, sensors: Sensors | None = None, hold: float = DEFAULT_HOLD,
          period: float = CONTROL_PERIOD, feedforward: bool = True, preview: int = 0,
          band: float | None = None, initial_state: PlantState | None = None,
          delay: int = 1, initial_command: float | None = None, initial_estimate: Any = None,
          rest_friction: bool = False) -> TrackingResult:
    """Track ``trajectory`` in closed loop on the simulated testbed.

    Parameters
    ----------
    trajectory : Trajectory — the plan (any Trajectory; it need not be feasible)
    gains : callable X [m] -> 5 SI gains, optional — :class:`ReferenceGains` (default) or a
        :class:`~tsa_topp.analysis.testbed.controller.ScheduledGains`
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
    require_number("period", period, 0.0, strict=True, unit="s")
    require_number("preview", preview, 0.0, unit="samples")
    if delay not in (0, 1):
        raise InvalidParameterError(f"delay = {delay!r} samples; supported: 0, 1")
    tr = trajectory.transition
    cfg = plant or PlantConfig(params=tr.params)
    sens = sensors or Sensors()
    law = gains or ReferenceGains(params=tr.params)
    pl = Plant(cfg)
    n = int(math.ceil((trajectory.duration + hold) / period - 1e-9)) + 1
    t = np.arange(n) * period
    ref = trajectory.evaluate(t + preview * period)
    rest = trajectory.evaluate(np.array([-period]))
    ff = ref.torque.copy() if feedforward else np.zeros(n)
    ff_prev = float(rest.torque[0]) if feedforward else 0.0
    if feedforward and not rest_friction:   # E7 on a reference at rest: sgn(θ̇*) = 0, no friction term
        ff[t + preview * period >= trajectory.duration] = float(model.motor_torque(tr.params, tr.goal, 0.0, 0.0, 0.0))
        ff_prev = float(model.motor_torque(tr.params, tr.start, 0.0, 0.0, 0.0))

    qth, qx = _quantizer(sens.theta_step), _quantizer(sens.linear_resolution)
    rng = np.random.default_rng(sens.seed)
    nth = rng.normal(0.0, sens.noise_theta, n) if sens.noise_theta > 0 else np.zeros(n)
    nx = rng.normal(0.0, sens.noise_X, n) if sens.noise_X > 0 else np.zeros(n)

    s = initial_state.copy() if initial_state is not None else pl.rest_state(tr.start)
    rows = np.empty((n, 16))
    # held torque: the controller has been holding the start (or the previous move's last command)
    w = (ff_prev if feedforward else float(rest.torque[0])) if initial_command is None else float(initial_command)
    est = initial_estimate   # the firmware's estimator: continued, or at rest at its first readings
    if est is None:
        est = sens.estimator.start(period, qth(s.theta + nth[0]), qx(s.X + nx[0]), tr.params, sens.steps)
    correct, predict = est.correct, est.predict
    Xr, Vr, THr, OMr = ref.X.tolist(), ref.Xd.tolist(), ref.theta.tolist(), ref.theta_dot.tolist()
    ffl = ff.tolist()
    t0 = time.perf_counter()
    for k in range(n):
        th_m = qth(s.theta + nth[k])
        x_m = qx(s.X + nx[k])
        th_est, om_est, x_est, v_est = correct(th_m, x_m)
        g = law(x_est)
        v = (ffl[k] + g[0] * (THr[k] - th_est) + g[1] * (OMr[k] - om_est) + g[2] * (Xr[k] - x_est)
             + g[3] * (Vr[k] - v_est) + g[4] * (ff_prev - w))
        row = rows[k]
        row[0], row[1], row[2], row[3] = s.X, s.V, s.theta, s.omega
        row[4], row[5], row[6], row[7], row[8] = x_m, th_m, v_est, om_est, v
        row[14], row[15] = x_est, th_est
        if delay == 0:
            w = v
        predict(w)            # the estimator's model sees the torque applied over this period
        st = pl.step(s, w, period)
        row[9], row[10], row[11], row[12] = st.torque, st.tension_min, st.tension_max, st.slack_time
        row[13] = st.tension_start
        w, ff_prev = v, ffl[k]
    wall = time.perf_counter() - t0
    c = rows.T
    res = TrackingResult(
        t=t, X=c[0], V=c[1], theta=c[2], omega=c[3], X_meas=c[4], theta_meas=c[5], V_est=c[6],
        omega_est=c[7], X_est=c[14], theta_est=c[15], X_ref=ref.X, V_ref=ref.Xd, theta_ref=ref.theta,
        omega_ref=ref.theta_dot,
        torque_ff=ff, command=c[8], torque=c[9], tension=c[13], tension_min=c[10], tension_max=c[11],
        slack_time=c[12], trajectory=trajectory, plant=cfg, sensors=sens,
        gains=getattr(law, "label", None) or repr(law), wall_time_s=wall,
    )
    res.final_state = s.copy()
    res.final_command = float(rows[-1, 8])
    res.final_estimate = est
    res.metrics = tracking_metrics(res, band=band)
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
