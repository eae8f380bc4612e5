"""The calibration study's helpers: friction dead band and chatter metrics (by hand)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp.analysis.testbed.calibration import chatter, friction_deadband
from tsa_topp.analysis.testbed.controller import ReferenceGains
from tsa_topp import TSAParams


def test_friction_deadband_by_hand():
    p = TSAParams()
    X = 30e-3
    J = p.radius * math.sqrt(X * (2 * p.length - X)) / (p.length - X)          # E3, m/rad
    # mNm-Jm: k_θ = 0.3 mN·m/rad, k_X = 30 J N·m/m;  mm-mNm: k_X = 3e4 J
    for units, kx in (("mNm-Jm", 30.0 * J), ("mm-mNm", 3e4 * J)):
        band = (p.motor_coulomb + J * p.payload_coulomb) / (0.3e-3 / J + kx)
        assert friction_deadband(X, ReferenceGains(units=units)) == pytest.approx(band, rel=1e-9)


def test_chatter_metrics():
    tau = np.array([0.0, 50e-3, -50e-3, 50e-3])
    sat, ripple = chatter(tau, 50e-3)
    assert sat == pytest.approx(0.75)
    assert ripple == pytest.approx(math.sqrt((50e-3**2 + 100e-3**2 + 100e-3**2) / 3))
    assert chatter(np.full(10, 1e-3), 50e-3) == (0.0, 0.0)
