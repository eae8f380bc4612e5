"""The simulated testbed: energy, statics, stiction, slack, integrator convergence."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tsa_topp.analysis.testbed.controller import Sensors
from tsa_topp.analysis.testbed.plant import Plant, PlantConfig, SimulationError
from tsa_topp.analysis.testbed.simulate import track
from tests.support.problems import reference_transition
from tsa_topp import InvalidParameterError, TSAParams, model, plan_phase_plane


@pytest.mark.parametrize("X", [1e-3, 12e-3, 30e-3, 50e-3])
def test_holding_torque_from_potential_equals_E7_at_rest(X):
    # The plant derives its reaction from ½ e²/C with the reference load m g; at rest that must be
    # E7's (J + ½ ∂C/∂θ T) T with T = m g (docs/testbed.md), which is written differently in tsa_topp.model.
    p = TSAParams()
    assert Plant().holding_torque(X) == pytest.approx(model.motor_torque(p, X, 0.0, 0.0, 0.0), rel=1e-12)


def test_tension_and_reaction_are_gradients_of_the_potential():
    pl = Plant(PlantConfig(damping_ratio=0.0))
    th, X = 110.0, 25e-3
    T, Te, R = pl.string(th, X)
    h_th, h_x = 1e-5, 1e-9
    dV_dth = (pl.potential(th + h_th, X) - pl.potential(th - h_th, X)) / (2 * h_th)
    dV_dx = (pl.potential(th, X + h_x) - pl.potential(th, X - h_x)) / (2 * h_x)
    assert T == Te > 0
    assert R == pytest.approx(dV_dth, rel=1e-6)
    assert T == pytest.approx(-dV_dx, rel=1e-6)


def _energy_drift(substeps: int, dX: float, periods: int = 500):
    cfg = dataclasses.replace(PlantConfig().ideal(), substeps=substeps)
    pl = Plant(cfg)
    u = pl.holding_torque(20e-3)           # control off: a constant torque, energy −u θ
    s = pl.rest_state(20e-3)
    s.X += dX
    s.omega = 5.0
    e0 = pl.energy(s, u)
    drift, slack = 0.0, 0.0
    for _ in range(periods):
        st = pl.step(s, u, 1e-3)
        slack += st.slack_time
        drift = max(drift, abs(pl.energy(s, u) - e0))
    return drift, slack


@pytest.mark.parametrize("dX, slack_expected", [(1e-3, False), (15e-3, True)])
def test_energy_conserved_without_friction_damping_and_control(dX, slack_expected):
    coarse, slack = _energy_drift(4, dX)
    fine, _ = _energy_drift(8, dX)
    scale = TSAParams().mass * TSAParams().gravity * dX    # energy put in by the displacement
    assert (slack > 0) == slack_expected                     # the second case goes slack and re-engages
    assert coarse < 1e-4 * scale
    # convergent in the step: ~4x per halving without slack, ~2.7x with the kink of re-engagement
    assert fine < coarse / 2.0


def test_rest_holds_with_predicted_tension_and_stiction():
    pl = Plant()
    X = 20e-3
    tau_c = TSAParams().motor_coulomb
    s = pl.rest_state(X)
    for _ in range(500):                                     # 0.5 s, torque 0.8 τ_c off the holding value
        pl.step(s, pl.holding_torque(X) + 0.8 * tau_c, 1e-3)
    assert s.X == X and s.omega == 0.0 and s.V == 0.0      # stiction holds exactly
    assert pl.string(s.theta, s.X)[0] == pytest.approx((TSAParams().mass * TSAParams().gravity), rel=1e-12)
    for _ in range(20):
        pl.step(s, pl.holding_torque(X) + 1.5 * tau_c, 1e-3)
    assert s.omega > 0                                       # beyond break-away the motor slides
    for _ in range(300):
        pl.step(s, pl.holding_torque(X) + 3.0 * tau_c, 1e-3)
    assert s.X > X                                           # and the tightened string lifts the payload


def test_slack_releases_payload_without_nan():
    pl = Plant()
    s = pl.rest_state(20e-3)
    st = pl.step(s, -50e-3, 1e-3)                            # hard unwind: the string cannot push
    for _ in range(40):
        st = pl.step(s, -50e-3, 1e-3)
    assert st.tension_min == 0.0 and st.slack_time > 0
    assert all(math.isfinite(v) for v in (s.theta, s.omega, s.X, s.V))


def test_integrator_step_converged_on_the_reference_move():
    # Slack, re-engagement and stick-slip make the scheme first order along a trajectory. On the
    # default rig the bang-bang move goes slack for ~90 ms and snaps taut at ~65 N: the default
    # 4 substeps per 1 ms are compared with 8 and 32 (measured: 0.18 / 0.056 mm from 64 substeps).
    bb = plan_phase_plane(reference_transition())
    a, b, c = (track(bb, sensors=Sensors().ideal(), plant=PlantConfig(substeps=n)) for n in (4, 8, 32))
    err4, err8 = np.max(np.abs(a.X - c.X)), np.max(np.abs(b.X - c.X))
    assert err4 < 0.25e-3 and err8 < 0.5 * err4                  # < 1 % of the stroke, and converging
    assert abs(a.metrics.overshoot_pct - c.metrics.overshoot_pct) < 0.5
    assert abs(a.metrics.slack_time_s - c.metrics.slack_time_s) < 2.5e-3
    assert abs(a.metrics.settling_time_s - c.metrics.settling_time_s) < 10e-3


def test_config_validation():
    with pytest.raises(InvalidParameterError, match="damping_ratio"):
        PlantConfig(damping_ratio=-0.1)
    with pytest.raises(InvalidParameterError, match="substeps"):
        PlantConfig(substeps=0)
    with pytest.raises(SimulationError, match="twists the string"):
        Plant().string(0.999 * TSAParams().length / TSAParams().radius, 0.1)


@pytest.mark.parametrize("T", [5.0, 40.0])
def test_reaction_differs_from_E7_by_the_documented_term(T):
    # R − (J_k + ½ C′ T) T = −C′ T (T − T_ref): the energy-consistency trap of docs/testbed.md, quantified.
    p = TSAParams()
    pl = Plant(PlantConfig(damping_ratio=0.0))
    th = 110.0
    C, dC = model.compliance(p, th), model.compliance_dtheta(p, th)
    Xk = float(model.x_of_theta(p, th))
    X = Xk + C * ((p.mass * p.gravity) - T)                       # stretch that gives tension T
    Tp, _, R = pl.string(th, X)
    assert Tp == pytest.approx(T, rel=1e-9)
    e7 = (float(model.jacobian(p, Xk)) + 0.5 * dC * T) * T
    assert R - e7 == pytest.approx(-dC * T * (T - (p.mass * p.gravity)), rel=1e-9)


@pytest.mark.parametrize("u_offset, direction", [(8e-3, 1.0), (-12e-3, -1.0)], ids=["rising", "falling"])
def test_e8_tension_is_the_plants_force_balance_on_a_moving_payload(u_offset, direction):
    # E8 (model.tension) against the plant's own payload law m V̇ = T − m g − b_X V − F_c sgn V,
    # with viscous and Coulomb friction on (Coulomb at its identified level, no stiction peak) and
    # the payload moving throughout: Ẍ is read off the simulated V by central differences, T is
    # the plant's string tension. Nothing here evaluates E8's terms but model.tension.
    p = TSAParams()
    plant = Plant(PlantConfig(p, coulomb_scale=1.0, stiction_ratio=1.0, max_torque=math.inf, substeps=20))
    X0, V0 = 20e-3, 0.1 * direction
    s = plant.rest_state(X0)
    s.V, s.omega = V0, V0 / float(model.jacobian(p, X0))
    u = plant.holding_torque(X0) + u_offset
    dt, X, V, T = 2e-4, [], [], []
    for _ in range(150):  # 30 ms
        X.append(s.X), V.append(s.V), T.append(plant.string(s.theta, s.X, s.omega, s.V)[0])
        plant.step(s, u, dt)
    X, V, T = np.array(X), np.array(V), np.array(T)
    assert np.all(direction * V > 0.02), "the payload must keep moving one way (Coulomb sign fixed)"
    Vd = (V[2:] - V[:-2]) / (2.0 * dt)
    got = model.tension(p, X[1:-1], V[1:-1], Vd, direction)
    assert np.max(p.mass * np.abs(Vd)) > 0.1  # N: a real acceleration, ten times the tolerance
    # the friction terms are large against the tolerance (b_X V ≥ 0.15 N, F_c = 2.11 N)
    assert np.min(p.payload_viscous * np.abs(V)) > 0.1
    np.testing.assert_allclose(got, T[1:-1], atol=0.01)
