"""The one planner registry (tsa_topp.planners): plan any move by method name from the core, the
baselines joining through their entry point, a user's device and planner added the same way, and
the refusals (unknown method with a suggestion, another device's method, a missing extra)."""
from __future__ import annotations

import importlib.util
import sys
import textwrap

import pytest

import tsa_topp
from tsa_topp import InvalidParameterError, MissingDependencyError, PlanInfo, Trajectory, Transition, verify
from tsa_topp import planners
from tsa_topp.devices import SpringReturnTransition
from tsa_topp.pair import PairTrajectory
from tsa_topp.pair.transition import PairTransition
from tsa_topp.planners import DeviceSpec, PlannerSpec

SINGLE = ["phase-plane", "toppra", "ruckig", "ocp", "ocp-jerk", "online"]
PAIR = ["phase-plane", "toppra-min-tension", "ocp", "ocp-jerk"]


def test_the_core_lists_every_device_and_planner_in_order():
    assert planners.devices()[:3] == ("single", "pair", "spring-return")
    assert tsa_topp.planner_names() == tsa_topp.planner_names("single") == SINGLE
    assert tsa_topp.planner_names("pair") == PAIR
    assert tsa_topp.planner_names("spring-return") == SINGLE  # planned by the single device's planners
    assert ("pair", "toppra-min-tension") in planners.REGISTRY and ("spring-return", "ocp") not in planners.REGISTRY


def test_the_baselines_come_through_their_entry_point():
    (ep,) = [e for e in planners.entry_points() if e.name == "baselines"]
    specs = ep.load()
    assert {(s.device, s.name) for s in specs} == {("single", "toppra"), ("single", "ruckig"),
                                                  ("pair", "toppra-min-tension")}
    assert all(planners.REGISTRY[s.device, s.name] == s for s in specs)


def test_asking_the_registry_imports_no_planner():
    # the core's entries name their functions: listing them imports neither toppra nor the OCP
    spec = planners.get_planner("toppra")
    assert isinstance(spec.target, str) and spec.requires == ("toppra", "toppra")


def test_plan_by_method_name_takes_the_device_from_the_transition():
    tr = Transition(5e-3, 30e-3)
    traj = tsa_topp.plan(tr, "phase-plane", gridpoints=200)
    assert isinstance(traj, Trajectory) and traj.info.method == "phase-plane" and verify(traj).feasible
    pair = tsa_topp.plan(PairTransition(-0.5, 0.5), "phase-plane", gridpoints=200)
    assert isinstance(pair, PairTrajectory) and pair.info.method == "phase-plane"
    move = SpringReturnTransition(0.0, 0.5)
    spring = tsa_topp.plan(move, "ruckig")
    assert spring.transition == move.transition and verify(spring).feasible


@pytest.mark.parametrize("call, match", [
    (lambda: tsa_topp.plan(Transition(5e-3, 30e-3), "ocp-jrk"),
     r"unknown planner 'ocp-jrk'; valid: phase-plane, toppra, ruckig, ocp, ocp-jerk, online \(other devices: pair: "
     r"phase-plane, toppra-min-tension, ocp, ocp-jerk\); did you mean 'ocp-jerk'\?"),
    (lambda: tsa_topp.plan(PairTransition(-0.5, 0.5), "toppra-min-tensoin"),
     r"unknown pair planner 'toppra-min-tensoin'; valid: .*; did you mean 'toppra-min-tension'\?"),
    (lambda: tsa_topp.plan(PairTransition(-0.5, 0.5), "ruckig"),
     r"method 'ruckig' does not plan the pair device \(it plans: single, spring-return\)"),
    (lambda: tsa_topp.plan(Transition(5e-3, 30e-3), "toppra-min-tension"),
     r"method 'toppra-min-tension' does not plan the single device \(it plans: pair\)"),
    (lambda: tsa_topp.plan(Transition(5e-3, 30e-3), "phase-plane", intervals=50),
     r"option\(s\) intervals do not apply to method 'phase-plane' \(accepted: gridpoints\)"),
    (lambda: tsa_topp.plan(Transition(5e-3, 30e-3), "ocp-jerk", time_budge=0.1),
     r"option\(s\) time_budge do not apply .*; did you mean 'time_budget'\?"),
    (lambda: tsa_topp.plan((5e-3, 30e-3), "phase-plane"),
     r"plan needs the transition of a registered device \(Transition \(single\), PairTransition \(pair\), "
     r"SpringReturnTransition \(spring-return\)"),
    (lambda: tsa_topp.planner_names("pairs"), r"device 'pairs' unknown; valid: single, pair, spring-return.*"
                                               r"did you mean 'pair'\?"),
    (lambda: tsa_topp.plan(Transition(5e-3, 30e-3), 3), r"unknown planner 3; valid: "),
])
def test_bad_names_are_refused_with_the_valid_ones(call, match):
    with pytest.raises(InvalidParameterError, match=match):
        call()


def test_a_missing_extra_names_the_pip_command(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "toppra" else real(name, *a))
    with pytest.raises(MissingDependencyError, match=r"pip install 'tsa-topp\[toppra\]'"):
        tsa_topp.plan(Transition(5e-3, 30e-3), "toppra")


@pytest.mark.parametrize("make, match", [
    (lambda: PlannerSpec("", print, (), "x"), "PlannerSpec.name = '' must be a non-empty str"),
    (lambda: PlannerSpec("x", "no-colon", (), "x"), r"must be a callable or 'module:attribute'"),
    (lambda: PlannerSpec("x", 3, (), "x"), "must be a callable or 'module:attribute', got int"),
    (lambda: PlannerSpec("x", print, ("not a name",), "x"), "options of 'x' must be keyword names"),
    (lambda: PlannerSpec("x", print, (), "x", requires=("toppra",)), r"requires of 'x' must be \(module, extra\)"),
    (lambda: DeviceSpec("d", Transition, planned_as="single"), "give both planned_as and via, or neither"),
    (lambda: planners.register(PlannerSpec("x", print, (), "x", device="nowhere")), "device 'nowhere'"),
    (lambda: planners.register(PlannerSpec("ocp", print, (), "x")), "method 'ocp' of the single device is "
                                                                     "registered already"),
    (lambda: planners.register("ocp"), "register takes PlannerSpec and DeviceSpec objects, got str"),
    (lambda: planners.unregister("nope"), "nothing registered as 'nope' for device 'single'"),
])
def test_bad_registrations_are_refused(make, match):
    with pytest.raises(InvalidParameterError, match=match):
        make()


class _Lever:
    """A stand-in device: a move of a lever from a to b."""

    def __init__(self, a: float, b: float):
        self.a, self.b = a, b


def _plan_lever(move: _Lever, speed: float = 1.0):
    return (move.b - move.a) / speed


def test_a_users_device_and_planner_join_by_register():
    planners.register(DeviceSpec("lever", _Lever), PlannerSpec("straight", _plan_lever, ("speed",), "d / v",
                                                               device="lever"))
    try:
        assert "lever" in planners.devices() and tsa_topp.planner_names("lever") == ["straight"]
        assert tsa_topp.plan(_Lever(1.0, 3.0), "straight", speed=4.0) == 0.5
        planners.register(PlannerSpec("straight", _plan_lever, ("speed",), "d / v", device="lever"))  # equal: no-op
    finally:
        planners.unregister("straight", "lever")
        planners.unregister("lever", "lever")
    assert "lever" not in planners.devices()


def test_a_users_planner_joins_through_an_entry_point(tmp_path, monkeypatch):
    # an installed distribution, as pip leaves it: a module and a dist-info with the entry point
    (tmp_path / "tsa_topp_toy_plugin.py").write_text(textwrap.dedent("""
        from tsa_topp import PlanInfo, Trajectory
        from tsa_topp.planners import PlannerSpec

        def plan_slow(transition, duration=2.0):
            traj = Trajectory.min_jerk(transition, duration)
            traj.info = PlanInfo("slow-quintic", 0.0, details={"duration_asked_s": duration})
            return traj

        SPEC = PlannerSpec("slow-quintic", "tsa_topp_toy_plugin:plan_slow", ("duration",), "a slow quintic")
    """))
    info = tmp_path / "tsa_topp_toy_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tsa-topp-toy-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[tsa_topp.planners]\ntoy = tsa_topp_toy_plugin:SPEC\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        planners.load_entry_points()
        assert tsa_topp.planner_names()[-1] == "slow-quintic"
        traj = tsa_topp.plan(Transition(5e-3, 30e-3), "slow-quintic", duration=3.0)
        assert traj.duration == 3.0 and traj.info == PlanInfo("slow-quintic", 0.0, details={"duration_asked_s": 3.0})
        assert verify(traj).feasible
    finally:
        planners.unregister("slow-quintic")
        sys.modules.pop("tsa_topp_toy_plugin", None)


def test_a_broken_entry_point_is_skipped_with_a_warning(tmp_path, monkeypatch):
    info = tmp_path / "tsa_topp_broken-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tsa-topp-broken\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[tsa_topp.planners]\nbroken = tsa_topp_no_such_module:SPEC\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(RuntimeWarning, match="planner entry point broken = 'tsa_topp_no_such_module:SPEC' skipped"):
        planners.load_entry_points()
    assert tsa_topp.planner_names() == SINGLE
