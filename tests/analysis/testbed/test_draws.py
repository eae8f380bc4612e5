"""Realizations: seeded, independent of how they are batched, the nominal draw is the plain run,
spreads and censored κ_t as defined."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tsa_topp import InvalidParameterError, Transition, plan_phase_plane
from tsa_topp.analysis.testbed.draws import Draws, spread, track_chains, track_draws
from tsa_topp.analysis.testbed.facts import Rig, quintic
from tsa_topp.analysis.testbed.metrics import kappa_t_bound
from tsa_topp.analysis.testbed.simulate import track

TRAJ = quintic(Transition(5e-3, 12e-3), 0.3)


@pytest.mark.parametrize("kw", [dict(count=0), dict(count=2.5), dict(seed=-1), dict(encoder_noise=-0.1),
                                dict(start_offset=math.nan), dict(jitter=-1.0)])
def test_bad_draws_are_refused(kw):
    with pytest.raises(InvalidParameterError):
        Draws(**kw)


def test_a_draw_does_not_depend_on_its_batch():
    rig = Rig()
    four = track_draws(TRAJ, Draws(4, seed=3), hold=0.2, **rig.options())
    # the same draws as two chains side by side: each lane of draw d is draw d of the single batch
    two = track_chains({"a": [TRAJ], "b": [TRAJ]}, {"a": [0.2], "b": [0.2]}, Draws(4, seed=3), **rig.options())
    for d in range(4):
        for name in ("a", "b"):
            assert np.array_equal(two[name][d][0].X, four[d].X)
            assert np.array_equal(two[name][d][0].command, four[d].command)
    # draws differ from one another, and a seed is a seed
    assert not np.array_equal(four[0].X_meas, four[1].X_meas)
    again = track_draws(TRAJ, Draws(4, seed=3), hold=0.2, **rig.options())
    assert all(np.array_equal(a.X, b.X) for a, b in zip(four, again))
    other = track_draws(TRAJ, Draws(4, seed=4), hold=0.2, **rig.options())
    assert not np.array_equal(other[0].X, four[0].X)


def test_the_draws_change_what_they_say():
    rig = Rig()
    r = track_draws(TRAJ, Draws(3, encoder_noise=2.0, start_offset=0.0, jitter=0.0), hold=0.1, **rig.options())[0]
    q = rig.sensors().linear_resolution
    # readings are counts of the encoder, and the noise moves them by a few counts
    assert np.allclose(r.X_meas / q, np.round(r.X_meas / q), atol=1e-6)
    assert 0.5 * q < np.std(r.X_meas - r.X) < 4 * q
    off = track_draws(TRAJ, Draws(3, encoder_noise=0.0, start_offset=18e-6, jitter=0.0), hold=0.1, **rig.options())
    starts = [x.X[0] - TRAJ.transition.start for x in off]
    assert all(abs(s) <= 18e-6 for s in starts) and len(set(starts)) == 3


def test_the_nominal_draw_is_the_plain_run():
    rig = Rig()
    bang = plan_phase_plane(Transition(5e-3, 30e-3))
    one = track_draws(bang, Draws.nominal(), **rig.options())[0]
    plain = track(bang, **rig.options())
    assert np.array_equal(one.X, plain.X) and np.array_equal(one.torque, plain.torque)
    assert one.metrics == plain.metrics


def test_spread_is_the_median_and_the_5_95_interval():
    sp = spread([float(v) for v in range(1, 21)] + [math.nan], censored=2)
    # numpy's linear percentile of 1..20: p5 at 0.95 of the first gap, p95 at 0.05 before the last
    assert (sp.median, sp.low, sp.high) == pytest.approx((10.5, 1.95, 19.05))
    assert (sp.count, sp.censored, sp.undefined) == (21, 2, 1)
    assert sp.contains(10.0) and not sp.contains(20.0)
    assert math.isnan(spread([math.nan]).median) and spread([math.nan]).text() == "n/a"


def _censored(res):
    m = dataclasses.replace(res.metrics, settling_time_s=math.nan, settled=False)
    return dataclasses.replace(res, metrics=m)


def test_kappa_t_with_censored_moves_is_a_bound():
    rig = Rig()
    a, b = (track(TRAJ, hold=0.5, **rig.options()) for _ in range(2))
    v, kind = kappa_t_bound([a], [b])
    assert kind == "exact" and v == pytest.approx(a.metrics.settling_time_s / b.metrics.settling_time_s)
    v, kind = kappa_t_bound([_censored(a)], [b])
    assert kind == "lower" and v == pytest.approx(a.metrics.record_s / b.metrics.settling_time_s)
    assert kappa_t_bound([a], [_censored(b)])[1] == "upper"
    v, kind = kappa_t_bound([_censored(a)], [_censored(b)])
    assert kind == "undefined" and math.isnan(v)
