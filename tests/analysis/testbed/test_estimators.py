"""Velocity estimators: one definition for the simulation (runner) and the linear analysis (matrices)."""
from __future__ import annotations

import numpy as np
import pytest

from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp import InvalidParameterError

T = 1e-3
KINDS = [VelocityEstimator(), VelocityEstimator("average", samples=5), VelocityEstimator("lowpass1", 150.0),
         VelocityEstimator("lowpass2", 100.0), VelocityEstimator("alpha-beta", 50.0),
         VelocityEstimator("alpha-beta", alpha=0.5, beta=0.1)]


@pytest.mark.parametrize("est", KINDS, ids=lambda e: e.label)
def test_runner_is_the_state_space_filter(est):
    rng = np.random.default_rng(3)
    y = 0.01 + np.cumsum(rng.normal(0, 1e-4, 300))
    A, B, C, D = est.matrices(T)
    x = np.linalg.solve(np.eye(A.shape[0]) - A, B[:, 0] * y[0])     # at rest at the first reading
    ref = []
    for yk in y:
        ref.append((C @ x)[0] + D[0, 0] * yk)
        x = A @ x + B[:, 0] * yk
    run = est.runner(T, y[0])
    assert np.allclose([run(v) for v in y], ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("est", KINDS, ids=lambda e: e.label)
def test_ramp_gives_its_slope(est):
    # a position ramp at 0.2 m/s: every estimator converges to 0.2 m/s (unit gain at DC), from rest
    run = est.runner(T, 0.0)
    out = [run(0.2 * T * k) for k in range(1, 2001)]
    assert out[-1] == pytest.approx(0.2, rel=1e-6)


def test_raw_and_average_are_exact_differences():
    d, a = VelocityEstimator().runner(T, 0.0), VelocityEstimator("average", samples=4).runner(T, 0.0)
    ys = [0.0, 18e-6, 18e-6, 36e-6, 36e-6, 54e-6]
    assert [d(y) for y in ys][1] == pytest.approx(18e-3)                 # one count = 18 mm/s
    assert [a(y) for y in ys][-1] == pytest.approx((54e-6 - 18e-6) / 4e-3)


def test_validation():
    with pytest.raises(InvalidParameterError, match="velocity estimator"):
        VelocityEstimator("kalman")
    with pytest.raises(InvalidParameterError, match="cutoff_hz"):
        VelocityEstimator("lowpass2")
    with pytest.raises(InvalidParameterError, match="samples"):
        VelocityEstimator("average", samples=0)
