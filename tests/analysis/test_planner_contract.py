"""One contract for every registered planner of every device (tests/support/contract.py), over
generated problems.

A planner joins these tests by registering in :mod:`tsa_topp.analysis.registry` for its device;
nothing here names one except where a fault is injected into a specific solver. The problems come
from the problem spaces of tests/support/problems.py (:data:`SPACES`: the single TSA's; the pair's
random moves, limits, pulley radius, X⁰, gravity on and off, different strings, T_max), every planner
of a device on the same problems; the long run over the same spaces is ``python -m tests.soak
[--device ...]`` (``make soak``, ``make soak-pair``, ``make soak-spring``). The in-suite examples
are derandomized, so CI runs the examples that were run here; the soak varies the seed. The
spring-return joint is planned, and judged, as its equivalent single TSA (its random devices:
tests/tsa_topp/devices/test_spring_return.py).
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from typing import Callable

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
from tsa_topp.pair import PairTrajectory, PairTransition

from ..support.contract import CONTRACTS, TimeBound, names_its_cause, run_planner, time_bound, upper_bound
from ..support.problems import (SOAK_FOUND, min_jerk_trajectory, pair_edge_cases,
                                pair_problem_strategy, pair_reference_cases, pair_transition, problem_strategy,
                                reference_cases, reference_pair_transitions, reference_transition,
                                refused_problem_strategy, soak_found)
from ..support.soak import SOAKS
from ..support.soak import main as soak_main
from ..tsa_topp.pair.test_trajectory import slow_move

PLANNERS = registry.planner_names()


@dataclass(frozen=True)
class Space:
    """A device's problems in the suite.

    strategy : () -> hypothesis strategy of problems (``build()`` gives the move or the user's error)
    examples : examples per planner (``default`` for the planners not named)
    ordering_examples : examples of the time-ordering test (every planner on each)
    cases : () -> {name: move} every planner must plan
    determinism : () -> moves planned twice, in both orders, that must give the same plan
    refusal : what a move the transition refuses must name (None: any typed error naming its cause)
    all_plan : every planner must plan every ordering example (else: plan or refuse)
    exact : planners without an iterative solver (their plans compared bit for bit)
    channels : {sampled channel: tolerance} of the other planners' plans
    """

    strategy: Callable
    examples: dict
    ordering_examples: int
    cases: Callable
    determinism: Callable
    refusal: str | None
    all_plan: bool
    exact: tuple
    channels: dict


SPACES = {
    # an OCP example builds its NLP for the random device and limits (~1 s); the time-ordering
    # examples run every planner each (with online's nodes on demand): fewer of them
    "single": Space(problem_strategy, {"default": 16}, 10, reference_cases,
                    lambda: [reference_transition(), Transition(0.03, 0.005),
                             Transition(0.0201, 0.0204, limits=Limits(min_tension=9.0))],
                    r"holding torque|resting tension", True, ("phase-plane", "toppra", "ruckig"), {"X": 1e-9}),
    # a pair OCP example builds and compiles its NLP for the random pair (~2–3 s), the exact planners
    # plan in ~0.3 s; the pair soak carries the breadth
    "pair": Space(pair_problem_strategy, {"default": 8, "ocp": 3, "ocp-jerk": 3}, 3,
                  lambda: {**pair_reference_cases(), **pair_edge_cases()}, lambda: [reference_pair_transitions()[1]],
                  None, False, (), {"q": 1e-9, "tension_2": 1e-6}),
}
_OCP = pytest.mark.xdist_group("pair-ocp")  # one worker: the NLPs built for the default pair are reused


def _param(device: str, *rest):
    """A (device, ...) case; the pair's OCP cases on one worker."""
    marks = [_OCP] if device == "pair" and any(str(r).startswith("ocp") for r in rest) else []
    return pytest.param(device, *rest, marks=marks, id="-".join((device,) + tuple(str(r) for r in rest)))


PLANNER_CASES = [_param(d, n) for d in SPACES for n in registry.planner_names(d)]


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _transition_or_none(space: Space, problem):
    """The problem's move, or None when the move itself refuses it — which must then be a typed
    error whose one-line message names the cause (an end the limits cannot hold at rest); planners
    never see such a problem (the user's error: tests/analysis/test_bad_inputs.py)."""
    try:
        return problem.build()
    except TSAToppError as exc:
        assert isinstance(exc, (InfeasibleTransitionError, InvalidParameterError)), f"{problem.label}: {exc!r}"
        assert space.refusal is None or (names_its_cause(exc) and re.search(space.refusal, str(exc))), \
            f"{problem.label}: {exc}"
        return None


def _bound(problem, tr):
    try:
        return time_bound(tr)
    except TSAToppError as exc:
        assert names_its_cause(exc), f"{problem.label}: {exc!r}"
        return None  # the phase plane refuses it: every planner must refuse or plan verifiably


def test_every_device_has_a_contract_a_soak_and_a_problem_space():
    assert set(SOAKS) == set(registry.DEVICES)
    assert {s.planned_as for s in SOAKS.values()} == set(CONTRACTS) == set(SPACES)


@pytest.mark.parametrize("device, name", PLANNER_CASES)
def test_every_planner_plans_verifiably_or_refuses_with_a_typed_error(device, name):
    space = SPACES[device]

    @_settings(space.examples.get(name, space.examples["default"]))
    @given(problem=space.strategy())
    def check(problem):  # the same problems for every planner of the device
        tr = _transition_or_none(space, problem)
        if tr is None:
            return  # refused by the move, with a typed error naming the cause (asserted there)
        out = run_planner(name, tr, _bound(problem, tr))
        assert out.kind != "violation", f"{problem.label}: {out.problems}"
        assert out.kind in ("planned", "refused"), out.kind
        if out.kind == "planned":
            assert out.trajectory.transition == tr and out.duration > 0.0

    check()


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


@pytest.mark.parametrize("device, name, case", [_param(d, n, c) for d in SPACES for n in registry.planner_names(d)
                                                for c in SPACES[d].cases()])
def test_every_planner_plans_the_reference_cases(device, name, case):
    tr = SPACES[device].cases()[case]
    out = run_planner(name, tr, time_bound(tr))
    assert out.kind == "planned", f"{case}: {out.kind} {out.error} {out.message} {out.problems}"


@pytest.mark.parametrize("device", [_param("single"), pytest.param("pair", marks=_OCP)])
def test_planners_agree_on_the_time_ordering(device):
    space = SPACES[device]

    @_settings(space.ordering_examples)
    @given(problem=space.strategy())
    def check(problem):
        tr = _transition_or_none(space, problem)
        if tr is None:
            return
        bound = time_bound(tr) if space.all_plan else _bound(problem, tr)
        t = {}
        for name in registry.planner_names(device):
            out = run_planner(name, tr, bound)
            assert out.kind != "violation", f"{problem.label}: {name} {out.problems}"
            assert out.kind == "planned" or not space.all_plan, f"{problem.label}: {name} {out.kind} {out.message}"
            if out.kind == "planned":
                t[name] = out.duration
        for fast, slow, slack in CONTRACTS[device].orderings:
            if fast in t and slow in t:
                assert t[slow] >= t[fast] * (1.0 - slack), f"{problem.label}: t_f({slow}) < t_f({fast})(1 - {slack}): {t}"

    check()


# --------------------------------------------------------------------------- determinism
def _same(device: str, name: str, a, b) -> None:
    space = SPACES[device]
    if name in space.exact:  # no iterative solver: bit for bit
        assert np.array_equal(a.breaks, b.breaks) and np.array_equal(a.coeffs, b.coeffs), name
        return
    # IPOPT (and the pair's exact planners): to its tolerance (tol 1e-9 on an O(1) objective)
    assert abs(a.duration - b.duration) <= 1e-9 * a.duration, (a.duration, b.duration)
    t = np.linspace(0.0, min(a.duration, b.duration), 500)
    sa, sb = a.evaluate(t), b.evaluate(t)
    for channel, tol in space.channels.items():
        assert np.max(np.abs(getattr(sa, channel) - getattr(sb, channel))) < tol, channel


def _plan(device: str, name: str, tr):
    return CONTRACTS[device].plan(tr, name)


@pytest.mark.parametrize("device, name", PLANNER_CASES)
def test_same_problem_twice_gives_the_same_plan_in_any_order(device, name):
    moves = SPACES[device].determinism()
    forward = [_plan(device, name, tr) for tr in moves]
    _same(device, name, forward[0], _plan(device, name, moves[0]))
    if len(moves) > 1:
        backward = [_plan(device, name, tr) for tr in reversed(moves)][::-1]
        for a, b in zip(forward, backward):
            _same(device, name, a, b)


# --------------------------------------------------------------------------- solver faults
@pytest.mark.parametrize("plan", [plan_ocp, plan_ocp_jerk], ids=["ocp", "ocp-jerk"])
def test_ipopt_stopped_after_one_iteration_is_a_planner_error_and_leaves_the_solver_usable(plan):
    tr = reference_transition()
    before = plan(tr)
    solver = cached_ocp(tr.params, tr.limits, 100, before.info.method, "ipopt")
    with pytest.raises(PlannerError, match=r"status Maximum_Iterations_Exceeded after 1 iterations"):
        plan(tr, max_iter=1)
    assert cached_ocp(tr.params, tr.limits, 100, before.info.method, "ipopt") is solver  # the same object
    _same("single", before.info.method, before, plan(tr))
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
    _same("single", "toppra", before, plan_toppra(tr))


def test_ruckig_given_a_vanishing_jerk_refuses_and_plans_the_next_problem_alike():
    tr = reference_transition()
    before = plan_ruckig(tr)
    with pytest.raises(InvalidParameterError, match=r"max_jerk = 1e-09 m/s³ is outside \[1e-06, 1e\+09\]"):
        plan_ruckig(tr, max_jerk=1e-9)
    _same("single", "ruckig", before, plan_ruckig(tr))


# --------------------------------------------------------------------------- the judge itself
def _fake(monkeypatch, behaviour, device: str = "single"):
    table = registry.PAIR_PLANNERS if device == "pair" else registry.PLANNERS
    monkeypatch.setitem(table, "fake", registry.PlannerSpec("fake", behaviour, (), "test double"))


def _raise(exc):
    def planner(tr, **options):
        raise exc
    return planner


#: per device: its reference move and a plan of it far too fast (torque and tension broken)
_MOVES = {"single": (reference_transition, lambda tr: min_jerk_trajectory(tr, 0.05), "verify: "),
          "pair": (lambda: reference_pair_transitions()[0], lambda tr: slow_move(tr, 0.03), "verify_pair: ")}
#: a slow, feasible plan of the move (1 s)
_SLOW = {"single": lambda tr: min_jerk_trajectory(tr, 1.0), "pair": lambda tr: slow_move(tr, 1.0)}


@pytest.mark.parametrize("device", list(SPACES))
@pytest.mark.parametrize("behaviour, problem", [
    (lambda tr: None, "returned NoneType"),
    ("too fast", None),
    (_raise(RuntimeError("solver crashed")), "raw RuntimeError"),
    (_raise(PlannerError("")), "message names nothing"),
    (_raise(PlannerError("it went wrong\nbadly")), "message names nothing"),
    (_raise(InfeasibleTransitionError("no\ngood")), "message names nothing"),
], ids=["none", "infeasible", "raw", "empty-message", "two-lines", "two-lines-infeasible"])
def test_the_contract_flags_what_it_forbids(monkeypatch, device, behaviour, problem):
    move, too_fast, says = _MOVES[device]
    if behaviour == "too fast":
        behaviour, problem = too_fast, says
    _fake(monkeypatch, behaviour, device)
    out = run_planner("fake", move(), None)
    assert out.kind == "violation" and any(problem in p for p in out.problems), out


@pytest.mark.parametrize("device", list(SPACES))
def test_the_contract_accepts_a_typed_refusal_and_flags_a_plan_beating_t_f_star(monkeypatch, device):
    tr = _MOVES[device][0]()
    _fake(monkeypatch, _raise(InfeasibleTransitionError("holding torque at the goal is 40 mN·m")), device)
    assert run_planner("fake", tr, None).kind == "refused"
    slow = _SLOW[device](tr)  # feasible, 1 s
    _fake(monkeypatch, lambda t: slow, device)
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


def _no_gravity(tr):
    return PairTransition(tr.start, tr.goal, replace(tr.params, gravity_torque=0.0), tr.limits)


def _pair_relabelled(traj, tr):
    return PairTrajectory(tr, traj.breaks, traj.q_coeffs, traj.tension_coeffs)


# a plan of another move, or for the pair without gravity when asked for the reference pair,
# whether or not it is claimed as the requested move
_PAIR_BAD_PLANNERS = {
    "another move": (lambda tr: slow_move(pair_transition(-45.0, 44.0), 1.0),
                     ["planned another move: goal", "verify_pair: goal"]),
    "no gravity": (lambda tr: registry.plan(_no_gravity(tr), "phase-plane"),
                   ["planned another move: params", "verify_pair: torque_1"]),
    "no gravity, relabelled": (lambda tr: _pair_relabelled(registry.plan(_no_gravity(tr), "phase-plane"), tr),
                               ["verify_pair: torque_1"]),
}


@pytest.mark.parametrize("case", list(_PAIR_BAD_PLANNERS))
def test_the_contract_judges_the_requested_pair_move(monkeypatch, case):
    behaviour, says = _PAIR_BAD_PLANNERS[case]
    _fake(monkeypatch, behaviour, "pair")
    out = run_planner("fake", reference_pair_transitions()[0], None)
    assert out.kind == "violation", out
    for what in says:
        assert any(what in p for p in out.problems), (what, out.problems)


@pytest.mark.parametrize("device", ["pair", "spring-return"])  # the single device's: tests/analysis/test_cluster.py
def test_the_soak_of_every_device_runs_its_problems(device, tmp_path, capsys):
    out = tmp_path / "soak.json"
    assert soak_main(["--device", device, "--problems", "2", "--seed", "2", "--planners", "phase-plane",
                      "--workers", "1", "--out", str(out)]) == 0
    records = json.loads(out.read_text())
    assert [r["index"] for r in records] == [0, 1] and "2 problems" in capsys.readouterr().out
    assert all(r["planners"]["phase-plane"]["kind"] == "planned" for r in records)  # seed 2: both moves plan
