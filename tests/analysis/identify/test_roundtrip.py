"""The round trip against a known truth: hidden devices ±30 % around the reference, the excitation
run on the simulated rig built from each, identified from the log only. The expected values are the
hidden parameters; nothing the fit computes is compared with itself."""
from __future__ import annotations

import dataclasses

import pytest

from tsa_topp import Limits, TSAParams, Transition, load_toml, save_toml, verify
from tsa_topp.analysis import registry
from tsa_topp.analysis.identify.experiments import ExcitationSpec, excitation
from tsa_topp.analysis.identify.fit import FIT_FIELDS, FitOptions, identify
from tsa_topp.analysis.identify.planning import planning_margin
from tsa_topp.analysis.identify.roundtrip import hidden_devices, round_trip
from tsa_topp.analysis.identify.simulated import LogSensors, rig_log, track_plan

GOAL = {f: 0.05 for f in FIT_FIELDS} | {"length": 0.01, "radius": 0.01}


@pytest.fixture(scope="module")
def trips(short_plan):
    return [round_trip(truth, short_plan, seed=k) for k, truth in enumerate(hidden_devices(3, seed=11))]


def test_every_parameter_within_the_goal_on_hidden_devices(trips):
    for rt in trips:
        assert not rt.result.unidentified
        for f in FIT_FIELDS:
            assert abs(rt.errors[f]) <= GOAL[f], (f, rt.errors[f], rt.truth)


def test_the_intervals_hold_the_truth(trips):
    covered = [c for rt in trips for c in rt.covered.values()]
    assert sum(covered) >= 0.85 * len(covered), [rt.covered for rt in trips]


def test_the_published_device_identifies_back(short_plan):
    rt = round_trip(TSAParams(), short_plan, seed=5, sensors=LogSensors(load_cell=False))
    for f in FIT_FIELDS:
        assert abs(rt.errors[f]) <= GOAL[f], (f, rt.errors[f])


def test_one_slow_sweep_names_what_it_cannot_tell_apart(short_plan):
    p = TSAParams()
    results = track_plan(short_plan.moves[:1], short_plan.rests[:1], p, feedback="motor", seed=1)
    res = identify([rig_log(results)])
    # one way up, slowly: the string's stretch under one friction sign and the helix's length
    # and radius move X(θ) alike, and the rotor barely accelerates
    assert {"length", "radius"} <= set(res.unidentified)
    assert res.params.length == p.length and res.params.radius == p.radius   # kept, not guessed
    assert res.estimates["length"].status == "not identified"
    assert any("cannot tell apart" in w and "length" in w for w in res.warnings)
    assert any("inertia is poorly determined" in w for w in res.warnings)


def test_a_known_parameter_is_kept(short_plan):
    truth = hidden_devices(1, seed=4)[0]
    log = rig_log(track_plan(short_plan.moves, short_plan.rests, truth, feedback="motor", seed=2))
    res = identify([log], options=FitOptions(known={"mass": truth.mass}))
    assert res.params.mass == truth.mass and res.estimates["mass"].status == "known"
    assert abs(res.params.inertia / truth.inertia - 1) <= 0.05


def test_identified_plans_pass_verify_on_the_hidden_device(trips, tmp_path):
    rt = trips[0]
    margin = planning_margin(rt.result, Limits(), samples=16)
    path = tmp_path / "id.toml"
    save_toml(path, rt.result.params, margin.limits)
    params, limits = load_toml(path)   # the file loads as --params does
    a, b = 5e-3, 30e-3
    plan = registry.plan(Transition(a, b, params, limits), "phase-plane")
    assert verify(plan, Transition(a, b, rt.truth, Limits())).feasible
    # without the back-off the time-optimal plan rides the limits of the estimate, not the truth's
    assert margin.margin > 0 and margin.feasible_backed == 1.0


def test_hidden_devices_are_seeded_and_spread():
    a, b = hidden_devices(4, seed=1), hidden_devices(4, seed=1)
    assert a == b and a != hidden_devices(4, seed=2)
    p0 = TSAParams()
    for d in a:
        for f in FIT_FIELDS:
            assert 0.7 <= getattr(d, f) / getattr(p0, f) <= 1.3
    assert dataclasses.replace(a[0]) == a[0]
