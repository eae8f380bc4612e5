"""The vectorized fold (R) against the loop it replaces, on synthetic rates with known behaviour."""
import math

import numpy as np
import pytest

from tsa_topp import PlannerError, phase_plane_profile, reachability
from tsa_topp.reachability import min_affine_scan, solve_fold

from ..support.problems import reference_transition


def test_min_affine_scan_is_the_loop():
    rng = np.random.default_rng(4)
    n = 500
    # slopes as Newton's linearization makes them, 1 ± 2 Δs ∂F/∂x, with their product spreading
    # over two orders of magnitude along the chain (as in the folds of the test moves)
    a = 1.0 + rng.normal(0.0, 0.1, n) + 0.01 * np.sin(np.arange(n) / 40.0)
    b = rng.normal(0.05, 0.1, n)
    m = np.concatenate([[0.3], rng.uniform(0.5, 3.0, n)])
    x = np.empty(n + 1)
    x[0] = m[0]
    for j in range(n):
        x[j + 1] = min(m[j + 1], a[j] * x[j] + b[j])
    got = min_affine_scan(m, a, b)
    roof = x == m
    assert 0.1 * n < roof.sum() < 0.9 * n  # both regimes are exercised
    np.testing.assert_array_equal(got[roof], m[roof])  # on the ceiling: exactly the ceiling
    np.testing.assert_allclose(got, x, rtol=1e-12, atol=1e-12)


def _loop(rate, m, ds, floor_rel=0.0):
    """(R) node by node: the implicit step solved by fixed-point iteration (the pre-issue-14 way)."""
    x = np.empty(m.size)
    x[0] = m[0]
    for j in range(ds.size):
        F0 = rate(j, math.sqrt(max(x[j], 0.0)))
        y = x[j]
        for _ in range(200):
            y_new = min(m[j + 1], x[j] + 2.0 * ds[j] * min(F0, rate(j + 1, math.sqrt(max(y, 0.0)))))
            if y_new == y:
                break
            y = y_new
        x[j + 1] = y
        if y < -floor_rel * max(x[j], 1.0):
            return x, j + 1
    return x, None


def _vectorized(rate):
    def f(sd):
        F = np.array([rate(j, v) for j, v in enumerate(sd)])
        h = 1e-7 * np.maximum(sd, 1e-3)
        dF = np.array([(rate(j, v + e) - rate(j, v - e)) / (2 * e) for j, (v, e) in enumerate(zip(sd, h))])
        return F, dF
    return f


def test_fold_with_speed_dependent_rate_and_ceiling():
    # a rate that falls with speed (viscous friction) and grows along the path, under a ceiling
    n = 300
    s = np.linspace(0.0, 1.0, n + 1)
    ds = np.diff(s)

    def rate(j, sd):
        return 40.0 + 30.0 * s[j] - 3.0 * sd - 0.05 * sd * sd

    m = 60.0 + 40.0 * np.cos(6.0 * s)
    m[0] = 0.0
    x_loop, failed = _loop(rate, m, ds)
    fold = solve_fold(_vectorized(rate), m, ds)
    assert failed is None and fold.failed is None
    assert np.any(fold.x[1:] == m[1:]) and np.any(fold.x[1:] < m[1:])
    np.testing.assert_allclose(fold.x, x_loop, rtol=1e-11, atol=1e-12)
    assert fold.sweeps <= 8


def test_fold_reports_the_first_failing_node():
    # the rate turns negative mid-way: the motion stalls where x would drop below zero
    n = 200
    s = np.linspace(0.0, 1.0, n + 1)
    ds = np.diff(s)

    def rate(j, sd):
        return 30.0 - 120.0 * s[j] - 2.0 * sd

    m = np.full(n + 1, 1e3)
    m[0] = 0.0
    x_loop, failed = _loop(rate, m, ds, floor_rel=1e-12)
    fold = solve_fold(_vectorized(rate), m, ds, floor_rel=1e-12)
    assert failed is not None and 0.2 * n < failed < n
    assert fold.failed == failed
    np.testing.assert_allclose(fold.x[:failed], x_loop[:failed], rtol=1e-11, atol=1e-12)


def test_a_fold_that_does_not_settle_is_a_planner_error(monkeypatch):
    monkeypatch.setattr(reachability, "MAX_SWEEPS", 2)
    with pytest.raises(PlannerError, match="did not settle in 2 Newton sweeps"):
        phase_plane_profile(reference_transition())
