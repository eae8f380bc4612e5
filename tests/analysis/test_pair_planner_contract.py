"""One contract for every registered pair planner (tests/pair_contract.py), over generated pair problems.

A pair planner joins these tests by registering in :data:`tsa_topp.analysis.registry.PAIR_PLANNERS`.
The problems come from the pair problem space of tests/problems.py (random moves, limits, pulley
radius, X⁰, gravity on and off, different strings, T_max); the long run over the same space is
``python -m tests.pair_soak`` (``make soak-pair``). The in-suite examples are derandomized.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from tsa_topp import InfeasibleTransitionError, PlannerError, TSAToppError
from tsa_topp.analysis import registry

from ..contract import TimeBound
from ..pair_contract import PAIR_ORDERINGS, pair_time_bound, run_pair_planner
from ..problems import (pair_edge_cases, pair_problem_strategy, pair_reference_cases, pair_transition,
                        reference_pair_transitions)
from ..tsa_topp.pair.test_trajectory import slow_move

PLANNERS = registry.pair_planner_names()
#: examples per planner: an OCP example builds and compiles its NLP for the random pair (~2–3 s),
#: the exact planners plan in ~0.3 s; the pair soak (tests/pair_soak.py) carries the breadth
_EXAMPLES = {"phase-plane": 8, "toppra-min-tension": 8, "ocp": 3, "ocp-jerk": 3}
_OCP = pytest.mark.xdist_group("pair-ocp")  # one worker: the NLPs built for the default pair are reused


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _mark(name: str):
    return pytest.param(name, marks=_OCP) if name.startswith("ocp") else name


def _build(problem):
    try:
        return problem.build()
    except TSAToppError:  # the user's error, not the planner's: tests/analysis/test_bad_inputs.py
        return None


def _bound(tr):
    try:
        return pair_time_bound(tr)
    except TSAToppError:
        return None  # the phase plane refuses it: every planner must refuse or plan verifiably


@pytest.mark.parametrize("name", [_mark(n) for n in PLANNERS])
def test_every_pair_planner_plans_verifiably_or_refuses_with_a_typed_error(name):
    @_settings(_EXAMPLES[name])
    @given(problem=pair_problem_strategy())
    def check(problem):
        tr = _build(problem)
        if tr is None:
            return
        out = run_pair_planner(name, tr, _bound(tr))
        assert out.kind != "violation", f"{problem.label}: {out.problems}"

    check()


@pytest.mark.parametrize("case", list(pair_reference_cases()) + list(pair_edge_cases()))
@pytest.mark.parametrize("name", [_mark(n) for n in PLANNERS])
def test_every_pair_planner_plans_the_reference_and_edge_cases(name, case):
    tr = {**pair_reference_cases(), **pair_edge_cases()}[case]
    out = run_pair_planner(name, tr, pair_time_bound(tr))
    assert out.kind == "planned", f"{case}: {out.kind} {out.error} {out.message} {out.problems}"


@_OCP
@_settings(3)
@given(problem=pair_problem_strategy())
def test_pair_planners_agree_on_the_time_ordering(problem):
    tr = _build(problem)
    if tr is None:
        return
    bound = _bound(tr)
    t = {}
    for name in PLANNERS:
        out = run_pair_planner(name, tr, bound)
        assert out.kind != "violation", f"{problem.label}: {name} {out.problems}"
        if out.kind == "planned":
            t[name] = out.duration
    for fast, slow, slack in PAIR_ORDERINGS:
        if fast in t and slow in t:
            assert t[slow] >= t[fast] * (1.0 - slack), f"{problem.label}: t_f({slow}) < t_f({fast})(1 - {slack}): {t}"


@pytest.mark.parametrize("name", [_mark(n) for n in PLANNERS])
def test_same_problem_twice_gives_the_same_plan(name):
    a, b = (registry.plan_pair(reference_pair_transitions()[1], name) for _ in range(2))
    assert abs(a.duration - b.duration) <= 1e-9 * a.duration
    t = np.linspace(0.0, a.duration, 300)
    assert np.max(np.abs(a.evaluate(t).q - b.evaluate(t).q)) < 1e-9
    assert np.max(np.abs(a.evaluate(t).tension_2 - b.evaluate(t).tension_2)) < 1e-6


# --------------------------------------------------------------------------- the judge itself
def _fake(monkeypatch, behaviour):
    monkeypatch.setitem(registry.PAIR_PLANNERS, "fake", registry.PlannerSpec("fake", behaviour, (), "test double"))


def _raise(exc):
    def planner(tr):
        raise exc
    return planner


@pytest.mark.parametrize("behaviour, problem", [
    (lambda tr: None, "returned NoneType"),
    (lambda tr: slow_move(tr, 0.03), "verify_pair: "),  # far too fast: torques broken
    (_raise(RuntimeError("solver crashed")), "raw RuntimeError"),
    (_raise(PlannerError("")), "message names nothing"),
    (_raise(InfeasibleTransitionError("no\ngood")), "message names nothing"),
], ids=["none", "infeasible", "raw", "empty-message", "two-lines"])
def test_the_pair_contract_flags_what_it_forbids(monkeypatch, behaviour, problem):
    _fake(monkeypatch, behaviour)
    out = run_pair_planner("fake", reference_pair_transitions()[0], None)
    assert out.kind == "violation" and any(problem in p for p in out.problems), out


def test_the_pair_contract_accepts_a_named_refusal_and_flags_a_plan_beating_t_f_star(monkeypatch):
    _fake(monkeypatch, _raise(InfeasibleTransitionError("holding torque_1 at the goal is 40 mN·m")))
    assert run_pair_planner("fake", reference_pair_transitions()[0], None).kind == "refused"
    tr = reference_pair_transitions()[0]
    slow = slow_move(tr, 1.0)
    _fake(monkeypatch, lambda t: slow)
    assert run_pair_planner("fake", tr, None).kind == "planned"
    out = run_pair_planner("fake", tr, TimeBound(1.2, 1.2))
    assert out.kind == "violation" and "below the pair's t_f* lower bound" in out.problems[0]


def _no_gravity(tr):
    from tsa_topp.pair import PairTransition

    return PairTransition(tr.start, tr.goal, replace(tr.params, gravity_torque=0.0), tr.limits)


@pytest.mark.parametrize("case, behaviour, says", [
    ("another move", lambda tr: slow_move(pair_transition(-45.0, 44.0), 1.0),
     ["planned another move: goal", "verify_pair: goal"]),
    ("no gravity", lambda tr: registry.plan_pair(_no_gravity(tr), "phase-plane"),
     ["planned another move: params", "verify_pair: torque_1"]),
    ("no gravity, relabelled", lambda tr: _relabelled(registry.plan_pair(_no_gravity(tr), "phase-plane"), tr),
     ["verify_pair: torque_1"]),
])
def test_the_pair_contract_judges_the_requested_move(monkeypatch, case, behaviour, says):
    # a plan of another move, or for the pair without gravity when asked for the reference pair,
    # whether or not it is claimed as the requested move
    _fake(monkeypatch, behaviour)
    out = run_pair_planner("fake", reference_pair_transitions()[0], None)
    assert out.kind == "violation", out
    for what in says:
        assert any(what in p for p in out.problems), (what, out.problems)


def _relabelled(traj, tr):
    from tsa_topp.pair import PairTrajectory

    return PairTrajectory(tr, traj.breaks, traj.q_coeffs, traj.tension_coeffs)
