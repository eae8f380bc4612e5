"""The rig facts F1–F4 computed by code, the default-choosing rule, and the stored calibration.

The full sweep is ``tsa-topp calibrate`` (tens of minutes); these tests run the facts on a few
configurations and check the stored result against the code that produced it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp import TSAParams, Transition, model, plan_phase_plane
from tsa_topp.analysis import registry
from tsa_topp.analysis.testbed import calibration
from tsa_topp.analysis.testbed.calibration import choose_default
from tsa_topp.analysis.testbed.metrics import friction_deadband, settling_band
from tsa_topp.analysis.testbed.controller import ReferenceGains
from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp.analysis.testbed.draws import Draws
from tsa_topp.analysis.testbed.facts import (MARGIN, RIPPLE_LIMIT, TRACKING_LIMIT, Rig, chatter, check, deadband_bound,
                                             fact_f1, fact_f2_f3, fact_f4)

pytestmark = pytest.mark.xdist_group("calibration")   # share the plans of the sequence in one worker

STORED = calibration.load()


@pytest.fixture(scope="module")
def plans():
    """Every registered planner's plans of the reference sequence (as F4 and the report use them)."""
    from tsa_topp import Limits

    return calibration.sequence_plans(TSAParams(), Limits())[0]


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
    assert sat == 3
    assert ripple == pytest.approx(math.sqrt((50e-3**2 + 100e-3**2 + 100e-3**2) / 3))
    assert chatter(np.full(10, 1e-3), 50e-3) == (0, 0.0)


def test_f1_judges_the_loop_with_its_estimator():
    assert fact_f1(Rig())["pass"]
    si = fact_f1(Rig(units="SI"))                         # every N·m reading is unstable
    assert not si["pass"] and si["worst_radius"] > 1.0
    # the consistent reading with the Kalman filter: unstable at low string damping
    low = fact_f1(Rig(units="mm-mNm", damping_ratio=0.1))
    assert not low["pass"]


def test_raw_difference_with_the_consistent_reading_fails_f2():
    # one 18 µm count differenced at 1 kHz is tens of mN·m through D_X: chatter
    rec = check(Rig(units="mm-mNm", estimator=VelocityEstimator(), damping_ratio=0.4), draws=Draws(2))
    assert rec["fails"] == "F2"
    f = rec["f2_f3"]
    assert f["ripple_max_Nm"] > 5 * RIPPLE_LIMIT and f["saturated_samples"] > 0
    assert f["draws"] == 2 and len(f["ripple_Nm"]) == 2


def test_soft_reading_fails_f3():
    rec = fact_f2_f3(Rig(units="mNm-Jm"), Draws(2))
    assert rec["f2"] and not rec["f3"] and rec["max_error_m"] > TRACKING_LIMIT
    assert rec["f3_margin"] < 0


def test_deadband_bound_by_hand():
    # the plant's dead band (its Coulomb levels × stiction) against each move's band, no simulation
    p, tr = TSAParams(), Transition(20e-3, 5e-3)
    J = float(model.jacobian(p, 5e-3))
    deadband = (p.motor_coulomb + J * p.payload_coulomb) / (0.3e-3 / J + 3e4 * J)     # mm-mNm gains
    assert settling_band(tr) == pytest.approx(max(0.02 * 15e-3, deadband), rel=1e-12)
    for c, s, ok in ((1.0, 1.0, True), (0.75, 1.25, True), (1.0, 1.25, False), (2.0, 1.0, False)):
        rec = deadband_bound(Rig(coulomb_scale=c, stiction_ratio=s), [tr])
        assert rec["ratio"] == pytest.approx(c * s * deadband / settling_band(tr), rel=1e-9)
        assert rec["pass"] is ok
    # a weak gain reading's dead band is far wider than any move's band
    assert not deadband_bound(Rig(units="mNm-Jm"), [tr])["pass"]


def test_f4_settles_or_names_the_move_that_does_not():
    bang = [plan_phase_plane(Transition(20e-3, 5e-3))]
    ok, runs = fact_f4(Rig(coulomb_scale=0.5), {"phase-plane": bang}, Draws(4))
    assert ok["pass"] and ok["draws"] == 4 and ok["worst_end_ratio"] < 1.0 - MARGIN and ok["unsettled"] == 0
    assert len(runs["phase-plane"]) == 4 and all(ch[0].metrics.settled for ch in runs["phase-plane"])
    # with twice the identified Coulomb friction the loop's dead band is twice the move's band
    # (the bound refuses it before any simulation): the payload is held outside the band on every draw
    assert not deadband_bound(Rig(coulomb_scale=2.0), [bang[0].transition])["pass"]
    bad, runs = fact_f4(Rig(coulomb_scale=2.0), {"phase-plane": bang}, Draws(4))
    assert not bad["pass"] and bad["failures"][0].startswith("phase-plane draw 0 move 1 (20→5 mm): not settled")
    assert bad["worst_end_ratio"] > 1.5 and bad["unsettled"] == 4


def test_default_rig_meets_every_fact(plans):
    # F1–F4 of the default configuration over the draws, by the code the calibration runs (every
    # planner, every move, every draw, with the margins)
    rig = Rig()
    rec = check(rig, plans, Draws())
    assert rec["admissible"], rec
    assert rec["f2_f3"]["f2_margin"] >= MARGIN and rec["f2_f3"]["f3_margin"] >= MARGIN
    assert rec["f4"]["margin"] >= MARGIN and rec["f4"]["unsettled"] == 0
    if STORED is not None:   # and the stored comparison of the default configuration is these runs'
        d = STORED["default"]["configuration"]
        stored = next(c["comparison"] for c in STORED["admissible"]["configurations"]
                      if {k: c[k] for k in calibration.GRID} == d)
        _, runs = fact_f4(rig, plans, Draws())
        assert set(runs) == set(registry.planner_names())
        now = calibration.comparison_draws(runs, longest=STORED["meta"]["longest_index"])
        # The same draws on another machine differ in their last bits, which move a stiction stop
        # or the first sample in the band: each median of this run lies within the stored
        # interval (and the stored median within this run's), widened by one control period for
        # the times and by 1e-9 relative for the rest.
        for name, row in stored["longest"].items():
            for key, value in row.items():
                lo, hi = stored["longest_spread"][name][key]
                pad = 1e-3 if key.endswith("_time_s") else 1e-9 * max(abs(lo), abs(hi), 1e-12)
                assert lo - pad <= now["longest"][name][key] <= hi + pad, (name, key)
        for name, k in stored["kappa"].items():
            for key in ("kappa_t", "kappa_P"):
                lo, hi = stored["kappa_spread"][name][key]
                assert lo - 1e-9 <= now["kappa"][name][key] <= hi + 1e-9, (name, key)


def test_rule_on_a_made_up_admissible_set():
    base = {"units": "mm-mNm", "estimator": "kalman-0.03", "stiction_ratio": 1.0}
    adm = ([dict(base, damping_ratio=z, stiffness_scale=1.0, coulomb_scale=0.5) for z in (0.25, 0.3, 0.35, 0.4, 0.5)]
           + [dict(base, damping_ratio=0.3, stiffness_scale=1.0, coulomb_scale=0.5, stiction_ratio=1.25),
              dict(base, damping_ratio=0.3, stiffness_scale=0.75, coulomb_scale=0.5)]
           + [dict(base, estimator="kalman-0.1", damping_ratio=0.3, stiffness_scale=1.0, coulomb_scale=1.0)])
    got = choose_default(adm)
    # the pair with most configurations (kalman-0.03: 7), nearest the identified scales (×1, ×0.5:
    # |log| sum 0.69 against 0.98 for ×0.75, ×0.5), the middle of its damping window (0.25 … 0.5 ->
    # 0.35), then of its stiction ratios there (only 1)
    assert got == {"units": "mm-mNm", "estimator": "kalman-0.03", "damping_ratio": 0.35, "stiffness_scale": 1.0,
                   "coulomb_scale": 0.5, "stiction_ratio": 1.0}
    assert choose_default([]) is None
    # a pair nearer the identified values in both scales wins step 2 even against a wider window
    near = choose_default(adm[:5] + [dict(base, damping_ratio=0.3, stiffness_scale=0.75, coulomb_scale=0.75)])
    assert (near["stiffness_scale"], near["coulomb_scale"], near["damping_ratio"]) == (0.75, 0.75, 0.3)


@pytest.mark.skipif(STORED is None, reason="no stored calibration (run tsa-topp calibrate)")
def test_stored_calibration_is_the_codes():
    meta = STORED["meta"]
    grid = meta["grid"]
    # the sweep covers the ranges of the unknowns
    assert min(grid["stiffness_scale"]) <= 0.5 and max(grid["stiffness_scale"]) >= 3.0
    assert min(grid["coulomb_scale"]) <= 0.5 and max(grid["coulomb_scale"]) >= 2.0
    assert min(grid["stiction_ratio"]) <= 1.0 and max(grid["stiction_ratio"]) >= 1.5
    assert set(grid["units"]) == set(calibration.GRID["units"]) and "kalman-0.03" in grid["estimator"]
    assert meta["planners"] == registry.planner_names()
    rows = calibration.configuration_rows(STORED)
    n = math.prod(len(v) for v in grid.values())
    assert len(rows) == n and STORED["admissible"]["count"] == sum(r["fails"] is None for r in rows)
    assert STORED["admissible"]["count"] == len(STORED["admissible"]["configurations"])
    # the default is chosen by the rule from the stored admissible set, and it is the code's default
    d = STORED["default"]["configuration"]
    assert d == choose_default(STORED["admissible"]["configurations"], {k: tuple(v) for k, v in grid.items()})
    rig = Rig()
    assert (rig.units, rig.damping_ratio, rig.stiffness_scale, rig.coulomb_scale, rig.stiction_ratio) == \
        (d["units"], d["damping_ratio"], d["stiffness_scale"], d["coulomb_scale"], d["stiction_ratio"])
    assert calibration.estimator_named(d["estimator"]) == rig.estimator
    assert d in [{k: c[k] for k in calibration.GRID} for c in STORED["admissible"]["configurations"]]
