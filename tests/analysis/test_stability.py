"""Linearized stability (python-control) against the nonlinear simulation."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from analysis.cli import main
from analysis.controller import ReferenceGains, Sensors
from analysis.plant import Plant, PlantConfig
from analysis.simulate import track
from analysis.stability import analyze_point, gain_range, linear_initial_response, lqr_schedule, stability_sweep
from tsa_topp import TSAParams, Trajectory, Transition

# Coulomb friction has no linearization: the linear-vs-nonlinear checks run without it, in plan and plant.
P0 = dataclasses.replace(TSAParams(), motor_coulomb=0.0, payload_coulomb=0.0)
ENDS_MM = (1.0, 5.0, 20.0, 50.7)


def _hold_at(X0: float, cfg: PlantConfig, dX: float, seconds: float):
    """Nonlinear loop regulating rest at X0 after the payload starts displaced by dX (ideal sensors)."""
    traj = Trajectory(Transition(X0, X0 + 1e-3, P0), [0.0, seconds], [[X0]])
    s0 = Plant(cfg).rest_state(X0)
    s0.X += dX
    return track(traj, plant=cfg, sensors=Sensors().ideal(), initial_state=s0, hold=0.0)


def test_reference_gains_stable_over_the_stroke_at_the_calibrated_damping():
    sw = stability_sweep(np.array(ENDS_MM) * 1e-3)
    assert sw.all_stable
    assert np.all(sw.gain_margin > 1.0) and np.all(sw.phase_margin > 0.0)
    # the calibration fact of spec §4.1: at low structural damping the same loop is unstable
    low = stability_sweep(np.array([5e-3, 20e-3]), config=PlantConfig(damping_ratio=0.1))
    assert not low.stable.any()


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


def test_stable_point_settles_and_unstable_gain_set_diverges():
    X0, dX = 20e-3, 0.2e-3
    stable = PlantConfig(params=P0, friction=False)
    unstable = PlantConfig(params=P0, friction=False, damping_ratio=0.05)
    assert analyze_point(X0, ReferenceGains(params=P0), stable, Sensors().ideal()).stable
    assert not analyze_point(X0, ReferenceGains(params=P0), unstable, Sensors().ideal()).stable
    ok = _hold_at(X0, stable, dX, 1.2)
    bad = _hold_at(X0, unstable, dX, 1.2)
    assert np.max(np.abs(ok.X[-200:] - X0)) < 0.05 * dX
    assert np.max(np.abs(bad.X[-200:] - X0)) > 10 * dX


def test_lqr_schedule_is_stable_between_its_grid_points():
    sched = lqr_schedule(np.array([1.0, 5.0, 15.0, 30.0, 50.7]) * 1e-3)
    sw = stability_sweep(np.array([1.0, 3.0, 10.0, 22.0, 40.0, 50.7]) * 1e-3, gains=sched)
    assert sw.all_stable


def test_cli_stability_json(capsys):
    assert main(["stability", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["all_stable"] is True and len(rec["points"]) >= 10
    assert rec["points"][0]["X0_mm"] == pytest.approx(1.0)


def test_other_gain_unit_readings_are_unstable():
    # the sensitivity to the unit decision: only the consistent (mm, mN·m) reading gives a stable loop
    for units in ("SI", "mm-Nm"):
        assert not analyze_point(20e-3, ReferenceGains(units=units)).stable
    assert analyze_point(20e-3, ReferenceGains(units="mm-mNm")).stable
