"""The simulated pair's physics, checked against E20-E22 and its energy, not against its own code paths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp import model
from tsa_topp.pair import PairParams
from tsa_topp.analysis.testbed.pair_plant import PairPlant, PairPlantConfig, side_params

PERIOD = 1e-3


def _holding_torque(p, theta, T, t_ref):
    """The motor torque holding string tension T at motor angle θ, from E7's string term plus the
    plant's stated potential correction (docs/testbed.md §1): (J_k + ½C′T)T − C′T(T − T_ref)."""
    jk = theta * p.radius**2 / math.sqrt(p.length**2 - theta**2 * p.radius**2)
    dC = float(model.compliance_dtheta(p, theta))
    return (jk + 0.5 * dC * T) * T - dC * T * (T - t_ref)


@pytest.mark.parametrize("q", [0.6, -0.4])
def test_static_hold_under_gravity_matches_e22(q):
    """At rest at q with the lower tension 5 N and the other from E22 (ρ(T₁ − T₂) = G₀ sin q), the torques of E7 (+ the
    stated potential term) hold the frictionless pair still: joint and motors stay put."""
    pp = PairParams()
    D = pp.gravity_torque * math.sin(q) / pp.pulley_radius    # E22 at rest: T₁ − T₂
    T2 = max(5.0, 5.0 - D)                                   # the lower string at 5 N
    T1 = T2 + D
    cfg = PairPlantConfig(params=pp, friction=False)
    pl = PairPlant(cfg)
    s = pl.rest_state(q, (T1, T2))
    got = pl.strings(s)
    assert got[0] == pytest.approx(T1, rel=1e-9) and got[2] == pytest.approx(T2, rel=1e-9)
    t_ref = pp.joint_inertia / pp.pulley_radius**2 * 9.81   # the stated reference load I_q g / ρ²
    u = tuple(_holding_torque(p, th, T, t_ref) for p, th, T in zip(pp.strings, (s.theta_1, s.theta_2), (T1, T2)))
    s0 = s.copy()
    for _ in range(300):
        pl.step(s, u, PERIOD)
    assert abs(s.q - s0.q) < 1e-9
    assert abs(s.theta_1 - s0.theta_1) < 1e-8 and abs(s.theta_2 - s0.theta_2) < 1e-8
    T1e, _, T2e, _ = pl.strings(s)
    assert pp.pulley_radius * (T1e - T2e) == pytest.approx(pp.gravity_torque * math.sin(q), rel=1e-7)


def test_slack_string_carries_no_force():
    """Untwisting motor 2 below the stretch-free angle slackens string 2: no tension, no reaction,
    motor 2 decoupled (at rest with no torque it stays at rest) and the joint pulled by string 1 alone."""
    pp = PairParams(gravity_torque=0.0)
    pl = PairPlant(PairPlantConfig(params=pp, friction=False, viscous=False, damping_ratio=0.0))
    s = pl.rest_state(0.0, (10.0, 10.0))
    s.theta_2 *= 0.85   # ~6 mm of untwist against a stretch of ~2.5 mm at 10 N
    T1, R1, T2, R2 = pl.strings(s)
    assert T2 == 0.0 and R2 == 0.0 and T1 == pytest.approx(10.0, rel=1e-9)
    a1, a2, aq = pl.accelerations(s, (R1, 0.0))
    assert a2 == 0.0 and a1 == pytest.approx(0.0, abs=1e-9)
    assert aq == pytest.approx(pp.pulley_radius * T1 / pp.joint_inertia, rel=1e-12)
    th2 = s.theta_2
    st = pl.step(s, (R1, 0.0), PERIOD)
    assert s.omega_2 == 0.0 and s.theta_2 == th2 and st[1, 2] == pytest.approx(PERIOD)   # side 2's slack time


def _energy_drift(substeps):
    cfg = PairPlantConfig(params=PairParams(), substeps=substeps).ideal()
    pl = PairPlant(cfg)
    s = pl.rest_state(0.3, (12.0, 8.0))
    _, R1, _, R2 = pl.strings(s)
    u = (1.4 * R1, 0.8 * R2)   # unbalanced: the joint and both motors swing
    e0 = pl.energy(s, u)
    drift = 0.0
    q0 = s.q
    for _ in range(60):
        pl.step(s, u, PERIOD)
        drift = max(drift, abs(pl.energy(s, u) - e0))
    assert abs(s.q - q0) > 0.01  # it did move
    return drift, 0.5 * cfg.params.joint_inertia * s.qd**2 + 1e-12


def test_energy_conserved_second_order():
    """Without friction, damping or saturation the pair conserves its energy to O(h²)."""
    d4, ke = _energy_drift(4)
    d8, _ = _energy_drift(8)
    assert d4 < 1e-3 * max(ke, 1e-3)
    assert d8 < d4 / 3.0


def test_side_is_the_single_rig_with_the_joint_reflected():
    pp = PairParams()
    sp = side_params(pp, 2)
    assert sp.mass == pytest.approx(pp.joint_inertia / pp.pulley_radius**2)
    assert sp.payload_coulomb == pytest.approx(pp.joint_coulomb / pp.pulley_radius)
    assert sp.length == pp.tsa_2.length and sp.k_axial == pp.tsa_2.k_axial
    # the reference pair's reflected payload is the single rig's
    assert sp.mass == pytest.approx(2.05) and sp.payload_coulomb == pytest.approx(2.11)
