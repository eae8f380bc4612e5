"""The analysis layer's view of the one planner registry (analysis/registry.py on tsa_topp.planners)."""
from __future__ import annotations

import math

import pytest

import tsa_topp.planners as core
from tsa_topp import InvalidParameterError, Trajectory, Transition
from tsa_topp.analysis import registry
from tsa_topp.pair import PairTrajectory, PairTransition


def test_it_is_the_core_registry_with_the_baselines_in_it():
    assert registry.REGISTRY is core.REGISTRY
    assert registry.DEVICES == ("single", "pair", "spring-return")
    assert registry.planner_names("single") == ["phase-plane", "toppra", "ruckig", "ocp", "ocp-jerk", "online"]
    assert registry.planner_names("pair") == ["phase-plane", "toppra-min-tension", "ocp", "ocp-jerk"]


def test_a_misspelt_method_gets_the_nearest_name():
    with pytest.raises(InvalidParameterError, match=r"unknown planner 'ocp-jrk'.*did you mean 'ocp-jerk'\?"):
        registry.get_planner("ocp-jrk")


def test_another_devices_method_is_refused_naming_the_device_it_plans():
    with pytest.raises(InvalidParameterError, match=r"'toppra-min-tension' does not plan the single device \(it plans: pair\)"):
        registry.get_planner("toppra-min-tension", "single")
    with pytest.raises(InvalidParameterError, match=r"device 'dual' unknown; valid: single, pair, spring-return"):
        registry.get_planner("phase-plane", "dual")


def test_plan_takes_the_device_from_the_transition():
    single = registry.plan(Transition(5e-3, 30e-3), "phase-plane", gridpoints=200)
    pair = registry.plan(PairTransition(math.radians(-45.0), math.radians(45.0)), "phase-plane", gridpoints=200)
    assert type(single) is Trajectory and single.info.method == "phase-plane"
    assert type(pair) is PairTrajectory and pair.info.method == "phase-plane"


def test_an_option_the_method_does_not_take_is_refused():
    with pytest.raises(InvalidParameterError, match="max_jerk"):
        registry.plan(Transition(5e-3, 30e-3), "phase-plane", max_jerk=1e4)
