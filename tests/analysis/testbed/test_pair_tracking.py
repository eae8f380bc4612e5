"""The pair tracked in closed loop: a smooth plan stays near its reference, κ_P is well defined."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp import InvalidParameterError
from tsa_topp.analysis import registry
from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp.analysis.testbed.metrics import kappa_p, kappa_t
from tsa_topp.analysis.testbed.draws import track_pair_sequence
from tsa_topp.analysis.testbed.pair_simulate import PairSensors, track_pair
from tests.problems import reference_pair_transitions

pytestmark = pytest.mark.xdist_group("pair-tracking")


@pytest.fixture(scope="module")
def plans():
    """Both reference moves, bang-bang (phase plane, coarse grid) and smooth (ocp-jerk, coarse N): a few s."""
    trs = reference_pair_transitions()
    return {"bang": [registry.plan_pair(t, "phase-plane", gridpoints=250) for t in trs],
            "smooth": [registry.plan_pair(t, "ocp-jerk", intervals=40) for t in trs]}


@pytest.fixture(scope="module")
def runs(plans):
    return {k: track_pair_sequence(v, holds=0.4) for k, v in plans.items()}


def test_smooth_plan_stays_near_its_reference(runs):
    """ocp-jerk −45° → +45°: tracked within 2° of the plan, no slack, settles soon after t_f."""
    m = runs["smooth"][0].metrics
    assert m.settled and m.settling_time_s < 2.0 * m.planned_tf_s
    assert math.degrees(m.max_tracking_error_rad) < 2.0
    assert m.overshoot_pct < 1.0
    assert m.slack_time_1_s == 0.0 and m.slack_time_2_s == 0.0


def test_metrics_from_the_record(runs):
    """Energy, slack and tension extremes are what the record holds (recomputed here from the arrays)."""
    r = runs["bang"][0]
    dt = r.t[1] - r.t[0]
    e = [float(np.sum(np.abs(r.torque[:, i] * r.omega[:, i])) * dt) for i in (0, 1)]
    m = r.metrics
    assert m.energy_1_J == pytest.approx(e[0]) and m.energy_2_J == pytest.approx(e[1])
    assert m.energy_J == pytest.approx(sum(e))
    assert m.slack_time_2_s == pytest.approx(float(np.sum(r.slack_time[:, 1])))
    assert m.tension_min_1_N <= float(np.min(r.tension[:, 0])) + 1e-12
    assert m.overshoot_pct == pytest.approx(100 * max(0.0, np.max(r.q - r.trajectory.transition.goal))
                                            / abs(r.trajectory.transition.delta))


def test_kappa_p_well_defined(runs):
    """κ_P (E19) over the reference moves is a finite positive ratio; a plan against itself gives 1."""
    k = kappa_p(runs["bang"], runs["smooth"])
    assert math.isfinite(k) and k > 0
    assert kappa_p(runs["smooth"], runs["smooth"]) == 1.0
    assert kappa_t(runs["smooth"], runs["smooth"]) == 1.0


def test_the_estimate_follows_the_joint(runs):
    """The pair's Kalman estimate of the joint (X_i through E20) stays within 0.1 mm of the truth."""
    r = runs["bang"][0]
    pp = r.trajectory.transition.params
    X1 = pp.rest_contraction + pp.pulley_radius * r.q
    assert float(np.max(np.abs(r.X_est[:, 0] - X1))) < 1e-4
    np.testing.assert_allclose(r.X_est[:, 0] + r.X_est[:, 1], 2 * pp.rest_contraction, atol=1e-12)


def test_bad_inputs_are_typed(plans):
    with pytest.raises(InvalidParameterError, match="KalmanEstimator"):
        PairSensors(estimator=VelocityEstimator())
    with pytest.raises(InvalidParameterError, match="hold"):
        track_pair(plans["bang"][0], hold=-1.0)
    with pytest.raises(InvalidParameterError, match="starts at"):
        track_pair_sequence([plans["bang"][0], plans["bang"][0]])


def test_cli_track_pair_json(capsys):
    """``tsa-topp track --device pair --json``: the single device's keys where they apply, per-side ones,
    and the numbers of the library's own run of the same move."""
    import json

    from tsa_topp.analysis.cli.main import main

    argv = ["track", "--device", "pair", "--from-deg", "-45", "--to-deg", "45", "--gridpoints", "250",
            "--hold", "0.4", "--json"]
    assert main(argv) == 0
    rec = json.loads(capsys.readouterr().out)
    for k in ("method", "duration_s", "plan_time_s", "feasible", "settling_time_s", "settled", "overshoot_pct",
              "tension_min_N", "torque_max_Nm", "energy_J", "rig", "units", "estimator"):
        assert k in rec, k
    assert set(rec["margins"]) >= {"torque_1", "torque_2", "speed_1", "speed_2", "tension_1", "tension_2"}
    for k in ("slack_time_1_s", "slack_time_2_s", "tension_min_1_N", "tension_min_2_N", "energy_1_J", "energy_2_J"):
        assert k in rec, k
    assert rec["method"] == "phase-plane" and rec["feasible"]
    lib = track_pair(registry.plan_pair(reference_pair_transitions()[0], "phase-plane", gridpoints=250), hold=0.4)
    assert rec["overshoot_pct"] == pytest.approx(lib.metrics.overshoot_pct)
    assert rec["slack_time_2_s"] == pytest.approx(lib.metrics.slack_time_2_s)
    assert rec["tension_min_N"] == min(lib.metrics.tension_min_1_N, lib.metrics.tension_min_2_N)


def test_the_pair_is_tracked_over_draws(plans, runs):
    """The pair's draws (noise on all three encoders, a start offset of the joint, jitter) run in the
    compiled loop beside each other: they differ, every one settles, and the nominal run is among them."""
    from tsa_topp.analysis.testbed.draws import Draws, track_draws

    draws = track_draws(plans["smooth"][0], Draws(4), hold=0.4)
    assert len(draws) == 4 and len({float(r.q[0]) for r in draws}) == 4            # each its own start offset
    assert len({r.metrics.max_tracking_error_rad for r in draws}) == 4              # the noise differs per draw
    nominal = runs["smooth"][0].metrics
    for r in draws:
        m = r.metrics
        assert m.settled and abs(m.settling_time_s - nominal.settling_time_s) <= 2e-3
        assert m.max_tracking_error_rad == pytest.approx(nominal.max_tracking_error_rad, rel=0.2)
        assert m.slack_time_1_s == 0.0 and m.slack_time_2_s == 0.0
    # the same draw is the same run whatever runs beside it (common random numbers)
    again = track_draws(plans["smooth"][0], Draws(2), hold=0.4)
    np.testing.assert_array_equal(again[1].q, draws[1].q)
