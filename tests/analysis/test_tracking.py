"""Closed-loop tracking on the simulated testbed: slow plans, slack, the bang-bang vs smooth claim, CLI."""
from __future__ import annotations

import json

import numpy as np
import pytest

from analysis import registry
from analysis.cli import main
from analysis.metrics import kappa_p, kappa_t, settling_time
from analysis.simulate import track
from tests.problems import min_jerk_trajectory, reference_transition
from tsa_topp import Transition, plan_phase_plane, verify

#: Smooth planners in order of preference: bounded jerk first (torque continuous from rest to rest).
SMOOTH_PREFERENCE = ("ocp-jerk", "ruckig")


def smoothest_plan(transition):
    """The smoothest registered plan; a feasible slowed minimum-jerk quintic only if none is registered."""
    for name in SMOOTH_PREFERENCE + tuple(n for n, s in registry.PLANNERS.items() if s.smooth):
        if name in registry.PLANNERS and registry.PLANNERS[name].smooth:
            return registry.plan(transition, name)
    d = 0.2
    while not verify(min_jerk_trajectory(transition, d)).feasible:
        d *= 1.05
    return min_jerk_trajectory(transition, d)


def test_slow_plan_tracked_with_small_error():
    res = track(min_jerk_trajectory(reference_transition(), 1.0))   # t_f = 1 s vs t_f* = 0.13 s
    m = res.metrics
    assert m.max_tracking_error_m < 0.1e-3                          # < 0.1 mm over a 25 mm stroke
    assert m.overshoot_pct < 0.5 and m.slack_time_s == 0.0
    assert m.settled and m.settling_time_s < 1.1


def test_negative_tension_plan_goes_slack_without_nan():
    # 30 -> 5 mm in 40 ms asks for ~90 m/s² downwards: the string would have to push.
    traj = min_jerk_trajectory(Transition(30e-3, 5e-3), 0.04)
    assert np.min(traj.dense(2000).tension) < 0
    res = track(traj)
    assert res.metrics.slack_time_s > 5e-3
    assert res.metrics.tension_min_N == 0.0
    iv = res.slack_intervals()
    assert iv and sum(b - a for a, b in iv) >= res.metrics.slack_time_s - 1e-12
    for arr in (res.X, res.V, res.theta, res.omega, res.tension, res.torque):
        assert np.all(np.isfinite(arr))


def test_bang_bang_vs_smoothest_plan_on_the_reference_move():
    tr = reference_transition()
    bang = plan_phase_plane(tr)
    smooth = smoothest_plan(tr)
    horizon = max(bang.duration, smooth.duration) + 1.0             # RMS power over a common record
    rb = track(bang, hold=horizon - bang.duration)
    rs = track(smooth, hold=horizon - smooth.duration)
    b, s = rb.metrics, rs.metrics
    print(f"\nsmooth plan: {smooth.info.get('method')}  (bang-bang vs smooth)")
    for k in ("planned_tf_s", "settling_time_s", "overshoot_pct", "tension_min_N", "tension_max_N",
              "torque_min_Nm", "torque_max_Nm", "rms_power_W", "energy_J", "slack_time_s"):
        print(f"  {k:16s} {getattr(b, k):10.4g} {getattr(s, k):10.4g}")
    # The published direction, where the simulation shows it:
    assert s.overshoot_pct < 0.5 * b.overshoot_pct
    assert s.rms_power_W < b.rms_power_W
    assert s.settled and b.settled and s.settling_time_s < b.settling_time_s
    assert kappa_t([rb], [rs]) > 1.0 and kappa_p([rb], [rs]) > 1.0
    assert np.isnan(kappa_t([rb, rb], [rs, _unsettled(rs)]))
    assert kappa_t([rb, rb], [rs, _unsettled(rs)], settled_only=True) == pytest.approx(kappa_t([rb], [rs]))
    # "Higher minimum tension" is NOT shown: both plans go slack in this plant (the smooth plan
    # rides T_min = 5 N while decelerating, less than the tension error of the compliant string).
    # What the simulation does show on the tension side is much less time slack:
    assert b.tension_min_N == 0.0 and s.tension_min_N == 0.0
    assert s.slack_time_s < 0.5 * b.slack_time_s


def test_settling_time_definition():
    t = np.arange(6) * 1e-3
    assert settling_time(t, np.array([0.0, 2.0, 0.5, 1.02, 0.99, 1.0]), 1.0, 0.05) == pytest.approx(3e-3)
    assert np.isnan(settling_time(t, np.array([0.0, 1.0, 1.0, 1.0, 1.0, 2.0]), 1.0, 0.05))


def test_cli_track_json(capsys):
    assert main(["track", "--from", "5", "--to", "20", "--method", "phase-plane", "--json",
                 "--hold", "0.3"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("settling_time_s", "overshoot_pct", "tension_min_N", "tension_max_N", "torque_min_Nm",
                "torque_max_Nm", "rms_power_W", "slack_time_s", "duration_s", "method", "feasible"):
        assert key in rec
    assert rec["method"] == "phase-plane" and rec["torque_max_Nm"] <= 50e-3 + 1e-12


def _unsettled(res):
    """A copy of ``res`` whose metrics say it never settled."""
    import copy
    import dataclasses

    out = copy.copy(res)
    out.metrics = dataclasses.replace(res.metrics, settling_time_s=float("nan"), settled=False)
    return out


def test_lqr_schedule_against_reference_gains_in_tracking():
    from analysis.stability import lqr_schedule

    bang = plan_phase_plane(reference_transition())
    ref = track(bang).metrics
    lqr = track(bang, gains=lqr_schedule()).metrics
    print(f"\nbang-bang 5->30 mm, reference vs LQR: settle {ref.settling_time_s:.3f} / {lqr.settling_time_s:.3f} s, "
          f"overshoot {ref.overshoot_pct:.1f} / {lqr.overshoot_pct:.1f} %, slack {ref.slack_time_s * 1e3:.0f} / "
          f"{lqr.slack_time_s * 1e3:.0f} ms")
    assert lqr.settled and ref.settled
    assert lqr.settling_time_s < 0.5 * ref.settling_time_s     # faster dominant mode (~25 vs ~6 rad/s at 30 mm)
    assert lqr.slack_time_s < ref.slack_time_s


def test_sensor_noise_is_off_by_default_and_seeded():
    from analysis.controller import Sensors

    traj = min_jerk_trajectory(reference_transition(), 0.3)
    a = track(traj, hold=0.1)
    assert np.all(a.X_meas == np.floor(a.X / 18e-6) * 18e-6)     # pure quantization, no noise
    noisy = Sensors(noise_X=5e-6, noise_theta=1e-3, seed=7)
    b, c = track(traj, sensors=noisy, hold=0.1), track(traj, sensors=noisy, hold=0.1)
    d = track(traj, sensors=Sensors(noise_X=5e-6, noise_theta=1e-3, seed=8), hold=0.1)
    assert np.array_equal(b.X, c.X) and not np.array_equal(b.X, d.X)


def test_delay_is_switchable_and_validated():
    from tsa_topp import InvalidParameterError

    traj = min_jerk_trajectory(reference_transition(), 0.3)
    a, b = track(traj, hold=0.1), track(traj, hold=0.1, delay=0)
    assert np.array_equal(a.torque[1:], np.clip(a.command[:-1], -50e-3, 50e-3))   # one sample late
    assert np.array_equal(b.torque, np.clip(b.command, -50e-3, 50e-3))
    with pytest.raises(InvalidParameterError, match="delay"):
        track(traj, delay=2)
