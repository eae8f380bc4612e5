"""The load spring on the testbed (the spring-return joint of tsa_topp.devices.spring_return): its
rest, its energy and a tracked move over draws, checked against the device's own model and the
planning model's load, not against the plant's code paths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp import model
from tsa_topp.devices.spring_return import SpringReturnParams, reference_transitions
from tsa_topp.analysis.testbed.draws import Draws, track_draws
from tsa_topp.analysis.testbed.facts import quintic
from tsa_topp.analysis.testbed.plant import Plant, PlantConfig

SP = SpringReturnParams()
P = SP.tsa()


@pytest.mark.parametrize("q_deg", [0.0, 45.0, 90.0])
def test_rest_holds_the_spring(q_deg):
    """At rest at q the string carries the spring's k_s (q − q₀)/ρ (the joint's own equation), and
    the holding torque keeps the frictionless plant still."""
    X = SP.contraction(math.radians(q_deg))
    pl = Plant(PlantConfig(params=P, friction=False))
    s = pl.rest_state(X)
    T = pl.string(s.theta, s.X)[0]
    assert T == pytest.approx(SP.spring_torque(math.radians(q_deg)) / SP.pulley_radius, rel=1e-9)
    u = pl.holding_torque(X)
    for _ in range(300):
        pl.step(s, u, 1e-3)
    assert abs(s.X - X) < 1e-9 and abs(s.V) < 1e-7


def _drift(substeps):
    pl = Plant(PlantConfig(params=P, substeps=substeps).ideal())
    s = pl.rest_state(SP.contraction(math.radians(45.0)))
    u = 1.3 * pl.holding_torque(s.X)   # unbalanced: the joint swings against its spring
    e0, drift, X0 = pl.energy(s, u), 0.0, s.X
    for _ in range(80):
        pl.step(s, u, 1e-3)
        drift = max(drift, abs(pl.energy(s, u) - e0))
    assert abs(s.X - X0) > 1e-3
    return drift


def test_energy_with_the_spring_is_conserved_second_order():
    """½k_L (X − X_L)² is the spring's energy: without friction it balances to O(h²)."""
    d4, d8 = _drift(4), _drift(8)
    assert d8 < d4 / 3.0 and d4 < 1e-4


def test_a_spring_return_move_is_tracked_over_draws():
    """0° → 90° (a minimum-jerk quintic of 0.3 s) on the default rig's unknowns: every draw settles
    within its band, near the plan, the payload's load from the spring as the planning model's."""
    tr = reference_transitions()[0].transition
    runs = track_draws(quintic(tr, 0.3), Draws(4), hold=0.4)
    assert len(runs) == 4
    for r in runs:
        m = r.metrics
        assert m.settled and m.settling_time_s < 0.3
        assert m.max_tracking_error_m < 0.3e-3 and m.overshoot_pct < 0.5 and m.slack_time_s == 0.0
        # at the end the string holds the planning model's load force, up to the band's worth of spring
        # and the joint's friction
        assert r.tension[-1] == pytest.approx(float(model.load_force(tr.params, tr.goal)),
                                              abs=P.load_stiffness * m.band_m + P.payload_coulomb)
    assert len({float(r.X[-1]) for r in runs}) > 1   # the draws differ
    assert np.isfinite([r.metrics.energy_J for r in runs]).all()
