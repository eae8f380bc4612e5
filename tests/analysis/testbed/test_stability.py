"""Linearized stability (python-control) against the nonlinear simulation."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.testbed.controller import ReferenceGains, Sensors
from tsa_topp.analysis.testbed.plant import Plant, PlantConfig
from tsa_topp.analysis.testbed.simulate import track
from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp.analysis.testbed.kalman import KalmanEstimator
from tsa_topp.analysis.testbed.stability import (analyze_point, closed_loop_matrix, gain_range, least_damped,
                                                 linear_initial_response, lqr_schedule, stability_sweep)
from tsa_topp import TSAParams, Trajectory, Transition

# Coulomb friction has no linearization: the linear-vs-nonlinear checks run without it, in plan and plant.
P0 = dataclasses.replace(TSAParams(), motor_coulomb=0.0, payload_coulomb=0.0)
ENDS_MM = (1.0, 5.0, 20.0, 50.7)


def _hold_at(X0: float, cfg: PlantConfig, dX: float, seconds: float, gains=None, sensors=None):
    """Nonlinear loop regulating rest at X0 after the payload starts displaced by dX (ideal sensors)."""
    traj = Trajectory(Transition(X0, X0 + 1e-3, P0), [0.0, seconds], [[X0]])
    s0 = Plant(cfg).rest_state(X0)
    s0.X += dX
    return track(traj, gains=gains or ReferenceGains(params=P0), plant=cfg, sensors=sensors or Sensors().ideal(),
                 initial_state=s0, hold=0.0)


def test_default_loop_with_its_estimator_is_stable_over_the_stroke():
    sw = stability_sweep(np.array(ENDS_MM) * 1e-3)
    assert sw.all_stable
    assert np.all(sw.gain_margin > 1.0) and np.all(sw.phase_margin > 0.0)
    # the linear loop includes the estimator's states (plant 5 + the filter's)
    n = closed_loop_matrix(20e-3).shape[0]
    assert n == 5 + Sensors().estimator.loop_matrices(20e-3, 1e-3, TSAParams())[0].shape[0] > 5


@pytest.mark.parametrize("est", [KalmanEstimator(), VelocityEstimator(), VelocityEstimator("lowpass2", 400.0)],
                         ids=lambda e: e.label)
def test_numpy_loop_matrix_is_the_python_control_loop(est):
    for X0 in (1e-3, 20e-3, 50e-3):
        for units in ("mm-mNm", "mNm-Jm"):
            g, sens, cfg = ReferenceGains(units=units), Sensors(estimator=est), PlantConfig(damping_ratio=0.3)
            a = np.sort(np.abs(analyze_point(X0, g, cfg, sens).poles))
            b = np.sort(np.abs(np.linalg.eigvals(closed_loop_matrix(X0, g, cfg, sens))))
            assert np.allclose(a, b, atol=1e-9)


def test_string_damping_and_stiffness_bound_the_stable_rigs():
    # F1 with the Kalman filter designed with the rig's damping: the consistent reading is unstable
    # at low string damping and with a much stiffer string than identified (docs/testbed.md §6)
    from tsa_topp.analysis.testbed.facts import Rig, fact_f1

    assert fact_f1(Rig())["pass"]
    assert not fact_f1(Rig(units="mm-mNm", damping_ratio=0.1))["pass"]
    assert not fact_f1(Rig(units="mm-mNm", stiffness_scale=3.0))["pass"]


def test_ct_gain_margin_agrees_with_pole_bisection():
    a = analyze_point(30e-3)
    _, k_max = gain_range(30e-3)
    assert a.gain_margin == pytest.approx(k_max, rel=1e-3)


def test_linear_model_matches_nonlinear_simulation_on_a_small_step():
    X0, dX, n = 20e-3, 0.2e-3, 400
    cfg = PlantConfig(params=P0, friction=False)
    lin = linear_initial_response(X0, dX, n, ReferenceGains(params=P0), cfg, Sensors().ideal())
    nl = _hold_at(X0, cfg, dX, n * 1e-3).X[:n] - X0
    assert np.max(np.abs(nl - lin)) < 0.02 * dX
    assert abs(lin[-1]) < 0.2 * dX                                # and it is a decaying response


@pytest.mark.parametrize("units, est", [("mNm-Jm", VelocityEstimator("alpha-beta", 50.0)),
                                        ("mm-mNm", VelocityEstimator("lowpass2", 400.0)),
                                        ("mm-mNm", KalmanEstimator())])
def test_linear_model_with_a_velocity_filter_matches_simulation(units, est):
    # the estimator's dynamics enter the linear loop from the same matrices the simulation runs
    X0, dX, n = 20e-3, 0.2e-3, 300
    cfg = PlantConfig(params=P0, friction=False)
    sens = Sensors(0, 0.0, est)
    g = ReferenceGains(params=P0, units=units)
    lin = linear_initial_response(X0, dX, n, g, cfg, sens)
    traj = Trajectory(Transition(X0, X0 + 1e-3, P0), [0.0, n * 1e-3], [[X0]])
    s0 = Plant(cfg).rest_state(X0)
    s0.X += dX
    nl = track(traj, gains=g, plant=cfg, sensors=sens, initial_state=s0, hold=0.0).X[:n] - X0
    assert np.max(np.abs(nl - lin)) < 0.02 * dX


def test_stable_point_settles_and_unstable_one_diverges():
    # the linear verdict in the nonlinear simulation: the consistent reading with the raw
    # difference, stable at ζ_s = 0.4 and unstable at 0.1 (ideal sensors, no friction)
    X0, dX = 20e-3, 0.2e-3
    g, sens = ReferenceGains(params=P0, units="mm-mNm"), Sensors(0, 0.0, VelocityEstimator())
    good, bad = (PlantConfig(params=P0, friction=False, damping_ratio=z) for z in (0.4, 0.1))
    assert analyze_point(X0, g, good, sens).stable and not analyze_point(X0, g, bad, sens).stable
    ok = _hold_at(X0, good, dX, 1.0, g, sens)
    diverge = _hold_at(X0, bad, dX, 1.0, g, sens)
    assert np.max(np.abs(ok.X[-200:] - X0)) < 0.05 * dX
    assert np.max(np.abs(diverge.X[-200:] - X0)) > 10 * dX


def test_lqr_schedule_is_stable_between_its_grid_points():
    sched = lqr_schedule(np.array([1.0, 5.0, 15.0, 30.0, 50.7]) * 1e-3)
    sw = stability_sweep(np.array([1.0, 3.0, 10.0, 22.0, 40.0, 50.7]) * 1e-3, gains=sched)
    assert sw.all_stable


def test_cli_stability_json(capsys):
    # the default loop, with its estimator, stable over the stroke
    assert main(["stability", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["all_stable"] is True and len(rec["points"]) >= 10
    assert rec["points"][0]["X0_mm"] == pytest.approx(1.0)
    assert rec["estimator"] == Sensors().estimator.label and rec["rig"]["units"] == ReferenceGains().units


def test_gain_unit_readings_against_the_rig_facts():
    # docs/testbed.md: the N·m readings and the per-tick one are unstable, the ideal continuous
    # per-tick loop is unstable too (not a matter of sampling)
    for units in ("SI", "mm-Nm", "Nm-Jm", "tick"):
        assert not analyze_point(30e-3, ReferenceGains(units=units)).stable
    assert np.max(analyze_point(30e-3, ReferenceGains(units="tick")).continuous_poles.real) > 0


def test_least_damped_mode_of_known_poles():
    T = 1e-3
    s = np.array([-5.0, -20.0 + 100.0j, -20.0 - 100.0j, -300.0])
    zeta, wn = least_damped(np.concatenate([np.exp(s * T), [0.0]]), T)    # z = 0 (a delay) skipped
    assert wn == pytest.approx(abs(s[1]), rel=1e-9)
    assert zeta == pytest.approx(20.0 / abs(s[1]), rel=1e-9)


def test_cli_stability_units_option(capsys):
    # the ablation from the command line: the per-tick reading is unstable over the stroke
    assert main(["stability", "--json", "--units", "tick"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["units"] == "tick" and rec["all_stable"] is False
    assert all("zeta_least" in p and "wn_least_rad_s" in p for p in rec["points"])
