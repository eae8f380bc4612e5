"""The vectorized fold (R) against the loop it replaces, on synthetic rates with known behaviour."""
import math

import numpy as np
import pytest

from tsa_topp import PlannerError, TSAToppError, compiled, phase_plane_profile, reachability
from tsa_topp.pair.phase_plane import pair_profile
from tsa_topp.reachability import min_affine_scan, solve_fold

from ..support.problems import N_DRAWS, problem_from_unit, reference_pair_transitions, reference_transition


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


# ---------------------------------------------------------------- the compiled sweep (tsa_topp.compiled)

def _same(a, b):
    """Equal bit for bit up to NaN payloads: the same values, the same signs of zero, NaN where NaN."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and bool(np.all((np.isnan(a) & np.isnan(b)) | ((a == b) & (np.signbit(a) == np.signbit(b)))))


def _both(fn):
    """``fn()`` on each path: (numpy's result or error, the compiled one's)."""
    pytest.importorskip("numba")
    out = []
    for mode in ("never", "always"):
        with compiled.using(mode):
            try:
                out.append(fn())
            except TSAToppError as exc:  # the same error, word for word
                out.append(f"{type(exc).__name__}: {exc}")
    return out


def _synthetic_folds():
    rng = np.random.default_rng(14)
    n = 300
    s = np.linspace(0.0, 1.0, n + 1)
    ds = np.diff(s)
    out = []
    for k in range(6):
        c = rng.uniform(-1.0, 1.0, 4) * (20.0, 100.0, 5.0, 0.1)

        def rate(j, sd, c=c):
            return 40.0 + c[0] + c[1] * s[j] * (k % 3 == 0) - (3.0 + c[2]) * sd - (0.05 + c[3]) * sd * sd
        m = 60.0 + 40.0 * np.cos(rng.uniform(2, 9) * s)
        m[0] = 0.0
        out.append((_vectorized(rate), m, ds, 1e-12 if k % 2 else 0.0))
    # −inf (nothing admissible) and NaN rates at some nodes
    def holes(sd):
        F, dF = _vectorized(lambda j, v: 30.0 - 2.0 * v)(sd)
        F[120:125], dF[200] = -np.inf, np.nan
        return F, dF
    out.append((holes, np.full(n + 1, 1e3) * np.r_[0.0, np.ones(n)], ds, 1e-12))
    return out


@pytest.mark.parametrize("k", range(7))
def test_the_compiled_sweep_gives_numpys_fold_bit_for_bit(k):
    rate, m, ds, floor_rel = _synthetic_folds()[k]
    ref, fast = _both(lambda: solve_fold(rate, m, ds, floor_rel))
    assert (ref.failed, ref.sweeps) == (fast.failed, fast.sweeps)
    assert _same(ref.x, fast.x) and _same(ref.rate, fast.rate)


def test_the_compiled_profile_is_numpys_bit_for_bit_on_varied_moves():
    rng = np.random.default_rng(41)
    seen = {"ok": 0, "error": 0}
    for _ in range(40):
        tr = problem_from_unit(rng.uniform(size=N_DRAWS))
        try:
            tr = tr.build()
        except TSAToppError:
            continue
        ref, fast = _both(lambda: phase_plane_profile(tr))
        if isinstance(ref, str):
            assert fast == ref
            seen["error"] += 1
            continue
        seen["ok"] += 1
        for name in ("s", "sd", "sdd", "dt", "sd_ceiling", "sd_backward"):
            assert _same(getattr(ref, name), getattr(fast, name)), (tr, name)
    assert seen["ok"] >= 25


def test_the_compiled_pair_profile_is_numpys_bit_for_bit():
    for tr in reference_pair_transitions()[:2]:
        ref, fast = _both(lambda: pair_profile(tr))
        assert _same(ref.duration, fast.duration) and _same(ref.sd, fast.sd) and _same(ref.sd_backward, fast.sd_backward)
