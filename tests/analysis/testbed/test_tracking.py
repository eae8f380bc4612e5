"""Closed-loop tracking on the simulated testbed: slow plans, slack, the bang-bang vs smooth claim, CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.testbed.controller import Sensors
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
    print(f"\nsmooth plan: {smooth.info.get('method')}  (bang-bang vs smooth, default rig)")
    for k in ("planned_tf_s", "settling_time_s", "overshoot_pct", "tension_min_N", "tension_max_N",
              "torque_min_Nm", "torque_max_Nm", "rms_power_W", "energy_J", "slack_time_s"):
        print(f"  {k:16s} {getattr(b, k):10.4g} {getattr(s, k):10.4g}")
    # on the default rig both settle (F4), so E18 is defined for the pair
    assert b.settled and s.settled
    assert math.isfinite(kappa_t([rb], [rs]))
    # what the simulation shows on this move (re-measured, docs/testbed.md §6): the smooth plan
    # overshoots much less, goes slack less, uses less energy and settles sooner
    assert s.overshoot_pct < 0.5 * b.overshoot_pct
    assert s.slack_time_s < b.slack_time_s
    assert s.rms_power_W < b.rms_power_W and kappa_p([rb], [rs]) > 1.0
    assert s.settling_time_s < b.settling_time_s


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


@pytest.mark.parametrize("method", ["ocp-jerk", "phase-plane"])
def test_cli_track_json_settles_on_the_default_rig(capsys, method):
    assert main(["track", "--from", "5", "--to", "30", "--method", method, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("settling_time_s", "overshoot_pct", "tension_min_N", "tension_max_N", "torque_min_Nm",
                "torque_max_Nm", "rms_power_W", "slack_time_s", "duration_s", "method", "feasible", "estimator", "rig"):
        assert key in rec
    assert rec["method"] == method and rec["estimator"] == Sensors().estimator.label
    # the default rig settles the longest move of the sequence, bang-bang and smooth alike
    assert rec["settling_time_s"] is not None and 0.0 < rec["settling_time_s"] < rec["duration_s"] + 1.0
    assert abs(rec["max_tracking_error_m"]) > 0 and rec["band_m"] == pytest.approx(0.5e-3)
    # every tracked number is the median over the draws, its spread beside it
    assert rec["realizations"] == 16 and rec["seed"] == 0 and rec["settled_draws"] == 16 and rec["settled"]
    for key in ("settling_time_s", "overshoot_pct", "tension_min_N", "rms_power_W", "slack_time_s"):
        lo, hi = rec["spread"][key]
        assert lo <= rec[key] <= hi


def test_cli_track_medians_are_those_of_the_draws(capsys):
    from tsa_topp.analysis.testbed.draws import Draws, track_draws
    from tsa_topp.analysis.testbed.facts import Rig

    assert main(["track", "--from", "5", "--to", "30", "--method", "phase-plane", "--json",
                 "--realizations", "5", "--seed", "7"]) == 0
    rec = json.loads(capsys.readouterr().out)
    runs = track_draws(plan_phase_plane(reference_transition()), Draws(5, seed=7), **Rig().options())
    over = sorted(r.metrics.overshoot_pct for r in runs)
    assert rec["realizations"] == 5 and rec["overshoot_pct"] == pytest.approx(over[2], rel=1e-12)   # the middle of 5
    assert rec["spread"]["overshoot_pct"][0] == pytest.approx(over[0] + 0.2 * (over[1] - over[0]), rel=1e-12)
    assert len(set(over)) == 5                                  # the draws differ
    for bad in (["--realizations", "0"], ["--seed", "-1"]):
        assert main(["track", "--from", "5", "--to", "30", *bad]) == 2
        assert capsys.readouterr().err.startswith(f"tsa-topp: error: {bad[0]}")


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
    # both controllers settle the move on the default rig; the schedule is a different loop
    assert lqr.settled and ref.settled
    assert lqr.overshoot_pct != pytest.approx(ref.overshoot_pct, rel=0.05)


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


def _chain(plans, holds, **options):
    """One nominal draw of a chained run (what a plain sequence is)."""
    from tsa_topp.analysis.testbed.draws import Draws, chain_holds, track_chains

    return track_chains({"seq": plans}, {"seq": chain_holds(plans, holds)}, Draws.nominal(), **options)["seq"][0]


def test_sequence_is_one_continuous_run():
    from tsa_topp import InvalidParameterError

    a, b = Transition(5e-3, 30e-3), Transition(30e-3, 12e-3)
    plans = [min_jerk_trajectory(a, 0.3), min_jerk_trajectory(b, 0.3)]
    r1, r2 = _chain(plans, holds=0.3)
    end = r1.final_state
    gap = abs(end.X - 30e-3)
    assert gap > 1e-6                                    # the first move ends where friction holds it ...
    assert (r2.X[0], r2.theta[0], r2.V[0]) == (end.X, end.theta, end.V)   # ... and the second starts there
    assert r2.torque[0] == pytest.approx(np.clip(r1.command[-1], -50e-3, 50e-3))
    fresh = track(plans[1], hold=0.3)                   # from rest exactly at 30 mm: a different run
    # (the default rig holds 5 → 30 mm a few µm off: the runs differ by at least that start offset)
    assert np.max(np.abs(fresh.X - r2.X)) >= 0.99 * gap
    with pytest.raises(InvalidParameterError, match="trajectory 2 starts at 5 mm but trajectory 1 ends at 30 mm"):
        _chain([plans[0], plans[0]], holds=0.3)
    with pytest.raises(InvalidParameterError, match="holds"):
        _chain(plans, holds=[0.1])
