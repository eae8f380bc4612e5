"""The disturbance-augmented steady-state Kalman filter: its design, its one definition for the
simulation and the linear loop, and what it estimates."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tsa_topp import TSAParams, Trajectory, Transition
from tsa_topp.analysis.testbed.controller import Sensors
from tsa_topp.analysis.testbed.facts import Rig, quintic
from tsa_topp.analysis.testbed.kalman import KalmanEstimator
from tsa_topp.analysis.testbed.linear import linear_AB, zoh_pair
from tsa_topp.analysis.testbed.plant import Plant
from tsa_topp.analysis.testbed.simulate import track

T = 1e-3
P = TSAParams()
Q_TH, Q_X = 2 * math.pi / 4096, 18e-6     # one count of each encoder


def test_design_is_a_stable_steady_state_kalman_filter():
    d = KalmanEstimator().design(P, T)
    assert d.gains.shape == (d.X_grid.size, 6, 2)
    assert np.all(np.abs(d.poles) < 1.0)                      # eig(Φ − L C) of ct.dlqe
    # the current-estimator gain from the Riccati solution is the one the loop runs: at a grid point
    # the filter's linear form has the estimator poles (the error dynamics of ξ: Φ (I − M C))
    X0 = float(d.X_grid[10])
    A, _, _, _ = KalmanEstimator().loop_matrices(X0, T, P)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(A)), np.sort_complex(d.poles[10]), atol=1e-9)


def test_zoh_pair_is_the_zoh_discretization():
    A, B = linear_AB(20e-3, Rig().plant())
    Phi, Gam = zoh_pair(np.asarray(A), T)
    import control as ct

    d = ct.c2d(ct.ss(A, B, np.eye(4), np.zeros((4, 1))), T, "zoh")
    assert np.allclose(Phi, d.A, atol=1e-12) and np.allclose(Gam @ B, d.B, rtol=1e-9, atol=1e-15)


def _linear_filter(est, X0, ys, ws):
    A, B, C, D = est.loop_matrices(X0, T, P)
    x = est.loop_initial(ys[0][0], ys[0][1], T)
    out = []
    for (y0, y1), w in zip(ys, ws):
        u = np.array([y0, y1, w])
        out.append(C @ x + D @ u)
        x = A @ x + B @ u
    return np.array(out)


def test_runner_is_the_linear_filter_at_rest():
    # the simulation's filter (nonlinear prediction) against its linear form, on small deviations
    # from rest at X0: one definition for the loop that runs and the loop that is analysed
    est, X0 = KalmanEstimator(), 20e-3
    rest = Plant(dataclasses.replace(Rig().plant(), friction=False)).rest_state(X0)
    rng = np.random.default_rng(1)
    dev = np.cumsum(rng.normal(0, 1e-7, (400, 2)), axis=0) * np.array([1.0 / 1.6e-4, 1.0])   # ~µm, ~mrad
    w = np.cumsum(rng.normal(0, 2e-6, 400))
    u0 = Plant(Rig().plant()).holding_torque(X0)
    run = est.start(T, rest.theta + dev[0, 0], X0 + dev[0, 1], P)
    got = []
    for (dth, dx), dw in zip(dev, w):
        th, om, x, v = run.correct(rest.theta + dth, X0 + dx)
        got.append((th - rest.theta, om, x - X0, v))
        run.predict(u0 + dw)
    lin = _linear_filter(est, X0, dev, w)
    scale = np.max(np.abs(lin), axis=0)
    assert np.max(np.abs(np.array(got) - lin) / scale) < 0.02


def test_converges_to_the_true_state_with_a_constant_disturbance():
    # A linear plant (the augmented design model itself, at 20 mm) with constant disturbances on the
    # motor (a friction-sized torque) and on the payload, driven by a known torque about the one that
    # balances them, read by floor-quantized encoders: after the transient the estimate's bias is
    # below one count in both positions and the velocity errors stay at the quantization's level.
    est, X0 = KalmanEstimator(), 20e-3
    d = est.design(P, T)
    k = int(np.flatnonzero(np.isclose(d.X_grid, X0))[0])
    Aa, Ba = d.A[k], d.B[k]
    Phi, Gam = zoh_pair(Aa, T)
    dist = np.array([1.5e-3, 1.0])                       # N·m on the motor, N on the payload
    theta_e = -(dist[1] / P.mass) / Aa[3, 0]             # the stretch that carries the payload force
    u_e = -(Aa[1, 0] * theta_e + dist[0] / P.inertia) / Ba[1, 0]
    x = np.array([theta_e, 0.0, 0.0, 0.0, *dist])
    ys, ws, truth = [], [], []
    for i in range(3000):
        u = u_e + 2e-3 * math.sin(2 * math.pi * 3.0 * i * T)       # ±2 mN·m at 3 Hz: millimetres of motion
        ys.append((math.floor(x[0] / Q_TH) * Q_TH + Q_TH / 2, math.floor(x[2] / Q_X) * Q_X + Q_X / 2))
        ws.append(u)
        truth.append(x[:4].copy())
        x = Phi @ x + Gam @ Ba[:, 0] * u
    assert np.ptp(np.array(truth)[:, 2]) > 50 * Q_X                 # it does move
    got = _linear_filter(est, X0, ys, ws)
    err = (got - np.array(truth))[-2000:]
    assert abs(np.mean(err[:, 0])) < Q_TH and abs(np.mean(err[:, 2])) < Q_X
    assert np.sqrt(np.mean(err[:, 3] ** 2)) < Q_X / T / 5           # V̂ error RMS ≪ one count per sample
    # and the disturbance states converge to the true disturbances (the filter's state after the
    # last prediction, corrected with the last reading)
    A, B, _, _ = est.loop_matrices(X0, T, P)
    M, _ = d.at(X0)
    xi = est.loop_initial(ys[0][0], ys[0][1], T)
    dhat = []
    for (y0, y1), w in zip(ys, ws):
        dhat.append((xi + M @ (np.array([y0, y1]) - xi[[0, 2]]))[4:])
        xi = A @ xi + B @ np.array([y0, y1, w])
    late = np.mean(dhat[-1000:], axis=0)
    assert late == pytest.approx(dist, rel=0.1)


@pytest.mark.parametrize("disturbances", [True, False])
def test_friction_biases_the_estimate_only_without_disturbance_states(disturbances):
    # the default rig tracking the slow plan: Coulomb friction is a disturbance the model leaves out
    rig = dataclasses.replace(Rig(), estimator=KalmanEstimator(disturbances=disturbances))
    res = track(quintic(Transition(5e-3, 30e-3), 1.0), hold=0.2, **rig.options())
    bias = np.max(np.abs(res.X_est - res.X))
    if disturbances:
        assert bias < 2 * Q_X                           # within the quantization of the reading
    else:
        assert bias > 5 * Q_X                           # the ablation: friction pulls the estimate off


def test_estimator_runs_on_in_a_sequence():
    # a chained run hands the running filter to the next move (nothing is reset)
    from tsa_topp.analysis.testbed.draws import Draws, track_chains

    plans = [quintic(Transition(5e-3, 12e-3), 0.3), quintic(Transition(12e-3, 5e-3), 0.3)]
    r1, r2 = track_chains({"seq": plans}, {"seq": [0.1, 0.1]}, Draws.nominal())["seq"][0]
    assert r1.final_estimate is r2.final_estimate
    assert Sensors().estimator == Rig().estimator


def test_labels_and_static_plan():
    assert KalmanEstimator().label.startswith("Kalman filter (α=")
    assert "no disturbance states" in KalmanEstimator(disturbances=False).label
    traj = Trajectory(Transition(20e-3, 21e-3), [0.0, 0.2], [[20e-3]])
    res = track(traj, hold=0.0)
    assert np.all(np.isfinite(res.V_est)) and np.max(np.abs(res.X - 20e-3)) < Q_X
