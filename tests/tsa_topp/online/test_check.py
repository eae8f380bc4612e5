"""The sampled check's compiled samples and pass (tsa_topp.kernels.check_samples, check_pass)
against its numpy path.

The reference is the numpy path (``SampledCheck`` built with the kernels switched off,
``compiled.using("never")``), the code the compiled loops replace: every bound, the worst torque sample and the verdict must be equal bit for
bit, at durations on both sides of each blend's feasibility edge, for a payload and for a device
with a load spring (its F_L varies with X).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tsa_topp import Limits, TSAParams, Transition, compiled
from tsa_topp.online import AtlasSpec, SampledCheck, get_atlas

COARSE = AtlasSpec(positions=2, strokes=4)

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not installed: the numpy path is all there is")


def _random_moves(params: TSAParams, top: float, n: int, seed: int) -> list[Transition]:
    """``n`` moves with ends in [1 mm, top], 30 % of them short strokes (as the soak's)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        a, b = rng.uniform(1e-3, top, 2)
        if rng.uniform() < 0.3:
            b = a + np.copysign(np.exp(rng.uniform(np.log(1e-5), np.log(5e-4))), b - a)
        if 1e-3 <= b <= top and abs(b - a) > 1e-6:
            out.append(Transition(float(a), float(b), params=params))
    return out


def _judged(check: SampledCheck, durations) -> list:
    return [(r.passed, r.bounds, r.torque_worst) for r in map(check, durations)]


@pytest.mark.parametrize("params", [TSAParams(), replace(TSAParams(), load_stiffness=200.0, load_free_contraction=0.01)],
                         ids=["payload", "load-spring"])
def test_the_compiled_check_gives_the_numpy_path_bit_for_bit(params):
    at = get_atlas(params, Limits(), 0.05, COARSE)
    cases = 0
    top = min(hi for _, hi in at.ranges)
    verdicts = set()
    for tr in _random_moves(params, top, 60, seed=23):
        blend = at.blend(tr)
        if blend is None:
            continue
        durations = blend.duration * np.linspace(0.6, 1.4, 9)
        with compiled.using("always"):
            fast = SampledCheck(tr, blend.coeffs)
            got = _judged(fast, durations)
        with compiled.using("never"):
            slow = SampledCheck(tr, blend.coeffs)
            reference = _judged(slow, durations)
        # the samples themselves, and their path terms
        for a, b in zip(fast.samples + fast.path_terms, slow.samples + slow.path_terms):
            assert np.array_equal(a, b), tr
        assert got == reference, tr
        cases += len(durations)
        verdicts |= {c[0] for c in got}
    assert cases >= 400 and verdicts == {True, False}


def test_a_sample_that_is_not_finite_is_judged_by_the_numpy_pass():
    # a duration of 0 makes every rate infinite: the compiled extremes would skip the NaNs, numpy's
    # propagate them; the check gives numpy's answer (not passed, NaN bounds), not the loop's
    tr = Transition(5e-3, 30e-3)
    blend = get_atlas(TSAParams(), Limits(), 0.05, COARSE).blend(tr)
    with np.errstate(all="ignore"), compiled.using("always"):
        res = SampledCheck(tr, blend.coeffs)(0.0)
    assert not res.passed
    assert any(np.isnan(v) for v in res.bounds.values())


def test_the_compiled_rest_errors_are_the_numpy_ones():
    # the blends of random moves, and the same made to fail: a reversing piece, a jump at a break,
    # a goal missed, a NaN; every one of the seven errors equal (and so every verdict)
    from tsa_topp import kernels
    from tsa_topp.online.check import rest_to_rest_errors, rest_to_rest_problems

    at = get_atlas(TSAParams(), Limits(), 0.05, COARSE)
    top = min(hi for _, hi in at.ranges)
    rng = np.random.default_rng(5)
    cases, failing = 0, 0
    for tr in _random_moves(TSAParams(), top, 40, seed=31):
        blend = at.blend(tr)
        if blend is None:
            continue
        for change in range(5):
            c = blend.coeffs.copy()
            k = int(rng.integers(1, c.shape[1] - 1))
            if change == 1:
                c[2, k] = -abs(c[2, k]) - 1e-3
            elif change == 2:
                c[3, k] += 1e-6
            elif change == 3:
                c[3, -1] += 1e-3
            elif change == 4:
                c[0, k] = np.nan
            got = np.empty(7)
            kernels.rest_errors(c, tr.delta, blend.duration, got)
            want = np.array([float(e) for e in rest_to_rest_errors(c, tr.delta, blend.duration)])
            assert np.array_equal(got, want, equal_nan=True), (tr, change, got, want)
            with compiled.using("always"):
                fast = rest_to_rest_problems(c, tr.delta, blend.duration)
            with compiled.using("never"):
                assert fast == rest_to_rest_problems(c, tr.delta, blend.duration)
            cases += 1
            failing += bool(fast)
    assert cases >= 100 and 0 < failing < cases
