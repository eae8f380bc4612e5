"""The rig facts F1–F4 computed by code, the default-choosing rule, and the stored calibration.

The full sweep is ``tsa-topp calibrate`` (tens of minutes); these tests run the facts on a few
configurations and check the stored result against the code that produced it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tsa_topp import TSAParams, Transition, plan_phase_plane
from tsa_topp.analysis import registry
from tsa_topp.analysis.testbed import calibration
from tsa_topp.analysis.testbed.calibration import choose_default
from tsa_topp.analysis.testbed.metrics import friction_deadband
from tsa_topp.analysis.testbed.controller import ReferenceGains
from tsa_topp.analysis.testbed.estimators import VelocityEstimator
from tsa_topp.analysis.testbed.facts import (RIPPLE_LIMIT, TRACKING_LIMIT, Rig, chatter, check, fact_f1, fact_f2_f3,
                                             fact_f4)

pytestmark = pytest.mark.xdist_group("calibration")   # share the plans of the sequence in one worker

STORED = calibration.load()


@pytest.fixture(scope="module")
def plans():
    """Every registered planner's plans of the reference sequence (as F4 and the report use them)."""
    from tsa_topp import Limits

    return calibration._sequence_plans(TSAParams(), Limits())[0]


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
    rec = check(Rig(units="mm-mNm", estimator=VelocityEstimator(), damping_ratio=0.4))
    assert rec["fails"] == "F2"
    f = rec["f2_f3"]
    assert f["ripple_moving_Nm"] > 5 * RIPPLE_LIMIT and f["saturated_samples"] > 0
    assert f["f3"]                                          # it does track closely: F2 is what fails


def test_soft_reading_fails_f3():
    rec = fact_f2_f3(Rig(units="mNm-Jm"))
    assert rec["f2"] and not rec["f3"] and rec["max_error_m"] > TRACKING_LIMIT
    assert rec["holds_run"] == 1                            # stopped after the first move (verdict known)


def test_f4_settles_or_names_the_move_that_does_not():
    bang = [plan_phase_plane(Transition(12e-3, 20e-3))]
    ok, tracks = fact_f4(Rig(), {"phase-plane": bang})
    assert ok["pass"] and tracks["phase-plane"][0].metrics.settled and ok["worst_end_ratio"] < 1.0
    # with twice the identified Coulomb friction the stiction dead band of the loop is far wider
    # than this move's 2 % band: the payload is held outside it
    assert friction_deadband(20e-3, Rig().gains(), TSAParams(motor_coulomb=2 * 1.97e-3, payload_coulomb=2 * 2.11)) \
        > 2 * tracks["phase-plane"][0].metrics.band_m
    bad, runs = fact_f4(Rig(coulomb_scale=2.0), {"phase-plane": bang})
    assert not bad["pass"] and bad["failures"][0].startswith("phase-plane move 1 (12→20 mm): not settled")
    assert not runs["phase-plane"][0].metrics.settled and bad["worst_end_ratio"] > 1.0


def test_default_rig_meets_every_fact(plans):
    # F1–F4 of the default configuration, by the code the calibration runs (every planner, every move)
    rig = Rig()
    assert fact_f1(rig)["pass"]
    f23 = fact_f2_f3(rig)
    assert f23["f2"] and f23["f3"] and f23["holds_run"] == 3
    rec, tracks = fact_f4(rig, plans, stop_early=False)
    assert rec["pass"], rec["failures"]
    assert set(tracks) == set(registry.planner_names())
    assert all(r.metrics.settled for runs in tracks.values() for r in runs)
    if STORED is not None:   # and the stored comparison of the default configuration is these runs'
        d = STORED["default"]["configuration"]
        stored = next(c["comparison"] for c in STORED["admissible"]["configurations"]
                      if {k: c[k] for k in calibration.GRID} == d)
        now = calibration.comparison(tracks, longest=STORED["meta"]["longest_index"])
        # The same code on two machines (2026-12: this sandbox vs CI) gave settling 0.757 vs 0.758 s and
        # RMS power 11.11764 vs 11.11797 W on unchanged plans: floating-point noise moves the 1 kHz
        # record's discrete events (a stiction stop, the first sample in the band) by a sample. So the
        # times are compared to two control periods and the continuous quantities to 1e-3 — still an
        # order of magnitude tighter than what a stale calibration shows (ocp-jerk overshoot 1.3 %).
        for name, row in stored["longest"].items():
            for key, value in row.items():
                tol = dict(abs=2.5e-3) if key.endswith("_time_s") else dict(rel=1e-3, abs=1e-9)
                assert now["longest"][name][key] == pytest.approx(value, **tol), (name, key)
        # Over the chained sequence κ_P moved by up to 1 % and κ_t by up to 28 % between those machines
        # (docs/testbed.md §7: κ_t hinges on whether stiction stops a move inside the band or just
        # outside): κ_P is compared to 3 %, κ_t only for being defined where it was.
        for name, k in stored["kappa"].items():
            assert now["kappa"][name]["kappa_P"] == pytest.approx(k["kappa_P"], rel=3e-2), name
            assert math.isfinite(now["kappa"][name]["kappa_t"]) == (k["kappa_t"] is not None), name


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
