"""The compiled loop is the sample of docs/testbed.md §3, composed here from the Python pieces
(Plant.step, the estimator's correct/predict, the gain law) one sample at a time."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp import Transition, plan_phase_plane
from tsa_topp.analysis.testbed.controller import Sensors
from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp.analysis.testbed.facts import Rig
from tsa_topp.analysis.testbed.plant import Plant
from tsa_topp.analysis.testbed.simulate import track
from tsa_topp.analysis.testbed.stability import lqr_schedule
from tsa_topp import model


def _by_hand(traj, gains, cfg, sensors, n):
    tr = traj.transition
    pl = Plant(cfg)
    T = 1e-3
    t = np.arange(n) * T
    ref = traj.evaluate(t)
    ff = ref.torque.copy()
    ff[t >= traj.duration] = float(model.motor_torque(tr.params, tr.goal, 0.0, 0.0, 0.0))
    ff_prev = w = float(model.motor_torque(tr.params, tr.start, 0.0, 0.0, 0.0))
    q_th, q_x = sensors.steps
    s = pl.rest_state(tr.start)
    run = sensors.estimator.start(T, math.floor(s.theta / q_th) * q_th, math.floor(s.X / q_x) * q_x, tr.params,
                                  sensors.steps)
    X, cmd = [], []
    for k in range(n):
        th_m, x_m = math.floor(s.theta / q_th) * q_th, math.floor(s.X / q_x) * q_x
        th, om, x, v_e = run.correct(th_m, x_m)
        g = gains(x)
        v = (ff[k] + g[0] * (ref.theta[k] - th) + g[1] * (ref.theta_dot[k] - om) + g[2] * (ref.X[k] - x)
             + g[3] * (ref.Xd[k] - v_e) + g[4] * (ff_prev - w))
        X.append(s.X)
        cmd.append(v)
        run.predict(w)
        pl.step(s, w, T)
        w, ff_prev = v, ff[k]
    return np.array(X), np.array(cmd)


@pytest.mark.parametrize("case", ["kalman", "lowpass2", "lqr"])
def test_the_kernel_is_the_sample_composed_in_python(case):
    rig = Rig()
    traj = plan_phase_plane(Transition(5e-3, 30e-3))
    cfg, sensors, gains = rig.plant(), rig.sensors(), rig.gains()
    if case == "lowpass2":
        sensors = Sensors(estimator=VelocityEstimator("lowpass2", 400.0))
    if case == "lqr":
        gains = lqr_schedule(config=cfg)
    n = 400   # through the bang-bang move's slack and re-engagement
    X, cmd = _by_hand(traj, gains, cfg, sensors, n)
    res = track(traj, gains=gains, plant=cfg, sensors=sensors)
    # the same arithmetic in the same order: equal to the last bits up to rounding of the gain
    # product's association (relative 1e-12 on torques of 1e-2 N·m, positions of 1e-2 m)
    assert np.max(np.abs(res.X[:n] - X)) < 1e-12
    assert np.max(np.abs(res.command[:n] - cmd)) < 1e-10
