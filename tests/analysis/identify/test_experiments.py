"""The excitation plan: every move verified under the identification limits, the CSV read back exactly."""
from __future__ import annotations

import numpy as np
import pytest

from tsa_topp import InvalidParameterError, Limits, TSAParams, Transition, verify
from tsa_topp.analysis.identify.experiments import ExcitationSpec, read_plan


def test_every_move_is_verified_monotone_and_keeps_the_backed_off_limits(short_plan):
    p, lim = TSAParams(), Limits()
    assert short_plan.feasible and short_plan.kinds[:2] == ("sweep", "sweep")
    assert short_plan.duration <= short_plan.spec.duration
    for move, kind in zip(short_plan.moves, short_plan.kinds):
        tr = move.transition
        # judged independently here against the limits the spec promises (not the plan's own reports)
        floor = max(lim.min_tension, 0.6 * (p.mass * p.gravity))
        judge = tr if kind == "sweep" else Transition(tr.start, tr.goal, p, Limits(0.6 * lim.max_torque,
                                                                                   0.6 * lim.max_speed, floor))
        assert verify(move, judge).feasible
        assert 0.01 * p.length - 1e-12 <= min(tr.start, tr.goal) and max(tr.start, tr.goal) <= 0.15 * p.length + 1e-12


def test_the_csv_reads_back_as_the_same_moves(short_plan, tmp_path):
    path = tmp_path / "plan.csv"
    rows = short_plan.to_csv(path)
    assert rows == int(round(short_plan.duration * 1000)) + 1
    moves, rests = read_plan(path)
    assert len(moves) == len(short_plan.moves)
    for a, b, ra, rb in zip(short_plan.moves, moves, short_plan.rests, rests):
        assert b.duration == pytest.approx(a.duration, abs=1e-9) and rb == pytest.approx(ra, abs=1e-9)
        t = np.linspace(0.0, a.duration, 37)
        np.testing.assert_allclose(b.evaluate(t).X, a.evaluate(t).X, atol=1e-9)
        np.testing.assert_allclose(b.evaluate(t).Xdd, a.evaluate(t).Xdd, atol=1e-5)


def test_a_plan_csv_without_the_columns_is_refused(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("t_s,X_m\n0,0.005\n0.001,0.005\n")
    with pytest.raises(InvalidParameterError, match="missing column"):
        read_plan(path)


def test_spec_out_of_range_is_refused():
    with pytest.raises(InvalidParameterError, match="operating range"):
        ExcitationSpec(low=0.1, high=0.4)
    with pytest.raises(InvalidParameterError, match="duration"):
        ExcitationSpec(duration=5.0, sweep_s=3.0)
