"""One contract for every registered planner (tests/contract.py), over generated problems.

A planner joins these tests by registering in :mod:`tsa_topp.analysis.registry`; nothing here names one
except where a fault is injected into a specific solver. The problems come from the one problem
space of tests/problems.py; the long run over the same space is ``python -m tests.soak`` (≥ 2,000
problems per planner, ``make soak``). The in-suite examples are derandomized, so CI runs the
examples that were run here; the soak varies the seed.
"""
from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from tsa_topp.analysis import registry
from tsa_topp.baselines.ruckig_planner import plan_ruckig
from tsa_topp.baselines.toppra_planner import plan_toppra, toppra_profile
from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, Limits, PlannerError, Trajectory,
                      TSAToppError, TSAParams, Transition, plan_phase_plane, verify)
from tsa_topp.ocp import plan_ocp, plan_ocp_jerk
from tsa_topp.ocp.planner import cached_ocp

from ..contract import ORDERINGS, TimeBound, names_its_cause, run_planner, time_bound, upper_bound
from ..problems import (REFERENCE_CASES, SOAK_FOUND, min_jerk_trajectory, problem_strategy, reference_cases,
                        reference_transition, refused_problem_strategy, soak_found)

PLANNERS = registry.planner_names()
_EXAMPLES = 16  # per planner; an OCP example builds its NLP for the random device and limits (~1 s)
#: the time-ordering examples run every planner each (with online's nodes on demand): fewer of them,
#: to keep the suite under 10 minutes on 2 cores; the soak (make soak) runs thousands
_ORDERING_EXAMPLES = 10

_SETTINGS = settings(max_examples=_EXAMPLES, deadline=None, derandomize=True, database=None,
                     suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _transition_or_none(problem):
    """The problem's Transition, or None when the Transition itself refuses it — which must then be
    a typed error whose one-line message names the cause (an end the limits cannot hold at rest);
    planners never see such a problem (the user's error: tests/analysis/test_bad_inputs.py)."""
    try:
        return problem.build()
    except TSAToppError as exc:
        assert isinstance(exc, (InfeasibleTransitionError, InvalidParameterError)), f"{problem.label}: {exc!r}"
        assert names_its_cause(exc) and re.search(r"holding torque|resting tension", str(exc)), \
            f"{problem.label}: {exc}"
        return None


@pytest.mark.parametrize("name", PLANNERS)
@_SETTINGS
@given(problem=problem_strategy())
def test_every_planner_plans_verifiably_or_refuses_with_a_typed_error(name, problem):
    tr = _transition_or_none(problem)
    if tr is None:
        return  # refused by the Transition, with a typed error naming the cause (asserted above)
    try:
        bound = time_bound(tr)
    except TSAToppError as exc:
        assert names_its_cause(exc), f"{problem.label}: {exc!r}"
        bound = None  # the phase plane refuses it: every planner must refuse or plan verifiably
    out = run_planner(name, tr, bound)
    assert out.kind != "violation", f"{problem.label}: {out.problems}"
    assert out.kind in ("planned", "refused"), out.kind
    if out.kind == "planned":
        assert out.trajectory.transition == tr and out.duration > 0.0


@pytest.mark.parametrize("name", PLANNERS)
@settings(max_examples=4, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(problem=refused_problem_strategy())
def test_every_planner_refuses_a_move_no_motion_can_make_naming_the_tension_floor(name, problem):
    # the contract's "refused" branch, exercised: both ends hold at rest, no motion exists
    tr = problem.build()
    out = run_planner(name, tr, None)
    assert out.kind == "refused", f"{problem.label}: {out.kind} {out.problems}"
    assert out.error == "InfeasibleTransitionError" and "min_tension" in out.message, out.message


@pytest.mark.parametrize("case", list(REFERENCE_CASES))
@pytest.mark.parametrize("name", PLANNERS)
def test_every_planner_plans_the_reference_cases(name, case):
    tr = reference_cases()[case]
    out = run_planner(name, tr, time_bound(tr))
    assert out.kind == "planned", f"{case}: {out.kind} {out.error} {out.message} {out.problems}"


@settings(_SETTINGS, max_examples=_ORDERING_EXAMPLES)
@given(problem=problem_strategy())
def test_planners_agree_on_the_time_ordering(problem):
    tr = _transition_or_none(problem)
    if tr is None:
        return  # refused by the Transition, with a typed error naming the cause (asserted there)
    bound = time_bound(tr)
    t = {}
    for name in PLANNERS:
        out = run_planner(name, tr, bound)
        assert out.kind == "planned", f"{problem.label}: {name} {out.kind} {out.message} {out.problems}"
        t[name] = out.duration
    for fast, slow, slack in ORDERINGS:
        assert t[slow] >= t[fast] * (1.0 - slack), f"{problem.label}: t_f({slow}) < t_f({fast})(1 - {slack}): {t}"
    assert t["ruckig"] >= bound.lower


# --------------------------------------------------------------------------- determinism
_DETERMINISM = [reference_transition(), Transition(0.03, 0.005), Transition(0.0201, 0.0204, limits=Limits(min_tension=9.0))]


def _plan(name: str, tr: Transition):
    return registry.plan(tr, name)


def _same(name: str, a, b) -> None:
    if name in ("phase-plane", "toppra", "ruckig"):  # no iterative solver: bit for bit
        assert np.array_equal(a.breaks, b.breaks) and np.array_equal(a.coeffs, b.coeffs), name
    else:  # IPOPT: to its tolerance (tol 1e-9 on an O(1) objective)
        assert abs(a.duration - b.duration) <= 1e-9 * a.duration, (a.duration, b.duration)
        t = np.linspace(0.0, min(a.duration, b.duration), 500)
        assert np.max(np.abs(a.evaluate(t).X - b.evaluate(t).X)) < 1e-9


@pytest.mark.parametrize("name", PLANNERS)
def test_same_problem_twice_gives_the_same_plan_in_any_order(name):
    forward = [_plan(name, tr) for tr in _DETERMINISM]
    again = _plan(name, _DETERMINISM[0])
    backward = [_plan(name, tr) for tr in reversed(_DETERMINISM)][::-1]
    _same(name, forward[0], again)
    for a, b in zip(forward, backward):
        _same(name, a, b)


# --------------------------------------------------------------------------- solver faults
@pytest.mark.parametrize("plan", [plan_ocp, plan_ocp_jerk], ids=["ocp", "ocp-jerk"])
def test_ipopt_stopped_after_one_iteration_is_a_planner_error_and_leaves_the_solver_usable(plan):
    tr = reference_transition()
    before = plan(tr)
    solver = cached_ocp(tr.params, tr.limits, 100, before.info.method, "ipopt")
    with pytest.raises(PlannerError, match=r"status Maximum_Iterations_Exceeded after 1 iterations"):
        plan(tr, max_iter=1)
    assert cached_ocp(tr.params, tr.limits, 100, before.info.method, "ipopt") is solver  # the same object
    _same(before.info.method, before, plan(tr))
    # a warm start from the plan made before the fault is not spoiled by it either
    warm = plan(tr, warm_start=before)
    assert abs(warm.duration - before.duration) <= 1e-6 * before.duration


def test_toppra_given_an_impossible_limit_refuses_and_plans_the_next_problem_alike():
    tr = reference_transition()
    before = plan_toppra(tr)
    with pytest.raises(InfeasibleTransitionError, match=r"controllable set empty .*torque"):
        toppra_profile(Transition(30e-3, 44e-3), limits=Limits(max_torque=20e-3))  # cannot hold 44 mm
    p = TSAParams()
    slack_bound = Limits(min_tension=p.mass * p.gravity - p.payload_coulomb)  # T_min = resting tension
    with pytest.raises(InfeasibleTransitionError, match=r"tension >= min_tension"):
        plan_toppra(Transition(30e-3, 5e-3, p, slack_bound))  # nothing may accelerate the payload down
    _same("toppra", before, plan_toppra(tr))


def test_ruckig_given_a_vanishing_jerk_refuses_and_plans_the_next_problem_alike():
    tr = reference_transition()
    before = plan_ruckig(tr)
    with pytest.raises(InvalidParameterError, match=r"max_jerk = 1e-09 m/s³ is outside \[1e-06, 1e\+09\]"):
        plan_ruckig(tr, max_jerk=1e-9)
    _same("ruckig", before, plan_ruckig(tr))


# --------------------------------------------------------------------------- the judge itself
def _fake(monkeypatch, behaviour):
    monkeypatch.setitem(registry.PLANNERS, "fake", registry.PlannerSpec("fake", behaviour, (), "test double"))


def _raise(exc):
    def planner(tr):
        raise exc
    return planner


@pytest.mark.parametrize("behaviour, problem", [
    (lambda tr: None, "returned NoneType"),
    (lambda tr: min_jerk_trajectory(tr, 0.05), "verify: "),  # too fast: torque and tension broken
    (_raise(RuntimeError("solver crashed")), "raw RuntimeError"),
    (_raise(PlannerError("")), "message names nothing"),
    (_raise(PlannerError("it went wrong\nbadly")), "message names nothing"),
], ids=["none", "infeasible", "raw", "empty-message", "two-lines"])
def test_the_contract_flags_what_it_forbids(monkeypatch, behaviour, problem):
    _fake(monkeypatch, behaviour)
    out = run_planner("fake", reference_transition(), None)
    assert out.kind == "violation" and any(problem in p for p in out.problems), out


def test_the_contract_accepts_a_typed_refusal_and_flags_a_plan_beating_t_f_star(monkeypatch):
    _fake(monkeypatch, _raise(InfeasibleTransitionError("holding torque at the goal is 40 mN·m")))
    assert run_planner("fake", reference_transition(), None).kind == "refused"
    tr = reference_transition()
    slow = min_jerk_trajectory(tr, 1.0)  # feasible, 1 s
    _fake(monkeypatch, lambda t: slow)
    assert run_planner("fake", tr, None).kind == "planned"
    out = run_planner("fake", tr, TimeBound(1.2, 1.2))  # a (made-up) t_f* of 1.2 s, above its 1 s
    assert out.kind == "violation" and "below t_f* lower bound" in out.problems[0]


def _stretched(traj, k: float):
    """The same path k times slower: X(t / k), pieces k times longer (a feasible plan stays feasible
    here: smaller speeds and accelerations)."""
    deg = traj.degree
    scale = np.array([k ** -(deg - j) for j in range(deg + 1)])[:, None]
    return Trajectory(traj.transition, traj.breaks * k, traj.coeffs * scale, traj.info)


def _relabelled(traj, tr):
    """The pieces of ``traj`` claimed as a plan of ``tr``."""
    return Trajectory(tr, traj.breaks, traj.coeffs, traj.info)


_HEAVY = replace(TSAParams(), mass=1.3 * TSAParams().mass)


def _nominal_device(tr):
    return Transition(tr.start, tr.goal, TSAParams(), tr.limits)


# Bad planners the judge must flag, each on the move it is asked for, and what it must say.
_BAD_PLANNERS = {
    # a slow, feasible plan of a 1 µm move instead of 5 -> 30 mm
    "another move": (lambda tr: min_jerk_trajectory(Transition(tr.start, tr.start + 1e-6), 1.0),
                     reference_transition(), ["planned another move: goal", "verify: goal_position_m"]),
    # the right move, planned for the nominal device when asked for a 30 % heavier payload
    "nominal device": (lambda tr: plan_phase_plane(_nominal_device(tr)), reference_transition(params=_HEAVY),
                       ["planned another move: params", "verify: torque ratio"]),
    # the same plan, claimed as a plan of the heavy device: only verify with the requested device sees it
    "nominal device, relabelled": (lambda tr: _relabelled(plan_phase_plane(_nominal_device(tr)), tr),
                                   reference_transition(params=_HEAVY), ["verify: torque ratio"]),
    # planned under looser limits than asked (40 instead of 35 mN·m), claimed as the requested move
    "looser limits, relabelled": (lambda tr: _relabelled(plan_phase_plane(tr.with_limits(Limits(max_torque=40e-3))), tr),
                                  reference_transition(), ["verify: torque ratio"]),
    # the goal rounded by 1 nm: another move, however close (and within verify's 0.1 µm)
    "goal off by 1 nm": (lambda tr: plan_phase_plane(Transition(tr.start, tr.goal + 1e-9, tr.params, tr.limits)),
                         reference_transition(), ["planned another move: goal"]),
    # 20 s for a 129.6 ms move: feasible, at rest at both ends, 150 t_f*
    "20 s for 129.6 ms": (lambda tr: min_jerk_trajectory(tr, 20.0), reference_transition(),
                          ["above its upper bound"]),
}


@pytest.mark.parametrize("case", list(_BAD_PLANNERS))
def test_the_contract_flags_a_bad_planner(monkeypatch, case):
    behaviour, tr, says = _BAD_PLANNERS[case]
    _fake(monkeypatch, behaviour)
    out = run_planner("fake", tr, time_bound(tr))
    assert out.kind == "violation", out
    for what in says:
        assert any(p.startswith(what) or what in p for p in out.problems), (what, out.problems)


def test_the_nominal_plan_breaks_the_heavy_devices_torque_limit_far_beyond_tol():
    # the "nominal device" bad planner's plan is no near miss: 20 % over the torque limit (measured)
    plan = plan_phase_plane(reference_transition())
    r = verify(plan, reference_transition(params=_HEAVY))
    assert r.checks["torque"].violation > 0.1, r.summary()


def test_the_upper_bound_is_each_planners_promise(monkeypatch):
    # a plan 8 % slower than t_f*: within the sanity factor of a planner that promises nothing, beyond
    # the jerk OCP's 5 % time budget and the phase plane's discretization
    tr = reference_transition()
    bound = time_bound(tr)
    slow = _stretched(plan_phase_plane(tr), 1.08)
    assert verify(slow).feasible
    _fake(monkeypatch, lambda t: slow)
    assert run_planner("fake", tr, bound).kind == "planned"
    for name in ("ocp-jerk", "phase-plane", "toppra"):
        monkeypatch.setitem(registry.PLANNERS, name, registry.PlannerSpec(name, lambda t, **kw: slow, (), "double"))
        out = run_planner(name, tr, bound)
        assert out.kind == "violation" and "above its upper bound" in out.problems[0], (name, out)
    # the budget the planner was run with is the promise: 10 % admits it
    monkeypatch.setitem(registry.PLANNERS, "ocp-jerk",
                        registry.PlannerSpec("ocp-jerk", lambda t, **kw: slow, ("time_budget",), "double"))
    assert run_planner("ocp-jerk", tr, bound, time_budget=0.10).kind == "planned"
    assert upper_bound("ocp-jerk", bound, {"time_budget": 0.10})[0] == pytest.approx(1.10 * bound.t_k, rel=1e-5)
    assert upper_bound("no such planner", bound)[0] == 10.0 * bound.upper


@pytest.mark.parametrize("case", list(SOAK_FOUND))
def test_moves_the_soak_found_refused_now_plan(case):
    tr = soak_found(case)
    bound = time_bound(tr)
    name = case.split()[0]
    out = run_planner(name, tr, bound)
    assert out.kind == "planned", out.message
    if name == "toppra":  # planned on the fallback grid, as close to t_f* as on any other move
        assert out.trajectory.info.details["gridpoints_used"] == 2 * out.trajectory.info.details["gridpoints"]
        assert out.duration <= bound.t_2k * 1.005
