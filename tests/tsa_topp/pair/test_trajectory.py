"""The pair trajectory: exact pieces, derived motor quantities, 1 kHz export."""
import csv

import numpy as np
import pytest

from tsa_topp import PlanInfo
from tsa_topp.pair import PairTrajectory
from tsa_topp.pair.model import motor_torques
from tsa_topp.pair.trajectory import CSV_COLUMNS

from ...support.problems import pair_transition


def slow_move(tr, duration: float, tension=(20.0, 0.0)) -> PairTrajectory:
    """A rest-to-rest quintic q(t) with T₂ = a + b t on one piece (feasible when slow)."""
    d = duration
    c = np.array([6.0 / d**5, -15.0 / d**4, 10.0 / d**3, 0.0, 0.0, 0.0]) * tr.delta
    c[-1] += tr.start
    return PairTrajectory(tr, [0.0, d], c[:, None], np.array([[tension[1]], [tension[0]]]),
                          info=PlanInfo("quintic"))


def test_samples_follow_the_pieces_and_the_model():
    tr = pair_transition(-45.0, 45.0)
    traj = slow_move(tr, 1.0, tension=(8.0, 3.0))
    t = np.linspace(0.0, 1.0, 4001)
    smp = traj.evaluate(t)
    inner = slice(1, -1)  # central differences
    assert np.allclose(np.gradient(smp.q, t)[inner], smp.qd[inner], atol=2e-5)
    assert np.allclose(np.gradient(smp.qd, t)[inner], smp.qdd[inner], atol=2e-3)
    assert np.allclose(smp.tension_2, 8.0 + 3.0 * t) and np.allclose(smp.tension_2_rate, 3.0)
    tau1, tau2, T1 = motor_torques(tr.params, smp.q, smp.qd, smp.qdd, smp.tension_2, tr.direction)
    assert np.array_equal(smp.torque_1, tau1) and np.array_equal(smp.torque_2, tau2) and np.array_equal(smp.tension_1, T1)
    assert np.allclose(smp.power_1, smp.torque_1 * smp.theta_dot_1)
    assert smp.theta_dot_1[2000] > 0 > smp.theta_dot_2[2000]  # string 1 twists, string 2 untwists
    s, sd, sdd = traj.path(t)
    assert s[0] == pytest.approx(0.0) and s[-1] == pytest.approx(1.0) and np.all(sd >= 0)


def test_outside_the_move_it_rests_with_the_end_tension():
    tr = pair_transition(30.0, -10.0)
    traj = slow_move(tr, 0.5, tension=(8.0, 3.0))
    smp = traj.evaluate([-1.0, 2.0])
    assert np.allclose(smp.q, [tr.start, tr.goal]) and np.all(smp.qd == 0) and np.all(smp.qdd == 0)
    assert np.allclose(smp.tension_2, [8.0, 8.0 + 1.5]) and np.all(smp.tension_2_rate == 0)


def test_csv_has_unit_headers_and_1khz_rows(tmp_path):
    traj = slow_move(pair_transition(-45.0, 45.0), 0.2345)
    n = traj.to_csv(tmp_path / "pair.csv")
    rows = list(csv.reader(open(tmp_path / "pair.csv")))
    assert rows[0] == [h for h, _ in CSV_COLUMNS] and n == len(rows) - 1 == 236  # 0 … 235 ms
    assert {"torque_1_Nm", "torque_2_Nm", "tension_1_N", "tension_2_N", "q_rad"} <= set(rows[0])
    assert float(rows[1][0]) == 0.0 and float(rows[-1][0]) == pytest.approx(0.235)
