"""Closed-loop tracking on the simulated testbed: slow plans, slack, the bang-bang vs smooth claim, CLI."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.testbed.calibration import chatter, friction_deadband
from tsa_topp.analysis.testbed.controller import ReferenceGains
from tsa_topp.analysis.testbed.metrics import kappa_p, kappa_t, settling_time
from tsa_topp.analysis.testbed.simulate import track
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


def test_slow_plan_tracked_with_small_error_and_no_chatter():
    # docs/testbed.md, facts F2/F3. With the chosen gain reading the payload terms are
    # weak: the error is set by friction against a soft loop, bounded by the friction dead band
    # (its own formula from the parameters and gains), not by the 0.1 mm of the stiff old reading.
    traj = min_jerk_trajectory(reference_transition(), 1.0)       # t_f = 1 s vs t_f* = 0.13 s
    res = track(traj, hold=0.5)
    m = res.metrics
    assert m.max_tracking_error_m < 1e-3                          # < 4 % of the 25 mm stroke
    assert abs(res.X[-1] - 30e-3) < friction_deadband(30e-3)
    assert m.overshoot_pct < 0.5 and m.slack_time_s == 0.0
    assert m.settled and m.settling_time_s < traj.duration + 0.5
    sat, ripple = chatter(res.torque, 50e-3)
    assert sat == 0.0 and ripple < 1e-3                           # RMS sample-to-sample change < 1 mN·m
    # the ablation: the "consistent" reading tracks closer but chatters by encoder counts
    old = track(traj, hold=0.5, gains=ReferenceGains(units="mm-mNm"))
    assert old.metrics.max_tracking_error_m < 0.1e-3
    assert chatter(old.torque, 50e-3)[1] > 10e-3 and chatter(old.torque, 50e-3)[0] > 0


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
    # The published direction, where the simulation shows it (re-measured with the gain reading of
    # docs/testbed.md: bang-bang 30.1 % overshoot, smooth 27.8 %; RMS power 6.8 vs 5.6 W):
    assert s.overshoot_pct < b.overshoot_pct
    assert s.rms_power_W < b.rms_power_W and kappa_p([rb], [rs]) > 1.0
    # Settling is NOT shown: with the soft reference loop stiction holds both payloads ~1 mm above
    # the goal, outside the 0.5 mm band but inside the friction dead band, at rest long before the
    # record ends (a longer record would not settle them), so κ_t is undefined for this pair.
    for r in (rb, rs):
        assert not r.metrics.settled
        assert np.all(r.V[-100:] == 0.0)
        assert abs(r.X[-1] - tr.goal) < friction_deadband(tr.goal)
    assert np.isnan(kappa_t([rb], [rs]))
    # "Higher minimum tension" is NOT shown either: both plans go slack for a moment (the smooth plan
    # rides T_min = 5 N while decelerating, less than the tension error of the compliant string).
    # What the simulation does show on the tension side is much less time slack:
    assert b.tension_min_N == 0.0 and s.tension_min_N == 0.0
    assert s.slack_time_s < 0.5 * b.slack_time_s


def test_kappa_t_over_settled_pairs_only_when_asked():
    res = track(min_jerk_trajectory(reference_transition(), 0.3), hold=0.2)
    a = _with_settling(res, 0.4)
    b = _with_settling(res, 0.2)
    assert kappa_t([a], [b]) == pytest.approx(2.0)
    assert np.isnan(kappa_t([a, a], [b, _unsettled(b)]))
    assert kappa_t([a, a], [b, _unsettled(b)], settled_only=True) == pytest.approx(2.0)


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
    return _with_settling(res, float("nan"))


def _with_settling(res, t):
    """A copy of ``res`` whose metrics say it settled at ``t`` [s] (NaN: never)."""
    import copy
    import dataclasses

    out = copy.copy(res)
    out.metrics = dataclasses.replace(res.metrics, settling_time_s=t, settled=bool(np.isfinite(t)))
    return out


def test_lqr_schedule_against_reference_gains_in_tracking():
    from tsa_topp.analysis.testbed.stability import lqr_schedule

    bang = plan_phase_plane(reference_transition())
    ref = track(bang).metrics
    lqr = track(bang, gains=lqr_schedule()).metrics
    print(f"\nbang-bang 5->30 mm, reference vs LQR: settle {ref.settling_time_s:.3f} / {lqr.settling_time_s:.3f} s, "
          f"overshoot {ref.overshoot_pct:.1f} / {lqr.overshoot_pct:.1f} %, slack {ref.slack_time_s * 1e3:.0f} / "
          f"{lqr.slack_time_s * 1e3:.0f} ms")
    # the soft reference loop leaves the payload held by stiction outside the band; the LQR schedule
    # (stiff by design) settles it, with less overshoot (it slackens the string longer, 70 vs 8 ms)
    assert lqr.settled and not ref.settled
    assert lqr.overshoot_pct < ref.overshoot_pct
    assert lqr.max_tracking_error_m < ref.max_tracking_error_m


def test_sensor_noise_is_off_by_default_and_seeded():
    from tsa_topp.analysis.testbed.controller import Sensors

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


def test_sequence_is_one_continuous_run():
    from tsa_topp.analysis.testbed.simulate import track_sequence
    from tsa_topp import InvalidParameterError

    a, b = Transition(5e-3, 30e-3), Transition(30e-3, 12e-3)
    plans = [min_jerk_trajectory(a, 0.3), min_jerk_trajectory(b, 0.3)]
    r1, r2 = track_sequence(plans, holds=0.3)
    end = r1.final_state
    assert abs(end.X - 30e-3) > 36e-6                   # the first move ends off target (stiction) ...
    assert (r2.X[0], r2.theta[0], r2.V[0]) == (end.X, end.theta, end.V)   # ... and the second starts there
    assert r2.torque[0] == pytest.approx(np.clip(r1.command[-1], -50e-3, 50e-3))
    fresh = track(plans[1], hold=0.3)                   # from rest exactly at 30 mm: a different run
    assert np.max(np.abs(fresh.X - r2.X)) > 36e-6
    with pytest.raises(InvalidParameterError, match="starts at"):
        track_sequence([plans[0], plans[0]])
    with pytest.raises(InvalidParameterError, match="holds"):
        track_sequence(plans, holds=[0.1])
