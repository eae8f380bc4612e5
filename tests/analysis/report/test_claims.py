""":mod:`tsa_topp.analysis.report.claims` and the quantile bounds of :mod:`.closed_loop`, on numbers
written out by hand."""
from __future__ import annotations

import json

from tsa_topp.analysis.report import closed_loop
from tsa_topp.analysis.report.claims import claim_counts, kappa_t_holds, record_differences

def test_bounds_and_claims_on_bounds():
    # which quantiles of R = 16 values read a censored one (numpy's linear interpolation reads the
    # sorted values at floor and ceil of q (R - 1)): written out by hand
    assert closed_loop.quantile_bounds(16, 0) == [False, False, False]
    assert closed_loop.quantile_bounds(16, 1) == [False, False, True]     # p95 at 14.25: reads value 15
    assert closed_loop.quantile_bounds(16, 7) == [False, False, True]     # median at 7.5: values 7 and 8
    assert closed_loop.quantile_bounds(16, 8) == [False, True, True]
    assert closed_loop.quantile_bounds(16, 16) == [True, True, True]
    assert closed_loop.kappa_t_kind({"exact": 3, "lower": 1, "upper": 0, "undefined": 0}) == "lower"
    assert closed_loop.kappa_t_kind({"exact": 3, "lower": 0, "upper": 1, "undefined": 0}) == "upper"
    assert closed_loop.kappa_t_kind({"exact": 3, "lower": 0, "upper": 0, "undefined": 1}) == "mixed"
    lower, upper = {"exact": 1, "lower": 1, "upper": 0, "undefined": 0}, {"exact": 1, "lower": 0, "upper": 1, "undefined": 0}
    assert [kappa_t_holds(1.2, lower), kappa_t_holds(0.9, lower), kappa_t_holds(0.9, upper),
            kappa_t_holds(1.2, upper), kappa_t_holds(1.2, None), kappa_t_holds(None, lower)] == \
        [True, None, False, None, True, None]
    recs = [{"kappa": {"s": {"kappa_t": 1.2, "kappa_t_kinds": lower}}},
            {"kappa": {"s": {"kappa_t": 1.2, "kappa_t_kinds": upper}}},     # not decided: left out
            {"kappa": {"s": {"kappa_t": 0.8, "kappa_t_kinds": upper}}}]
    assert claim_counts(recs, "s", "b")["settles sooner"] == [1, 2]


def test_a_stored_default_that_is_not_this_run_is_said():
    stored = {"draws": 16, "kappa": {"s": {"kappa_t": 3.708, "kappa_P": 1.7}},
              "longest": {"s": {"settling_time_s": 0.118, "tension_min_N": 2.0}}}
    mine = json.loads(json.dumps(stored))
    assert record_differences(stored, mine) == []
    mine["kappa"]["s"]["kappa_t"] = 3.768
    mine["longest"]["s"]["tension_min_N"] = 2.0 * (1 + 1e-12)       # the last bits: the same value
    mine["longest"]["s"]["settling_time_s"] = 0.117
    assert record_differences(stored, mine) == ["κ_t of s 3.708 stored, 3.768 here",
                                                "actual t_f [s] on the longest move of s 0.118 stored, 0.117 here"]
    mine["draws"] = 4
    assert record_differences(stored, mine)[0] == "draws 16 stored, 4 here"
